"""The experiment report: our results beside the paper's, built only from saved run JSONs.

``build_report(folder)`` reads every ``NAME.json`` the runner wrote into ``folder`` and
writes ``folder/REPORT.md`` plus its figures; rerunning it after more trials refreshes
everything. Nothing in the report is typed in by hand except the paper's own figures,
which live in the protocols (:mod:`decograsp.experiments.protocols`).
"""

from __future__ import annotations

import io
import json
from collections import Counter
from pathlib import Path
from typing import Any

from decograsp.experiments.protocols import PROTOCOLS
from decograsp.storage import atomic_write_bytes

REPORT = "REPORT.md"


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.1f} %"


def _paper(p: dict[str, Any], key: str) -> str:
    value = p.get(key)
    if isinstance(value, dict):
        return ", ".join(f"{k} {_pct(v)}" for k, v in value.items())
    if isinstance(value, float):
        return _pct(value)
    return str(p.get("note", "-")) if value is None else str(value)


def load_runs(folder: Path) -> dict[str, dict[str, Any]]:
    """Every run JSON in ``folder`` keyed by file stem (e.g. ``clutter``, ``clutter_none``)."""
    runs = {}
    for path in sorted(folder.glob("*.json")):
        data = json.loads(path.read_text())
        if isinstance(data, dict) and data.get("experiment") in PROTOCOLS:
            runs[path.stem] = data
    return runs


def _headline(runs: dict[str, dict[str, Any]]) -> list[str]:
    lines = [
        "| experiment | variant | trials | success rate | grasp success | remove completion "
        "| paper |",
        "|---|---|---|---|---|---|---|",
    ]
    for stem, r in runs.items():
        s = r["settings"]
        variant = f"{s['perception']} + {s['controller']}"
        if r["experiment"] == "clutter":
            variant += f", order {s['ordering']}"
        if r["experiment"] == "moving":
            variant += ", descend" if s["descend"] else ""
        variant += "" if s.get("aim", True) else ", paper's grasp (no aim)"
        paper = r.get("paper", {})
        ref = paper.get("grasp_success", paper.get("success_rate", paper.get("note", "-")))
        ref_text = _paper({"x": ref}, "x") if not isinstance(ref, str) else ref
        lines.append(
            f"| {r['experiment']} (`{stem}`) | {variant} | {r['n_trials']} | "
            f"{_pct(r['success_rate'])} | {_pct(r['grasp_success'])} | "
            f"{_pct(r.get('remove_completion'))} | {ref_text} |"
        )
    return lines


def _primary(r: dict[str, Any]) -> bool:
    """The run the paper's figures and our targets refer to: Mask R-CNN + PPO, paper order."""
    s = r["settings"]
    return (
        s.get("perception", "maskrcnn") == "maskrcnn"
        and s.get("controller", "policy") == "policy"
        and s.get("ordering", "mask_ratio") == "mask_ratio"
        and s.get("aim", True)
    )


def _count(rows: list[dict[str, Any]]) -> tuple[str, str]:
    """``"k/n"`` of grasps and of cleared tables over trial records."""
    grasps = sum(r["grasps_succeeded"] for r in rows)
    attempts = sum(r["grasp_attempts"] for r in rows)
    cleared = sum(r["objects_left"] == 0 for r in rows)
    g = f"{_pct(grasps / attempts) if attempts else '-'} ({grasps}/{attempts})"
    return g, f"{_pct(cleared / len(rows))} ({cleared}/{len(rows)})"


PAPER_TABLE_I = {  # the paper's Table I: grasp success and remove completion, with counts
    "brown": ("100 % (112/112)", "100 % (10/10)"),
    "green": ("100 % (120/120)", "100 % (10/10)"),
    "dense": ("93.7 % (104/111)", "80 % (8/10)"),
}


