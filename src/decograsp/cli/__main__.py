"""``python -m decograsp.cli``: the same as the ``decograsp`` command."""

from decograsp.cli import app

if __name__ == "__main__":  # importing this module (a package walk) must not run the CLI
    app()
