"""What a run uses besides its experiment spec: recorded in the run file, matched on resume."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from decograsp.errors import ConfigError
from decograsp.experiments.specs import Ordering
from decograsp.loop.build import ControllerKind, PerceptionKind
from decograsp.splits import Split
from decograsp.storage import SHIPPED_PERCEPTION, SHIPPED_POLICY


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
    """

    trials: int
    seed: int
    robot_ip: str
    gripper_ip: str
    calibration: str
    execute: bool = False
    perception_model: str = SHIPPED_PERCEPTION
    policy_model: str = SHIPPED_POLICY

    # What a real run always uses, named as a simulated run's settings name it.
    perception = PerceptionKind.maskrcnn
    controller = ControllerKind.policy
    ordering = Ordering.mask_ratio
    aim = True
    descend = False


def settings_from_json(d: Mapping[str, object]) -> RunSettings | RealRunSettings:
    """The settings a run file records (a real run's name its robot).

    Raises:
        ConfigError: settings of neither kind.
    """
    known = {f.name for f in fields(RealRunSettings if "robot_ip" in d else RunSettings)}
    kwargs: dict[str, Any] = {k: v for k, v in d.items() if k in known}
    try:
        if "robot_ip" in d:
            return RealRunSettings(**kwargs)
        for name, kind in (
            ("split", Split),
            ("perception", PerceptionKind),
            ("controller", ControllerKind),
            ("ordering", Ordering),
        ):
            if name in kwargs:
                kwargs[name] = kind(kwargs[name])
        return RunSettings(**kwargs)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"not a run's settings: {e}") from None
