"""The report's breakdowns and pictures: failures, fates, conditions, plots, baseline.

Where the failures are, where every object ended, tables per table colour and speed,
success plots, the end-to-end section and the PCA figure.

:mod:`decograsp.experiments.report` assembles REPORT.md from these and its headline
tables; everything here is drawn from saved run JSONs or the shipped models.
"""

from __future__ import annotations

import io
from collections import Counter
from pathlib import Path
from typing import Any

from decograsp.experiments.records import Count, Rates, RunReport
from decograsp.storage import atomic_write_bytes
from decograsp.types import Fate, Outcome


def pct(value: float | None) -> str:
    """A rate as the report prints it (0.1 %), ``-`` for none."""
    return "-" if value is None else f"{100 * value:.1f} %"


def ratio(value: float | None, counts: Count | None) -> str:
    """A rate with its counts: ``"83.3 % (100/120)"``."""
    if value is None:
        return "-"
    return pct(value) + (" ({}/{})".format(*counts) if counts else "")


def _line_plot(
    series: dict[str, tuple[list[float], list[float]]], xlabel: str, ylabel: str, path: Path
) -> str:
    """Success-rate lines, one per series, saved as ``path`` (returns its name)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    for label, (x, y) in series.items():
        ax.plot(x, y, "o-", label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_ylim(0, 1.05)
    ax.legend()
    return save_figure(fig, path)


def save_figure(fig: Any, path: Path) -> str:
    """Write a matplotlib figure as a PNG atomically and close it (returns its name)."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path.name


def speed_plot(runs: dict[str, RunReport], out: Path) -> str | None:
    """Success against belt speed for every run that has speeds (None: no such run)."""
    series = {}
    for stem, r in runs.items():
        per_speed = r.summary.per_speed if r.summary else None
        if per_speed:
            speeds = sorted(per_speed, key=float)
            series[stem] = (
                [100 * float(v) for v in speeds],
                [per_speed[v].success_rate for v in speeds],
            )
    if not series:
        return None
    return _line_plot(series, "object speed (cm/s)", "success rate", out / "moving_success.png")


def write_figures(folder: Path, perception_model: str, policy_model: str, seed: int = 0) -> None:
    """The PCA figure of one scene (shipped segmenter) and a copy of the reward curve."""
    import numpy as np

    from decograsp.cameras.sim import SimCamera
    from decograsp.perception.checkpoint import load_segmenter
    from decograsp.perception.overlay import draw_pca
    from decograsp.sim import layouts
    from decograsp.sim.scene import SceneConfig
    from decograsp.sim.world import SimWorld
    from decograsp.storage import atomic_write_image

    world = SimWorld(SceneConfig(background="brown"))
    layouts.apply(world, layouts.scattered(world, np.random.default_rng(seed)))
    with SimCamera(world, segmentation=False) as camera:
        rgb = camera.read().rgb
    found = load_segmenter(perception_model).predict(rgb)
    labels = [f"{p.class_name} {p.score:.2f}" for p in found]
    atomic_write_image(folder / "pca.png", draw_pca(rgb, [p.mask for p in found], labels))
    curve = Path(policy_model) / "reward_curve.png"
    if curve.is_file():
        atomic_write_bytes(folder / "reward_curve.png", curve.read_bytes())


def fates_table(runs: dict[str, RunReport]) -> list[str]:
    """Where every object ended, per run, from the simulator's ground truth."""
    rows = [(stem, r.summary.fates) for stem, r in runs.items() if r.summary and r.summary.fates]
    if not rows:
        return []
    lines = [
        "",
        "## Object fates",
        "",
        "Every object of every trial, where it ended (definitions above).",
        "",
        "| run | objects | " + " | ".join(Fate) + " |",
        "|---|---|" + "---|" * len(Fate),
    ]
    for stem, fates in rows:
        lines.append(
            f"| {stem} | {sum(fates.values())} | " + " | ".join(str(fates[f]) for f in Fate) + " |"
        )
    return lines


def outcomes_table(runs: dict[str, RunReport]) -> list[str]:
    """How every attempt ended, per run: where the failures come from."""
    lines = [
        "",
        "## Attempt outcomes",
        "",
        "What the loop saw: " + "; ".join(f"`{o}`: {o.meaning}" for o in Outcome) + ".",
        "",
        "| run | " + " | ".join(Outcome) + " |",
        "|---|" + "---|" * len(Outcome),
    ]
    for stem, r in runs.items():
        counts = dict.fromkeys(Outcome, 0)
        for t in r.trials:
            for a in t.attempts:
                counts[a.outcome] = counts.get(a.outcome, 0) + 1
        lines.append(f"| {stem} | " + " | ".join(str(counts[o]) for o in Outcome) + " |")
    return lines


def failed_classes(runs: dict[str, RunReport]) -> list[str]:
    """Which classes the failures involve: failed attempts' targets, and what was left."""
    lines = [
        "",
        "## Which objects failed",
        "",
        "Per run, the classes of failed attempts' targets (for `nothing to grasp` in semantic "
        "runs, the class asked for) and of the objects still on the table when a trial ended; "
        "the most frequent first, with counts.",
        "",
        "| run | failed targets | left on the table |",
        "|---|---|---|",
    ]

    def top(counts: Counter[str]) -> str:
        return ", ".join(f"{c} {n}" for c, n in counts.most_common(8)) or "-"

    for stem, r in runs.items():
        failed: Counter[str] = Counter()
        left: Counter[str] = Counter()
        for t in r.trials:
            failed.update(a.target_class for a in t.attempts if not a.success)
            left.update(t.left_classes or ())
        failed.pop("", None)
        if failed or left:
            lines.append(f"| {stem} | {top(failed)} | {top(left)} |")
    return lines


def per_condition(runs: dict[str, RunReport], key: str, label: str) -> list[str]:
    """One table per run of its rates by ``key`` (``per_background``, ``per_speed``)."""
    lines: list[str] = []
    for stem, r in runs.items():
        table: dict[str, Rates] | None = getattr(r.summary, key, None)
        if not table:
            continue
        lines += [
            "",
            f"**{stem}** by {label}:",
            "",
            f"| {label} | trials | success rate | grasp success | remove completion |",
            "|---|---|---|---|---|",
        ]
        for cond, v in table.items():
            lines.append(
                f"| {cond} | {v.n_trials} | {pct(v.success_rate)} | "
                f"{ratio(v.grasp_success, v.grasps)} | "
                f"{ratio(v.remove_completion, v.cleared)} |"
            )
    return lines
