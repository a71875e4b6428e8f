"""The paper's Table I (multiple-object removal) with our counts beside it, row by row."""

from __future__ import annotations

from decograsp.experiments.breakdown import pct
from decograsp.experiments.labels import options, rule, shipped
from decograsp.experiments.records import RunReport, TrialRecord
from decograsp.experiments.scoring import cleared, strictly_cleared


def _count(rows: list[TrialRecord]) -> tuple[str, str, str]:
    """``"k/n"`` of grasps, of cleared and of strictly cleared tables over trial records."""
    grasps = sum(r.grasps_succeeded for r in rows)
    attempts = sum(r.grasp_attempts for r in rows)
    done = sum(cleared(r) for r in rows)
    strict = sum(strictly_cleared(r) for r in rows)
    g = f"{pct(grasps / attempts) if attempts else '-'} ({grasps}/{attempts})"
    n = len(rows)
    return g, f"{pct(done / n)} ({done}/{n})", f"{pct(strict / n)} ({strict}/{n})"


PAPER_TABLE_I = {  # the paper's Table I: grasp success and remove completion, with counts
    "brown": ("100 % (112/112)", "100 % (10/10)"),
    "green": ("100 % (120/120)", "100 % (10/10)"),
    "dense": ("93.7 % (104/111)", "80 % (8/10)"),
}


def table_i(runs: dict[str, RunReport]) -> list[str]:
    """The paper's Table I (multiple-object removal) with our counts beside it.

    Every row names its run and grasp rule. The paper's column is filled only for the
    shipped system (Mask R-CNN + PPO, the paper's order), with either rule; runs of other
    variants (oracle masks, the scripted controller, ordering off) have no paper figure.
    """
    rows: list[tuple[str, str, str, list[TrialRecord]]] = []
    for stem, r in runs.items():
        if r.experiment == "multi-object":
            scenarios = [
                (bg, [t for t in r.trials if t.background == bg])
                for bg in dict.fromkeys(t.background for t in r.trials)
            ]
        elif r.experiment == "clutter":
            scenarios = [("dense", r.trials)]
        else:
            continue
        for name, trials in scenarios:
            paper_row = name if shipped(r) else ""
            label = f"{rule(r)} grasp; {options(r)}"
            rows.append((f"{name} (`{stem}`)", label, paper_row, trials))
    if not rows:
        return []
    lines = [
        "",
        "## Table I: multiple-object removal",
        "",
        "Each row names the grasp rule and the options it had on; *the paper's loop* is the "
        "paper's grasp rule and stopping rule with none of ours, on the same scenes. Strict "
        "completion counts a table only if every object was removed by a grasp that "
        "targeted it.",
        "",
        "| scenario (run) | grasp rule; options | grasp success (ours) | grasp success (paper) "
        "| remove completion (ours) | strict completion (ours) | remove completion (paper) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, label, paper_row, trials in rows:
        g, c, strict = _count(trials)
        pg, pc = PAPER_TABLE_I.get(paper_row, ("-", "-"))
        lines.append(f"| {name} | {label} | {g} | {pg} | {c} | {strict} | {pc} |")
    return lines
