"""The paper's experiments (section IV-B) as data: scenes, trials, success definitions.

:mod:`decograsp.experiments.runner` runs any of them.

A clearing trial **stops** after ``MAX_FAILURES`` failed attempts in a row, once nothing
is detected, or after ``2 x`` the number of objects attempts. What counts as a success,
and every rate, is defined once in :mod:`decograsp.experiments.scoring`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from decograsp.errors import ConfigError
from decograsp.sim.layouts import LayoutKind


class Task(StrEnum):
    """What a trial asks of the system."""

    single = "single"  # one object, one grasp
    clear = "clear"  # empty the table
    semantic = "semantic"  # grasp named classes one after the other
    moving = "moving"  # one sliding object


class Ordering(StrEnum):
    """The target order of clearing tasks."""

    mask_ratio = "mask_ratio"  # the paper's: largest visible share of the object first
    none = "none"  # any detection, drawn at random


MAX_FAILURES = 3
LATENCY_TARGET_MS = 150.0  # median loop latency (perception + policy) on 2 CPU cores
BACKGROUNDS = ("white", "brown", "green")


@dataclass(frozen=True)
class ExperimentSpec:
    """One experiment.

    Attributes:
        name: Command-line name.
        title: One line for the report.
        task: What a trial asks (:class:`Task`).
        layout: Layout family of :mod:`decograsp.sim.layouts`.
        trials: Default trials per condition.
        backgrounds: Table colours; every trial runs on each.
        class_name: The single class of ``single`` / ``moving`` tasks (None: random).
        n_objects: Objects per scene for multi-object tasks, inclusive range.
        disturb_at_step: Control step at which the arm is forced to an unseen joint
            configuration (``disturbance``).
        speeds: Belt speeds, m/s (``moving``).
        targets_per_trial: Named grasps per scene (``semantic``).
        paper: The paper's reported figures, for the report's side-by-side table.
        targets: This project's acceptance targets (shipped models, Mask R-CNN, no
            retraining): a minimum per summary key; ``per_background`` / ``per_speed``
            hold minima that every background / the named speed must reach.
    """

    name: str
    title: str
    task: Task
    layout: LayoutKind
    trials: int
    backgrounds: tuple[str, ...] = ("white",)
    class_name: str | None = None
    n_objects: tuple[int, int] = (10, 13)
    disturb_at_step: int | None = None
    speeds: tuple[float, ...] = ()
    targets_per_trial: int = 1
    random_arm_start: bool = False
    paper: dict[str, Any] = field(default_factory=dict)
    targets: dict[str, Any] = field(default_factory=dict)


SPECS: dict[str, ExperimentSpec] = {
    p.name: p
    for p in (
        ExperimentSpec(
            "transfer",
            "Corn (never trained on) at random poses, from random initial arm configurations",
            Task.single,
            LayoutKind.single,
            trials=20,
            class_name="corn",
            random_arm_start=True,
            paper={"success_rate": 1.0, "n_trials": 20},
            targets={"success_rate": 1.0},
        ),
        ExperimentSpec(
            "disturbance",
            "Mid-approach the arm is forced to an unseen joint configuration",
            Task.single,
            LayoutKind.single,
            trials=20,
            disturb_at_step=3,
            paper={"note": "qualitative: the policy recovers"},
            targets={"success_rate": 0.95},
        ),
        ExperimentSpec(
            "multi-object",
            "10-13 world objects scattered on the white, brown and green tables",
            Task.clear,
            LayoutKind.scattered,
            trials=10,
            backgrounds=BACKGROUNDS,
            paper={
                "grasp_success": {"brown": 1.0, "green": 1.0},
                "remove_completion": {"brown": 1.0, "green": 1.0},
            },
            targets={"per_background": {"grasp_success": 1.0, "remove_completion": 1.0}},
        ),
        ExperimentSpec(
            "clutter",
            "Dense clusters with occlusion, cleared in mask-ratio order",
            Task.clear,
            LayoutKind.cluster,
            trials=30,
            backgrounds=("brown",),
            n_objects=(8, 10),
            paper={"grasp_success": 0.937, "remove_completion": 0.8},
            targets={"grasp_success": 0.95, "remove_completion": 0.9},
        ),
        ExperimentSpec(
            "semantic",
            "12-13 objects; grasp a named class, 12 targets per scene",
            Task.semantic,
            LayoutKind.scattered,
            trials=5,
            n_objects=(12, 13),
            targets_per_trial=12,
            paper={"grasp_success": 1.0, "n_grasps": 60},
            targets={"named_success": 1.0},
        ),
        ExperimentSpec(
            "moving",
            "A toy mouse sliding in a straight line at 0-10 cm/s",
            Task.moving,
            LayoutKind.moving,
            trials=20,  # per speed: at 10, a rate moved by 20 points from one run to the next
            class_name="toy_mouse",
            speeds=(0.0, 0.02, 0.04, 0.05, 0.06, 0.08, 0.10),
            paper={"note": "grasps the moving mouse; per-speed rates not tabulated"},
            targets={"per_speed": {"0.05": {"success_rate": 0.9}, "0.08": {"success_rate": 0.8}}},
        ),
    )
}


def get(name: str) -> ExperimentSpec:
    """The protocol called ``name``.

    Raises:
        ConfigError: unknown name (the message lists the known ones).
    """
    if name not in SPECS:
        raise ConfigError(f"unknown experiment {name!r}; use one of {', '.join(SPECS)}")
    return SPECS[name]
