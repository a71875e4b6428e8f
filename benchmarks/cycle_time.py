"""What a pick's time is made of: seconds per pick by phase, per speed profile and loop.

Every configuration clears the same multi-object dev tables with the shipped Mask R-CNN and
policy, interleaved table by table so that they share the machine's load. The simulated
arm and the loop charge each second of a trial's time to one phase
(:mod:`decograsp.robots.phases`): ``perception`` is the time the arm waits for the loop's
compute (Mask R-CNN on this machine's cores, the policy), so the figures depend on the
machine and the script must run alone on it. The phases add up to the trial's time, whose
picks per hour the experiment report gives.

    python benchmarks/cycle_time.py --configs pendant:paper,rated:paper,rated:pipelined
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
from dataclasses import replace
from pathlib import Path
from typing import Any

from decograsp.experiments import specs
from decograsp.experiments.settings import RunSettings
from decograsp.experiments.sim_cell import run_sim
from decograsp.loop.config import LoopConfig
from decograsp.perception.tracking.base import TrackerKind
from decograsp.robots.motion import ProfileName
from decograsp.robots.phases import Phase
from decograsp.splits import Split
from decograsp.storage import atomic_write_json
from report import BENCHMARKS, write_section

RAW = Path(__file__).resolve().parent / "results" / "cycle_time.json"
FIGURE = "cycle_time.png"
LOOPS: dict[str, dict[str, Any]] = {  # the loop's name -> its options
    "paper": {},  # from home each attempt: a Mask R-CNN pass and a rest-to-rest move a step
    "pipelined": {"pipeline": True},  # chosen from the drop zone, straight to its hover
    # and with passes at their own rate, each step streamed; passes on a device of their
    # own (a GPU beside the loop), or charged to the loop's own cores
    "streamed": {"pipeline": True, "tracker": TrackerKind.template},
    "streamed-inline": {"pipeline": True, "tracker": TrackerKind.template, "inline_passes": True},
}
PHASES = [p.value for p in Phase]
COLOURS = ["#9e9e9e", "#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f", "#edc948", "#b07aa1"]


def run_config(profile: str, loop: str, background: str, tables: int, seed: int) -> dict[str, Any]:
    """One configuration on ``tables`` dev tables of one colour: its picks and phases."""
    spec = replace(specs.get("multi-object"), backgrounds=(background,))
    config = LoopConfig(speed_profile=ProfileName(profile), **LOOPS[loop])
    report = run_sim(spec, RunSettings(tables, seed, Split.dev, config), progress=False)
    s = report.summary
    assert s is not None and s.picks is not None and s.phase_seconds is not None
    return {
        "profile": profile,
        "loop": loop,
        "background": background,
        "picks": s.picks,
        "grasps": list(s.grasps),
        "cleared": list(s.cleared or (0, 0)),
        "seconds": s.sim_seconds,
        "phases": s.phase_seconds,
    }


def totals(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of each configuration summed over the tables' colours."""
    out: dict[tuple[str, str], dict[str, Any]] = {}
    for r in rows:
        t = out.setdefault(
            (r["profile"], r["loop"]),
            {"profile": r["profile"], "loop": r["loop"], "picks": 0, "grasps": [0, 0],
             "cleared": [0, 0], "seconds": 0.0, "phases": dict.fromkeys(PHASES, 0.0)},
        )  # fmt: skip
        t["picks"] += r["picks"]
        t["seconds"] += r["seconds"]
        for key in ("grasps", "cleared"):
            t[key] = [a + b for a, b in zip(t[key], r[key], strict=True)]
        for phase, seconds in r["phases"].items():
            t["phases"][phase] += seconds
    return list(out.values())


