"""The ``decograsp`` command line: thin commands over the library, one module per group.

User mistakes (bad arguments, impossible layouts, missing files) end with one line on
stderr and exit code 2, never a traceback: :class:`_Friendly` catches every
:class:`~decograsp.errors.DecograspError` of every command in one place. Options shared
by several commands, ``--threads`` among them, are declared once in
:mod:`decograsp.cli.options`.

Layout: a command group's module (``data``, ``perception``, ``policy``, ``experiments``)
holds its own ``app`` and decorates its commands; a top-level command (``scene``,
``calibrate``, ``experiment``, ``run-real``...) is a plain function, registered below.
Each command builds a config, calls one library function and prints the result.
"""

from __future__ import annotations

from typing import Any

import typer
from typer.core import TyperGroup

from decograsp.cli import calibrate, data, experiments, perception, policy, real, scene
from decograsp.errors import DecograspError, JobsFailed

__all__ = ["app"]


class _Friendly(TyperGroup):
    """The root group: decograsp's own errors become one line and exit code 2.

    Failed jobs of a parallel run exit with 1: the input was fine, and the jobs that
    finished were kept.
    """

    def invoke(self, ctx: typer.Context) -> Any:
        """Run the command; a DecograspError from it (or its options) becomes ``error: ...``."""
        try:
            return super().invoke(ctx)
        except DecograspError as e:
            typer.secho(f"error: {e}", err=True, fg=typer.colors.RED)
            raise typer.Exit(1 if isinstance(e, JobsFailed) else 2) from None


app = typer.Typer(
    cls=_Friendly,
    help="decograsp: robotic grasping with perception (Mask R-CNN + PCA) and control (PPO) "
    "trained separately. Simulated UR5 + RG2 cell in MuJoCo.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def main() -> None:
    """Simulated grasping cell, perception, policy and experiments of decograsp.

    Start with ``decograsp scene --help``. Every command that samples takes ``--seed``;
    the same seed gives the same scene, byte for byte.
    """


app.command()(scene.scene)
app.command()(scene.catalog)
app.command()(scene.demo)
app.add_typer(calibrate.app, name="calibrate")
app.add_typer(data.app, name="data")
app.add_typer(perception.app, name="perception")
app.add_typer(policy.app, name="policy")
app.command("experiment")(experiments.experiment)
app.command("run-real")(real.run_real)
app.add_typer(experiments.app, name="experiments")