def _table_i(runs: dict[str, dict[str, Any]]) -> list[str]:
    """The paper's Table I (multiple-object removal) with our counts beside it.

    Runs of other variants (oracle masks, the scripted controller, ordering off) get
    their own rows, named by run, so the paper's column is compared with like only in the
    plain rows.
    """
    rows: list[tuple[str, str, list[dict[str, Any]]]] = []
    for stem, r in runs.items():
        tag = "" if _primary(r) else f" (`{stem}`)"
        if r["experiment"] == "multi-object":
            for bg in ("white", "brown", "green"):
                trials = [t for t in r["trials"] if t["background"] == bg]
                if trials:
                    rows.append((bg + tag, bg if not tag else "", trials))
        elif r["experiment"] == "clutter":
            rows.append(("dense" + tag, "dense" if not tag else "", r["trials"]))
    if not rows:
        return []
    lines = [
        "",
        "## Table I: multiple-object removal",
        "",
        "| scenario | grasp success (ours) | grasp success (paper) | remove completion (ours) "
        "| remove completion (paper) |",
        "|---|---|---|---|---|",
    ]
    for name, paper_row, trials in rows:
        g, c = _count(trials)
        pg, pc = PAPER_TABLE_I.get(paper_row, ("-", "-"))
        lines.append(f"| {name} | {g} | {pg} | {c} | {pc} |")
    return lines


def _target_rows(stem: str, r: dict[str, Any]) -> list[str]:
    rows = []

    def check(where: str, summary: dict[str, Any], minima: dict[str, float]) -> None:
        for key, minimum in minima.items():
            value = summary.get(key)
            met = value is not None and value >= minimum - 1e-9
            rows.append(
                f"| `{stem}` | {where}{key} >= {_pct(minimum)} | {_pct(value)} | "
                f"{'met' if met else '**missed**'} |"
            )

    targets = PROTOCOLS[r["experiment"]].targets
    check("", r, {k: v for k, v in targets.items() if not isinstance(v, dict)})
    for bg, summary in (r.get("per_background") or {}).items():
        check(f"{bg}: ", summary, targets.get("per_background", {}))
    for speed, minima in targets.get("per_speed", {}).items():
        check(f"{100 * float(speed):.0f} cm/s: ", (r.get("per_speed") or {}).get(speed, {}), minima)
    return rows


def _targets(runs: dict[str, dict[str, Any]]) -> list[str]:
    """Each target of the project beside what the primary runs measured."""
    rows = [row for stem, r in runs.items() if _primary(r) for row in _target_rows(stem, r)]
    fastest = []
    for stem, r in runs.items():
        ok = [float(v) for v, x in (r.get("per_speed") or {}).items() if x["success_rate"] >= 0.8]
        if ok:
            fastest.append(
                f"- `{stem}`: highest speed with >= 80 % success: {100 * max(ok):.0f} cm/s"
            )
    if not rows:
        return []
    return [
        "",
        "## Targets",
        "",
        "| run | target | measured | verdict |",
        "|---|---|---|---|",
        *rows,
        "",
        *fastest,
    ]


OUTCOMES = ("grasped", "missed", "lost", "step limit", "nothing to grasp")


def _outcomes(runs: dict[str, dict[str, Any]]) -> list[str]:
    """How every attempt ended, per run: where the failures come from."""
    lines = [
        "",
        "## Attempt outcomes",
        "",
        "`missed`: the grasp closed on nothing or on another object; `lost`: the target "
        "left perception for too many frames; `step limit`: no grasp within the step budget; "
        "`nothing to grasp`: no target found although objects were left.",
        "",
        "| run | " + " | ".join(OUTCOMES) + " |",
        "|---|" + "---|" * len(OUTCOMES),
    ]
    for stem, r in runs.items():
        counts = dict.fromkeys(OUTCOMES, 0)
        for t in r["trials"]:
            for a in t["attempts"]:
                counts[a["outcome"]] = counts.get(a["outcome"], 0) + 1
        lines.append(f"| {stem} | " + " | ".join(str(counts[o]) for o in OUTCOMES) + " |")
    return lines


def _hard_classes(runs: dict[str, dict[str, Any]]) -> list[str]:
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
        for t in r["trials"]:
            failed.update(a["target_class"] for a in t["attempts"] if not a["success"])
            left.update(t.get("left_classes", []))
        failed.pop("", None)
        if failed or left:
            lines.append(f"| {stem} | {top(failed)} | {top(left)} |")
    return lines