def plot(configs: list[dict[str, Any]]) -> Path:
    """Stacked bars: seconds per pick by phase, one bar per configuration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.6))
    labels = [f"{c['profile']}\n{c['loop']}" for c in configs]
    bottom = [0.0] * len(configs)
    for phase, colour in zip(PHASES, COLOURS, strict=True):
        per_pick = [c["phases"][phase] / max(c["picks"], 1) for c in configs]
        ax.bar(labels, per_pick, bottom=bottom, label=phase, color=colour)
        bottom = [b + v for b, v in zip(bottom, per_pick, strict=True)]
    ax.set_ylabel("seconds per pick")
    ax.legend(fontsize=7, ncol=2, loc="upper right")
    ax.set_title("Where a pick's time goes (multi-object, dev tables)", fontsize=9)
    fig.tight_layout()
    path = BENCHMARKS.parent / "docs" / "images" / FIGURE
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def table(configs: list[dict[str, Any]]) -> str:
    """The Markdown table: picks per hour, success, and seconds per pick by phase."""
    head = "| profile | loop | picks/h | grasps | tables cleared | s/pick | " + " | ".join(PHASES)
    lines = [head + " |", "|" + "---|" * (6 + len(PHASES))]
    for c in configs:
        n = max(c["picks"], 1)
        phases = " | ".join(f"{c['phases'][p] / n:.2f}" for p in PHASES)
        rate = 3600 * c["picks"] / c["seconds"] if c["seconds"] else 0.0
        (g, gn), (t, tn) = c["grasps"], c["cleared"]
        lines.append(
            f"| {c['profile']} | {c['loop']} | {rate:.0f} ({c['picks']} picks in "
            f"{c['seconds']:.0f} s) | {g}/{gn} | {t}/{tn} | {c['seconds'] / n:.2f} | {phases} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tables", type=int, default=1, help="dev tables per colour")
    parser.add_argument("--seed", type=int, default=0, help="the dev scenes' seed")
    parser.add_argument(
        "--configs",
        default="pendant:paper,rated:paper,cobot:pipelined,rated:pipelined",
        help=f"profile:loop pairs; loops: {', '.join(LOOPS)}",
    )
    parser.add_argument("--backgrounds", default="white,brown,green")
    args = parser.parse_args()
    configs = [tuple(c.split(":")) for c in args.configs.split(",")]
    rows: list[dict[str, Any]] = []
    for background in args.backgrounds.split(","):  # interleaved: one load for all
        for profile, loop in configs:
            row = run_config(profile, loop, background, args.tables, args.seed)
            rows.append(row)
            print(f"{background}: {profile} {loop}: {row['picks']} picks in {row['seconds']} s")
            atomic_write_json(RAW, {"options": vars(args), "rows": rows})
    summed = totals(rows)
    figure = plot(summed)
    backgrounds = args.backgrounds.replace(",", ", ")
    write_section(
        "cycle_time",
        "## Where a pick's time goes (`cycle_time`)\n\n"
        f"Multi-object dev tables (seed {args.seed}, {args.tables} per colour: {backgrounds}), "
        "the shipped Mask R-CNN and policy; each configuration on the same tables, "
        "interleaved. Seconds per pick by phase (`decograsp.robots.phases`): "
        "`perception` is the arm waiting for the loop's compute on this machine; the "
        "phases add up to the trials' time. Loops: `paper`, every attempt from home, a Mask "
        "R-CNN pass and a rest-to-rest move per step; `pipelined` (`--pipeline`), the next "
        "target chosen over the drop zone and the arm straight to its hover; `streamed` "
        "(`--pipeline --tracker template`), each step streamed at camera rate, the Mask "
        "R-CNN passes on a device of their own beside the loop (not charged; "
        "`streamed-inline`, `--inline-passes`: on the loop's cores). Raw: "
        f"`{RAW.relative_to(RAW.parents[2])}`.\n\n"
        f"{table(summed)}\n\n![seconds per pick by phase]"
        f"({figure.relative_to(BENCHMARKS.parent)})",
    )


if __name__ == "__main__":
    main()
