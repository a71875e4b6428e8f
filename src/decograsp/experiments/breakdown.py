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
from decograsp.experiments.scoring import FATES
from decograsp.storage import atomic_write_bytes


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


def end_to_end_ratio(result: dict[str, Any]) -> str:
    """Episodes to the success level, pixels over poses, as the report states it."""
    if result["ratio"] is not None:
        return f"{result['ratio']:.1f}x"
    if result.get("ratio_lower_bound") is not None:
        return f"> {result['ratio_lower_bound']:.1f}x (lower bound: pixels never got there)"
    return "undefined (the pose agent did not reach the level)"


def end_to_end_lines(result: dict[str, Any], figure: str | None) -> list[str]:
    """The end-to-end baseline's section: the settings, a table per agent and the ratio."""
    cfg, level = result["config"], result["config"]["level"]
    lines = [
        "",
        "## End-to-end baseline: PPO from pixels vs from poses",
        "",
        # A result without its env's id was run before v1 (the jaws' angle representative).
        f"The paper's data-efficiency claim, measured: the same env "
        f"(`{result.get('env_id', 'decograsp/Grasp-v0')}`"
        f"{', kinematic approach steps' if cfg.get('kinematic') else ''}) and PPO settings "
        f"(the `fast` preset), seed {cfg['seed']}; poses: the paper's MLP, "
        f"{cfg['timesteps']} steps; pixels: {_pixel_agent(result)}. Evaluation every "
        f"{cfg['eval_every']} steps on the same {cfg['eval_episodes']} fixed episodes of the "
        f"{cfg.get('eval_split', 'dev')} split.",
        "",
        f"| observation | episodes to {100 * level:.0f} % | best success | final success "
        "| training episodes | wall s |",
        "|---|---|---|---|---|---|",
    ]
    for obs, curve in result["curves"].items():
        reached = result["episodes_to_level"][obs]
        last = curve[-1] if curve else {}
        best = max((e["success_rate"] for e in curve), default=None)
        lines.append(
            f"| {obs} | {reached if reached is not None else 'not reached'} | {pct(best)} | "
            f"{pct(last.get('success_rate'))} | {last.get('episodes', '-')} | "
            f"{last.get('wall_seconds', '-')} |"
        )
    lines += [
        "",
        f"Episodes to {100 * level:.0f} %, pixels over poses: **{end_to_end_ratio(result)}**.",
    ]
    if figure:
        lines += ["", f"![success against training episodes]({figure})"]
    return lines


def _pixel_agent(result: dict[str, Any]) -> str:
    """The pixel agent's settings and budget, in words."""
    cfg = result["config"]
    network = "a small CNN" if cfg.get("pixel_network") == "small" else "SB3's NatureCNN"
    size, stack = cfg.get("image_size", 64), cfg.get("frame_stack", 1)
    frames = f", {stack} frames stacked" if stack > 1 else ""
    if cfg.get("pixel_episodes_ratio") is not None:
        budget = (
            f"{result.get('pixel_episode_budget')} episodes "
            f"({cfg['pixel_episodes_ratio']:g}x the pose agent's to {100 * cfg['level']:.0f} %)"
        )
    else:
        budget = f"{cfg.get('pixel_timesteps') or cfg['timesteps']} steps"
    lr = f", base learning rate {cfg['pixel_lr']:g}" if "pixel_lr" in cfg else ""
    return f"{network} on the {size} x {size} overhead image{frames}{lr}, {budget}"


def end_to_end_plot(result: dict[str, Any], path: Path) -> str:
    """Evaluation success against training episodes, both agents."""
    series = {
        obs: ([e["episodes"] for e in c], [e["success_rate"] for e in c])
        for obs, c in result["curves"].items()
    }
    return _line_plot(series, "training episodes", "evaluation success", path)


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
        "| run | objects | " + " | ".join(FATES) + " |",
        "|---|---|" + "---|" * len(FATES),
    ]
    for stem, fates in rows:
        lines.append(
            f"| {stem} | {sum(fates.values())} | " + " | ".join(str(fates[f]) for f in FATES) + " |"
        )
    return lines


OUTCOMES = ("grasped", "missed", "lost", "step limit", "nothing to grasp")


def outcomes_table(runs: dict[str, RunReport]) -> list[str]:
    """How every attempt ended, per run: where the failures come from."""
    lines = [
        "",
        "## Attempt outcomes",
        "",
        "What the loop saw: `grasped`: the gripper held something (the target or a neighbour: "
        "grasp success tells them apart); `missed`: it closed on nothing (or, in semantic "
        "grasping, held the wrong class); `lost`: the target left perception for too many "
        "frames; `step limit`: no grasp within the step budget; `nothing to grasp`: no target "
        "found although objects were left.",
        "",
        "| run | " + " | ".join(OUTCOMES) + " |",
        "|---|" + "---|" * len(OUTCOMES),
    ]
    for stem, r in runs.items():
        counts = dict.fromkeys(OUTCOMES, 0)
        for t in r.trials:
            for a in t.attempts:
                counts[a.outcome] = counts.get(a.outcome, 0) + 1
        lines.append(f"| {stem} | " + " | ".join(str(counts[o]) for o in OUTCOMES) + " |")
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
