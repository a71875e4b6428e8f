"""The shipped policy rebuilt from its model card: the card's command, the same sha256?

Reads the training command from ``models/policy/MODEL_CARD.md``, runs it as a user
would (``decograsp policy train ...``, a fresh process, the run folder in a temporary
directory), and compares the sha256 of the run's best weights, the ones ``policy ship``
would package, with the shipped ``policy.safetensors``. Writes the verdict, both hashes
and the wall time to BENCHMARKS.md. Not run in CI: it is a full training run (about
9 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from report import write_section

ROOT = Path(__file__).resolve().parents[1]
CARD = ROOT / "models" / "policy" / "MODEL_CARD.md"
SHIPPED = ROOT / "models" / "policy" / "policy.safetensors"


def card_command(card: Path) -> list[str]:
    """The card's training command, as arguments (its ``--out`` left out)."""
    match = re.search(r"- command: `(decograsp policy train [^`]+)`", card.read_text())
    if match is None:
        raise SystemExit(f"{card} names no `decograsp policy train` command")
    args = shlex.split(match.group(1))[1:]  # without the program name
    if "--out" in args:
        i = args.index("--out")
        del args[i : i + 2]
    return args


def sha256(path: Path) -> str:
    """The file's sha256, hex."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def main() -> None:
    """Run the card's command and compare the weights with the shipped ones."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="also write the result here")
    args = parser.parse_args()
    command = card_command(CARD)
    decograsp = Path(sys.executable).with_name("decograsp")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        t0 = time.perf_counter()
        subprocess.run([str(decograsp), *command, "--out", str(out)], check=True)
        wall = time.perf_counter() - t0
        rebuilt = sha256(out / "best" / "policy.safetensors")
    shipped = sha256(SHIPPED)
    same = rebuilt == shipped
    result = {
        "command": "decograsp " + shlex.join(command),
        "shipped_sha256": shipped,
        "rebuilt_sha256": rebuilt,
        "identical": same,
        "wall_seconds": round(wall, 1),
    }
    print(json.dumps(result, indent=2))
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    body = "\n".join(
        [
            "## The shipped policy rebuilt from its card (`reproduce_policy`)",
            "",
            f"`{result['command']}`, run in a fresh process into a temporary folder; the "
            "sha256 of the run's best weights against the shipped `models/policy`.",
            "",
            "| shipped sha256 | rebuilt sha256 | verdict | wall s |",
            "|---|---|---|---|",
            f"| `{shipped[:16]}...` | `{rebuilt[:16]}...` | "
            f"**{'identical, byte for byte' if same else 'different'}** | {wall:.0f} |",
        ]
    )
    write_section("reproduce_policy", body)


if __name__ == "__main__":
    main()