def _per_condition(runs: dict[str, dict[str, Any]], key: str, label: str) -> list[str]:
    lines: list[str] = []
    for stem, r in runs.items():
        table = r.get(key)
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
                f"| {cond} | {v['n_trials']} | {_pct(v['success_rate'])} | "
                f"{_pct(v['grasp_success'])} | {_pct(v.get('remove_completion'))} |"
            )
    return lines


def _speed_plot(runs: dict[str, dict[str, Any]], out: Path) -> str | None:
    moving = {k: r for k, r in runs.items() if r.get("per_speed")}
    if not moving:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    for stem, r in moving.items():
        speeds = sorted(r["per_speed"], key=float)
        ax.plot(
            [100 * float(v) for v in speeds],
            [r["per_speed"][v]["success_rate"] for v in speeds],
            "o-",
            label=stem,
        )
    ax.set_xlabel("object speed (cm/s)")
    ax.set_ylabel("success rate")
    ax.set_ylim(0, 1.05)
    ax.legend()
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    atomic_write_bytes(out / "moving_success.png", buf.getvalue())
    return "moving_success.png"


def build_report(folder: str | Path) -> Path:
    """Write ``folder/REPORT.md`` from the run JSONs in ``folder``."""
    folder = Path(folder)
    runs = load_runs(folder)
    lines = [
        "# decograsp experiment report",
        "",
        "The paper's experiments (section IV-B) in the simulated cell, with the shipped models "
        "and no retraining. Definitions: `docs/experiments.md`. Built by "
        "`decograsp experiments report` from the run JSONs beside this file.",
        "",
        "## Results beside the paper",
        "",
        *_headline(runs),
        *_table_i(runs),
        *_targets(runs),
        *_per_condition(runs, "per_background", "table"),
        *_per_condition(runs, "per_speed", "speed m/s"),
        *_outcomes(runs),
        *_hard_classes(runs),
    ]
    disturbed = [(k, r) for k, r in runs.items() if r.get("recovery_rate") is not None]
    if disturbed:
        lines += ["", "## Disturbance", ""]
        for stem, r in disturbed:
            lines.append(
                f"- `{stem}`: {r['n_disturbed']} trials disturbed, recovered and grasped in "
                f"{_pct(r['recovery_rate'])}"
            )
    lines += [
        "",
        "## Loop latency per control step (ms, p50 / p90 / p99)",
        "",
        "`loop` = perception + policy (the latency target: <= 150 ms median); `frame` is the "
        "camera read, a render in simulation.",
        "",
        "| run | loop | perception | policy | frame |",
        "|---|---|---|---|---|",
    ]

    def cell(ms: dict[str, float]) -> str:
        return " / ".join(str(ms.get(q, "-")) for q in ("p50", "p90", "p99")) if ms else "-"

    for stem, r in runs.items():
        stages = r.get("stage_ms", {})
        lines.append(
            f"| {stem} | {cell(r.get('loop_ms', {}))} | {cell(stages.get('perception', {}))} | "
            f"{cell(stages.get('policy', {}))} | {cell(stages.get('frame', {}))} |"
        )
    for picture, caption in (
        ("pca.png", "Perception on one multi-object scene: masks, PCA centres and main axes"),
        ("reward_curve.png", "The shipped policy's training curve"),
    ):
        if (folder / picture).is_file():
            lines += ["", f"![{caption}]({picture})"]
    plot = _speed_plot(runs, folder)
    if plot:
        lines += ["", "## Moving objects", "", f"![success against speed]({plot})"]
    gifs = sorted((folder / "videos").glob("*.gif")) if (folder / "videos").is_dir() else []
    if gifs:
        lines += ["", "## One episode per experiment", ""]
        lines += [f"![{g.stem}](videos/{g.name})" for g in gifs]
    lines.append("")
    return atomic_write_bytes(folder / REPORT, "\n".join(lines).encode())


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
