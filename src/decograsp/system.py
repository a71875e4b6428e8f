"""The grasping system: the paper's Algorithm 1, camera to gripper, in one loop.

Read this first. Every control step::

    frame      = camera.read()
    detections = detector.detect(frame)           # Mask R-CNN -> PCA -> calibration
    pose       = tracker.update(detections)       # the target, followed across frames
    s          = build_observation(pose, robot.state().tcp)   # the training env's builder
    a          = policy.predict(s)
    if |a| < EPSILON for TRIGGER_STEPS steps: grasp, and place the object outside
    else: robot.move_by(a * max step)
    (target lost: go home, look again and re-choose, at most ``redetections`` times)

The same loop runs on the simulated cell and on a real one: only the camera, robot and
detector passed in differ. The constants of the trigger and of the action scaling are the
training environment's own (:mod:`decograsp.policy.env`), so the policy acts exactly as it
was trained.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from decograsp.cameras.base import Camera
from decograsp.errors import UnreachableError
from decograsp.perception.detect import Detector
from decograsp.perception.tracking import (
    MIN_VISIBLE,
    Chooser,
    TargetTracker,
    largest_mask_ratio,
)
from decograsp.policy.env import EPSILON, MAX_STEP_XY, MAX_STEP_YAW, TRIGGER_STEPS
from decograsp.policy.evaluate import Controller
from decograsp.policy.observation import build_observation
from decograsp.robots.base import GRASP_Z, Robot
from decograsp.types import Detection, Frame

DESCENT_STEP = 0.02  # m per control step (descend variant)
DESCENT_FLOOR = GRASP_Z + 0.05  # m: the rest of the way is the grasp's own descent


@dataclass(frozen=True)
class LoopSettings:
    """Limits of one grasp attempt.

    Attributes:
        max_steps: Control steps before the attempt gives up (the training env allows 40;
            the vision loop gets more for re-detections and moving targets).
        lost_frames: Frames in a row without the target before it counts as lost.
        redetections: Times a lost target is looked for again from home (with the same
            choice rule) before the attempt ends as lost.
        latency: Seconds of compute time to let pass in the world between a frame and the
            motion it causes: ``None`` measures the loop's own compute time; only a
            simulated world needs it (a real one moves on by itself).
        descend: The paper's variant for moving objects: lower the TCP by
            ``DESCENT_STEP`` per control step while tracking (down to ``DESCENT_FLOOR``),
            so that the final grasp has less far to go.
    """

    max_steps: int = 60
    lost_frames: int = 5
    redetections: int = 2
    latency: float | None = 0.0
    descend: bool = False


@dataclass
class StepTimes:
    """Compute time of every control step, by stage, in seconds (one entry per step).

    ``frame`` is the camera read (a render in simulation), ``perception`` the detector and
    tracker, ``policy`` the observation and the policy's forward pass. The loop latency
    of the targets (docs/experiments.md) is perception + policy; the time a simulated
    world lets pass per step (``LoopSettings(latency=None)``) is all three.
    """

    frame: list[float] = field(default_factory=list)
    perception: list[float] = field(default_factory=list)
    policy: list[float] = field(default_factory=list)

    def add(self, frame: float, perception: float, policy: float) -> None:
        """Record one step."""
        self.frame.append(frame)
        self.perception.append(perception)
        self.policy.append(policy)

    def extend(self, other: StepTimes) -> None:
        """Append another record's steps."""
        self.frame += other.frame
        self.perception += other.perception
        self.policy += other.policy

    @property
    def loop(self) -> list[float]:
        """Perception + policy per step."""
        return [a + b for a, b in zip(self.perception, self.policy, strict=True)]


@dataclass(frozen=True)
class Attempt:
    """The outcome of one grasp attempt.

    Attributes:
        target_class: Class of the chosen target ("" if nothing was found).
        outcome: ``"grasped"``, ``"missed"`` (grasp closed on nothing or on another
            object), ``"nothing to grasp"``, ``"lost"``, ``"step limit"``.
        success: The chosen object was lifted (and then placed outside).
        steps: Control steps taken.
        compute_ms: Median compute time per step (perception + policy), milliseconds.
        held: Name of what the gripper lifted, when the robot can tell (simulation).
    """

    target_class: str
    outcome: str
    success: bool
    steps: int
    compute_ms: float
    held: str | None = None

    def as_dict(self) -> dict[str, object]:
        """JSON-ready fields."""
        return asdict(self)


