"""Write one benchmark's section of BENCHMARKS.md, leaving the other sections alone."""

from __future__ import annotations

import os
import platform
import re
import subprocess
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

BENCHMARKS = Path(__file__).resolve().parents[1] / "BENCHMARKS.md"
HEADER = """# Benchmarks

Every section below is written by the script it names; rerun the script to refresh it.
Figures measured side by side in one run are compared as ratios, because the machines
these run on are shared and noisy. Absolute times are for the machine named in each
section.
"""


def machine() -> str:
    """One line naming the CPU, core count and Python."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def commit() -> str:
    """Short hash of the checked-out commit (with + if the tree has changes)."""
    try:
        h = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", "src"], capture_output=True, text=True
        ).stdout.strip()
        return h + ("+" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def write_section(name: str, body: str) -> None:
    """Replace (or append) the section ``name`` of BENCHMARKS.md with ``body``."""
    text = BENCHMARKS.read_text() if BENCHMARKS.exists() else HEADER
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    block = (
        f"<!-- {name}:start -->\n{body.rstrip()}\n\n"
        f"_`python benchmarks/{name}.py` on {machine()}, commit {commit()}, {stamp}._\n"
        f"<!-- {name}:end -->"
    )
    pattern = re.compile(rf"<!-- {name}:start -->.*?<!-- {name}:end -->", re.S)
    text = pattern.sub(block, text) if pattern.search(text) else text.rstrip() + "\n\n" + block
    tmp = BENCHMARKS.with_suffix(".tmp")
    tmp.write_text(text.rstrip() + "\n")
    os.replace(tmp, BENCHMARKS)


def finish_success_figure(fig: Any, axes: Any, xlabels: list[str], name: str) -> Path:
    """Label success-rate axes alike, then save ``docs/images/NAME`` and close the figure."""
    import matplotlib.pyplot as plt

    for ax, xlabel in zip(axes, xlabels, strict=True):
        ax.set_xlabel(xlabel)
        ax.set_ylabel("evaluation success")
        ax.set_ylim(0, 1.02)
        ax.legend()
    fig.tight_layout()
    path = BENCHMARKS.parent / "docs" / "images" / name
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
