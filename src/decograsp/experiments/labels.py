"""How the report names a run: its variant, grasp rule, options and test seed.

Every label is read from the run file's recorded settings, never typed in.
"""

from __future__ import annotations

from decograsp.experiments.records import RunReport
from decograsp.experiments.settings import RealRunSettings, RunSettings, settings_from_json
from decograsp.perception.tracking.base import TrackerKind
from decograsp.splits import JOBS_PER_SEED, split_seeds


def settings_of(r: RunReport) -> RunSettings | RealRunSettings:
    """The settings the run file records."""
    return settings_from_json(r.settings)


def options(r: RunReport) -> str:
    """The clearing options a run had on, or that it ran the paper's loop."""
    s = settings_of(r)
    loop = s.loop
    added = (
        ("depth height", loop.grasp_height),
        ("landing check", loop.landing),
        ("failure memory", loop.memory),
        ("tray", getattr(s, "tray", False)),  # a real cell's bound is not a setting
    )
    on = [name for name, value in added if value]
    if on:
        return " + ".join(on)
    return "the paper's loop" if not loop.aim else "no clearing options"


def seed_label(r: RunReport) -> str:
    """The run's test seed, marked when its scenes had been scored with other code.

    A test-split run from before the ledger is read from its scenes' seeds, and marked
    seen: its scenes may have been scored again with changing code.
    """
    if r.test_seed is not None:
        return f"{r.test_seed} (**seen**)" if r.seen else str(r.test_seed)
    if r.split == "test" and r.layout_seeds is not None:
        seed = (r.layout_seeds[0] - split_seeds("test").start) // JOBS_PER_SEED
        return f"{seed} (**seen**)"
    return "-"


def rule(r: RunReport) -> str:
    """Which grasp rule a run used: aimed (ours) or the paper's (straight down)."""
    return "aimed" if settings_of(r).loop.aim else "paper's"


def variant(r: RunReport) -> str:
    """Perception, controller, grasp rule, tracker, options and weights of a run."""
    s = settings_of(r)
    loop = s.loop
    text = f"{loop.perception} + {loop.controller}, {rule(r)} grasp"
    if r.experiment == "clutter":
        text += f", order {s.ordering}"
    if r.experiment == "moving" and loop.descend:
        text += ", descend"
    if loop.tracker != TrackerKind.detections:
        where = "on the loop's cores" if loop.inline_passes else "on a device of their own"
        text += f", {loop.tracker} tracker (Mask R-CNN passes {where})"
    text += ", " + options(r)
    if r.models is not None:  # which weights, so that runs of two models are told apart
        text += "".join(f"; {kind} {sha[:7]}" for kind, sha in sorted(r.models.items()))
    return text


SHARED_NOTE = " (shared): measured with other workers beside it, on shared cores."


def shared(r: RunReport) -> str:
    """A latency row's mark: its trials ran beside other workers (shared cores)."""
    return " (shared)" if any(e.workers > 1 for e in r.executions) else ""


def shipped(r: RunReport) -> bool:
    """Mask R-CNN + PPO in the paper's order: the system the paper's figures describe."""
    s = settings_of(r)
    loop = s.loop
    return (
        loop.perception == "maskrcnn" and loop.controller == "policy" and s.ordering == "mask_ratio"
    )


def primary(r: RunReport) -> bool:
    """The runs our targets refer to: the shipped system with the aimed grasp."""
    return shipped(r) and settings_of(r).loop.aim