class GraspingSystem:
    """Camera, detector, policy and robot, wired as the paper's Algorithm 1.

    Args:
        camera: Source of frames (simulated or RealSense).
        detector: Frame -> table-frame detections.
        policy: Anything with SB3's ``predict`` (the PPO policy or the scripted controller).
        robot: The arm and gripper (simulated or UR5 + RG2).
        wait: How to let ``seconds`` pass in a simulated world (None on real hardware).
        settings: Limits of an attempt.
        on_step: Called after every control step (videos, logs).
    """

    def __init__(
        self,
        camera: Camera,
        detector: Detector,
        policy: Controller,
        robot: Robot,
        wait: Callable[[float], None] | None = None,
        settings: LoopSettings | None = None,
        on_step: Callable[[], None] | None = None,
    ) -> None:
        self.camera, self.detector, self.policy, self.robot = camera, detector, policy, robot
        self.wait = wait
        self.settings = settings or LoopSettings()
        self.on_step = on_step
        self.times = StepTimes()
        self._look = (0.0, 0.0)  # frame and perception seconds of the last look in _choose

    def grasp(self, choose: Chooser = largest_mask_ratio, wanted: str | None = None) -> Attempt:
        """One closed-loop attempt: choose a target, track it, move, grasp, place.

        ``wanted``: the class a semantic grasp asks for; success then also needs the
        lifted object to be of that class (where the robot can tell, i.e. in simulation).
        Otherwise lifting the chosen object is success, whatever label perception gave it.
        """
        s = self.settings
        first, frame = self._choose(choose)
        if first is None:
            return Attempt("", "nothing to grasp", False, 0, 0.0)
        tracker = TargetTracker(first, frame.timestamp, s.lost_frames)
        small, compute, redetections = 0, [], s.redetections
        for step in range(1, s.max_steps + 1):
            if step > 1:  # the first frame was read to choose the target
                t0 = time.perf_counter()
                frame = self.camera.read()
                t1 = time.perf_counter()
                pose = tracker.update(
                    self.detector.detect(frame), frame.timestamp, self.robot.state().tcp
                )
                look = (t1 - t0, time.perf_counter() - t1)
            else:
                pose, look = first.pose, self._look
            if pose is None and redetections > 0:
                # Lost: look again from home, where the arm hides nothing, and re-choose.
                redetections -= 1
                self.robot.home()
                again, frame = self._look_and_choose(choose)
                if again is not None:
                    first, small = again, 0
                    tracker = TargetTracker(first, frame.timestamp, s.lost_frames)
                    pose, look = first.pose, self._look
            if pose is None:
                self.robot.home()
                return Attempt(first.class_name, "lost", False, step, _median_ms(compute))
            t2 = time.perf_counter()
            obs = build_observation(pose, self.robot.state().tcp)
            action, _ = self.policy.predict(obs, deterministic=True)
            action = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
            policy_s = time.perf_counter() - t2
            self.times.add(*look, policy_s)
            compute.append(look[1] + policy_s)
            self._let_time_pass(sum(look) + policy_s)
            small = small + 1 if float(np.linalg.norm(action)) < EPSILON else 0
            if small >= TRIGGER_STEPS:
                return self._grasp_now(first.class_name, wanted, step, _median_ms(compute))
            dz = 0.0
            if s.descend:
                dz = -min(DESCENT_STEP, max(0.0, self.robot.state().z - DESCENT_FLOOR))
            with contextlib.suppress(UnreachableError):  # refused before moving: decide anew
                self.robot.move_by(
                    action[0] * MAX_STEP_XY, action[1] * MAX_STEP_XY, action[2] * MAX_STEP_YAW, dz
                )
            if self.on_step is not None:
                self.on_step()
        self.robot.home()
        return Attempt(first.class_name, "step limit", False, s.max_steps, _median_ms(compute))

    def _choose(self, choose: Chooser) -> tuple[Detection | None, Frame]:
        """The target and the frame it was chosen in."""
        first, frame = self._look_and_choose(choose)
        if first is None or first.mask_ratio < MIN_VISIBLE:
            # Nothing seen, or the best target partly hidden - often by the arm itself:
            # look again from home, where the arm is out of the way, before committing.
            self.robot.home()
            first, frame = self._look_and_choose(choose)
        return first, frame

    def _look_and_choose(self, choose: Chooser) -> tuple[Detection | None, Frame]:
        t0 = time.perf_counter()
        frame = self.camera.read()
        t1 = time.perf_counter()
        first = choose(self.detector.detect(frame))
        self._look = (t1 - t0, time.perf_counter() - t1)
        return first, frame

    def _let_time_pass(self, measured: float) -> None:
        if self.wait is None:
            return
        latency = measured if self.settings.latency is None else self.settings.latency
        if latency > 0:
            self.wait(latency)

    def _grasp_now(
        self, target_class: str, wanted: str | None, steps: int, compute_ms: float
    ) -> Attempt:
        result = self.robot.grasp()
        # On hardware only "something was gripped" is known; in simulation, also what.
        ok = result.success and (wanted is None or result.object_class in (None, wanted))
        if result.success:
            self.robot.place_outside()
        else:
            self.robot.open_gripper()
            self.robot.home()
        outcome = "grasped" if ok else "missed"
        return Attempt(target_class, outcome, ok, steps, compute_ms, result.object_name)

    def clear(
        self, choose: Chooser = largest_mask_ratio, max_failures: int = 3, max_attempts: int = 30
    ) -> list[Attempt]:
        """Grasp until nothing is detected, ``max_failures`` fail in a row, or the limit."""
        attempts: list[Attempt] = []
        failures = 0
        while len(attempts) < max_attempts and failures < max_failures:
            attempt = self.grasp(choose)
            if attempt.outcome == "nothing to grasp":
                break
            attempts.append(attempt)
            failures = 0 if attempt.success else failures + 1
        return attempts


def _median_ms(seconds: list[float]) -> float:
    return round(1000 * float(np.median(seconds)), 1) if seconds else math.nan
