"""The paper's experiments (section IV-B) as data: scenes, trials, success definitions.

:mod:`decograsp.experiments.runner` runs any of them.

Definitions (also in ``docs/experiments.md``):

- a **grasp succeeds** when the gripper lifts an object clear of the table without closing
  fully (semantic grasps: an object of the named class); it is then carried out of the
  workspace and released (removed);
- **remove completion** (clearing tasks): the table is empty at the end of the trial;
- a clearing trial **stops** after ``MAX_FAILURES`` failed attempts in a row, or after
  ``2 x`` the number of objects attempts;
- ``success_rate`` = trials that reached their goal / trials; ``grasp_success`` =
  successful grasps / grasp attempts; ``named_success`` (semantic) = named targets
  grasped / named targets asked for, the paper's 60/60 (a class never found is no
  attempt, but a target missed).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from decograsp.errors import ConfigError

Task = Literal["single", "clear", "semantic", "moving"]
MAX_FAILURES = 3
LATENCY_TARGET_MS = 150.0  # median loop latency (perception + policy) on 2 CPU cores
BACKGROUNDS = ("white", "brown", "green")


@dataclass(frozen=True)
class Protocol:
    """One experiment.

    Attributes:
        name: Command-line name.
        title: One line for the report.
        task: ``single`` (one object, one grasp), ``clear`` (empty the table),
            ``semantic`` (grasp named classes one after the other), ``moving`` (one
            sliding object).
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
    layout: str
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


PROTOCOLS: dict[str, Protocol] = {
    p.name: p
    for p in (
        Protocol(
            "transfer",
            "Corn (never trained on) at random poses, from random initial arm configurations",
            "single",
            "single",
            trials=20,
            class_name="corn",
            random_arm_start=True,
            paper={"success_rate": 1.0, "n_trials": 20},
            targets={"success_rate": 1.0},
        ),
        Protocol(
            "disturbance",
            "Mid-approach the arm is forced to an unseen joint configuration",
            "single",
            "single",
            trials=20,
            disturb_at_step=3,
            paper={"note": "qualitative: the policy recovers"},
            targets={"success_rate": 0.95},
        ),
        Protocol(
            "multi-object",
            "10-13 world objects scattered on the white, brown and green tables",
            "clear",
            "scattered",
            trials=10,
            backgrounds=BACKGROUNDS,
            paper={
                "grasp_success": {"brown": 1.0, "green": 1.0},
                "remove_completion": {"brown": 1.0, "green": 1.0},
            },
            targets={"per_background": {"grasp_success": 1.0, "remove_completion": 1.0}},
        ),
        Protocol(
            "clutter",
            "Dense clusters with occlusion, cleared in mask-ratio order",
            "clear",
            "cluster",
            trials=10,
            backgrounds=("brown",),
            n_objects=(8, 10),
            paper={"grasp_success": 0.937, "remove_completion": 0.8},
            targets={"grasp_success": 0.95, "remove_completion": 0.9},
        ),
        Protocol(
            "semantic",
            "12-13 objects; grasp a named class, 12 targets per scene",
            "semantic",
            "scattered",
            trials=5,
            n_objects=(12, 13),
            targets_per_trial=12,
            paper={"grasp_success": 1.0, "n_grasps": 60},
            targets={"named_success": 1.0},
        ),
        Protocol(
            "moving",
            "A toy mouse sliding in a straight line at 0-10 cm/s",
            "moving",
            "moving",
            trials=10,
            class_name="toy_mouse",
            speeds=(0.0, 0.02, 0.04, 0.05, 0.06, 0.08, 0.10),
            paper={"note": "grasps the moving mouse; per-speed rates not tabulated"},
            targets={"per_speed": {"0.05": {"success_rate": 0.9}}},
        ),
    )
}


def summarise(trials: list[dict[str, Any]], p: Protocol) -> dict[str, Any]:
    """The headline rates over trials (overall, per background and per speed)."""

    def rates(rows: list[dict[str, Any]]) -> dict[str, Any]:
        # Six decimals: the report rounds to 0.1 %, and rounding twice can differ from a
        # count's own rate (119/121 is 98.3 %, but 0.9835 prints as 98.4 %).
        attempts = sum(r["grasp_attempts"] for r in rows)
        out = {
            "n_trials": len(rows),
            "success_rate": round(sum(r["success"] for r in rows) / len(rows), 6),
            "grasp_success": round(sum(r["grasps_succeeded"] for r in rows) / attempts, 6)
            if attempts
            else 0.0,
        }
        if p.task == "clear":
            out["remove_completion"] = round(
                sum(r["objects_left"] == 0 for r in rows) / len(rows), 6
            )
        if p.task == "semantic":
            # The paper's 60/60 counts named targets, found or not: a class perception never
            # finds ("nothing to grasp") is no grasp attempt, but it is a target missed.
            asked = sum(len(r["attempts"]) for r in rows)
            got = sum(a["success"] for r in rows for a in r["attempts"])
            out["named_success"] = round(got / asked, 6) if asked else 0.0
            out["named_targets"] = [got, asked]
        return out

    summary = rates(trials)
    if len(p.backgrounds) > 1:
        summary["per_background"] = {
            bg: rates([r for r in trials if r["background"] == bg])
            for bg in p.backgrounds
            if any(r["background"] == bg for r in trials)
        }
    if p.speeds:
        summary["per_speed"] = {
            f"{v:.2f}": rates([r for r in trials if r["speed"] == v])
            for v in p.speeds
            if any(r["speed"] == v for r in trials)
        }
    if p.disturb_at_step is not None:
        disturbed = [r for r in trials if r["disturbed"]]
        summary["recovery_rate"] = (
            round(sum(r["success"] for r in disturbed) / len(disturbed), 6) if disturbed else None
        )
        summary["n_disturbed"] = len(disturbed)
    return summary


def get(name: str) -> Protocol:
    """The protocol called ``name``.

    Raises:
        ConfigError: unknown name (the message lists the known ones).
    """
    if name not in PROTOCOLS:
        raise ConfigError(f"unknown experiment {name!r}; use one of {', '.join(PROTOCOLS)}")
    return PROTOCOLS[name]
