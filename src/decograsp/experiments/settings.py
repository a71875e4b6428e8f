"""What a run uses besides its experiment spec: recorded in the run file, matched on resume.

Both kinds refuse, on construction, values no run can use (no trials, a seed outside its
split, a latency that is not a finite number of milliseconds in range), with a
:class:`~decograsp.errors.ConfigError`: a library caller gets the typed error the command
line turns into one line.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from decograsp.errors import ConfigError
from decograsp.experiments.specs import Ordering
from decograsp.loop.build import CLEARING, ControllerKind, PerceptionKind, TrackerKind
from decograsp.splits import Split, job_seed, trial_seed
from decograsp.storage import SHIPPED_PERCEPTION, SHIPPED_POLICY

# A fixed loop latency above this leaves a moving object seconds of travel per step (off
# the table at any belt speed) and makes each step simulate that long.
MAX_LATENCY_MS = 2000.0


def _check_trials(trials: int) -> None:
    if not isinstance(trials, int) or trials < 1:
        raise ConfigError(f"--trials must be at least 1, got {trials!r}")


@dataclass(frozen=True)
class RunSettings:
    """A run on the simulated cell.

    Attributes:
        trials: Trials per condition (background, speed).
        seed: The scenes' ``--seed``: trial i draws ``job_seed(split, seed, i)``.
        split: The seed split of the scenes (:mod:`decograsp.splits`).
        perception: Mask R-CNN or the true masks.
        controller: The PPO policy or the scripted controller.
        ordering: The clearing order.
        latency_ms: A fixed loop latency for moving targets; None: the measured one.
        descend: The paper's z descent while tracking (moving).
        aim: Aim the grasp at the target (:mod:`decograsp.loop.aiming`); False: the
            paper's rule.
        perception_model: Segmenter folder (:func:`decograsp.storage.model_folder`).
        policy_model: Policy folder.
        depth_filter: Render depth and drop detections with no height above the table.
        arm_filter: Drop detections on the robot's own silhouette.
        grasp_height: The grasp height from depth (:mod:`decograsp.loop.landing`).
        landing: The fingers' free landing checked in depth, targets with one first.
        memory: Failed grasps remembered by object (:mod:`decograsp.loop.memory`).
        tray: A rim around the camera's view keeps objects in it (the cell's bound).
        tracker: A detection pass on every frame, or passes at their own rate with the
            target followed by a template between them (:mod:`decograsp.loop.passes`).
        inline_passes: With passes at their own rate, charge each pass to the loop's own
            cores (its time added to its step); False: a device of its own.
    """

    trials: int
    seed: int
    split: Split = Split.dev
    perception: PerceptionKind = PerceptionKind.maskrcnn
    controller: ControllerKind = ControllerKind.policy
    ordering: Ordering = Ordering.mask_ratio
    latency_ms: float | None = None
    descend: bool = False
    aim: bool = True
    perception_model: str = SHIPPED_PERCEPTION
    policy_model: str = SHIPPED_POLICY
    depth_filter: bool = False
    arm_filter: bool = False
    grasp_height: bool = CLEARING.grasp_height
    landing: bool = CLEARING.landing
    memory: bool = CLEARING.memory
    tray: bool = CLEARING.tray
    tracker: TrackerKind = TrackerKind.detections
    inline_passes: bool = False

    def __post_init__(self) -> None:
        """Raises ConfigError on trials, seed, split or latency no run can use."""
        _check_trials(self.trials)
        job_seed(self.split, self.seed, 0)
        ms = self.latency_ms
        if ms is not None and not (
            isinstance(ms, int | float) and math.isfinite(ms) and 0.0 <= ms <= MAX_LATENCY_MS
        ):
            raise ConfigError(f"--latency-ms {ms!r}: give 0 .. {MAX_LATENCY_MS:g} ms")


@dataclass(frozen=True)
class RealRunSettings:
    """A run on a real UR5 + RG2 + RealSense cell.

    Attributes:
        trials: Trials per condition (speed).
        seed: Seed of the semantic targets and random orders: trial i draws
            ``trial_seed(seed, i)``.
        robot_ip: UR controller address.
        gripper_ip: OnRobot Compute Box address.
        calibration: File from ``decograsp calibrate``.
        execute: Move the robot; False: a dry run (every motion planned and logged).
        perception_model: Segmenter folder.
        policy_model: Policy folder.
        depth_filter: Stream depth and drop detections with no height above the table.
        arm_filter: Drop detections on the robot's own silhouette.
        grasp_height: The grasp height from depth (:mod:`decograsp.loop.landing`).
        landing: The fingers' free landing checked in depth, targets with one first.
        memory: Failed grasps remembered by object (:mod:`decograsp.loop.memory`).
        tracker: A detection pass on every frame, or passes on a worker thread with the
            target followed in every frame between them and each step streamed
            (``speedL``).
    """

    trials: int
    seed: int
    robot_ip: str
    gripper_ip: str
    calibration: str
    execute: bool = False
    perception_model: str = SHIPPED_PERCEPTION
    policy_model: str = SHIPPED_POLICY
    depth_filter: bool = False
    arm_filter: bool = False
    grasp_height: bool = CLEARING.grasp_height
    landing: bool = CLEARING.landing
    memory: bool = CLEARING.memory
    tracker: TrackerKind = TrackerKind.detections

    # What a real run always uses, named as a simulated run's settings name it.
    perception = PerceptionKind.maskrcnn
    controller = ControllerKind.policy
    ordering = Ordering.mask_ratio
    aim = True
    descend = False

    def __post_init__(self) -> None:
        """Raises ConfigError on trials or a seed no run can use."""
        _check_trials(self.trials)
        trial_seed(self.seed, 0)


# What a run file written before these settings existed ran with, whatever the defaults
# are now.
BEFORE_THEY_EXISTED: dict[str, object] = {
    "depth_filter": False,
    "arm_filter": False,
    "grasp_height": False,
    "landing": False,
    "memory": False,
    "tray": False,
    "tracker": "detections",
    "inline_passes": False,
}


def settings_from_json(d: Mapping[str, object]) -> RunSettings | RealRunSettings:
    """The settings a run file records (a real run's name its robot).

    Raises:
        ConfigError: settings of neither kind.
    """
    known = {f.name for f in fields(RealRunSettings if "robot_ip" in d else RunSettings)}
    kwargs: dict[str, Any] = {**BEFORE_THEY_EXISTED, **d}
    kwargs = {k: v for k, v in kwargs.items() if k in known}
    try:
        if "robot_ip" in d:
            kwargs["tracker"] = TrackerKind(kwargs["tracker"])
            return RealRunSettings(**kwargs)
        for name, kind in (
            ("split", Split),
            ("perception", PerceptionKind),
            ("controller", ControllerKind),
            ("ordering", Ordering),
            ("tracker", TrackerKind),
        ):
            if name in kwargs:
                kwargs[name] = kind(kwargs[name])
        return RunSettings(**kwargs)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"not a run's settings: {e}") from None
