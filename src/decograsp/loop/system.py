"""The grasping system: the paper's Algorithm 1, camera to gripper, in one loop.

Read this first. Once per attempt the target is chosen (largest mask ratio, or a named
class) and the arm goes to the hover height of training; then every control step::

    frame      = camera.read()
    detections = detector.detect(frame)           # Mask R-CNN -> PCA -> calibration
    pose       = tracker.update(detections)       # the target, followed across frames
    s          = build_observation(pose, robot.state().tcp)   # the training env's builder
    a          = policy.predict(s)
    if |a| < EPSILON for TRIGGER_STEPS steps: grasp (aimed), and place the object outside
    else: robot.move_by(a * max step)
    (target lost: go home, look again and re-choose, at most ``redetections`` times)

**Aiming the grasp.** The paper closes the jaws straight below wherever the trigger left
the TCP. The trigger tolerates |a| < 0.25, so the shipped policy leaves the TCP a median
11 mm (90th percentile 19 mm) from the object even with perfect poses; a simulated
grasp forgives that, but it adds to perception's error on thin or heavy objects, and a
moving object slides on for the 1-2 s of the descent. With ``LoopSettings(aim=True)``
(the default) the descent therefore goes, in one straight line, to where the target will
be when the jaws arrive: its tracked pose (a correction of at most one action step) moved
on by its tracked velocity. A moving target is also shown to the policy where it is at
decision time, and each step carries the TCP along with the target's motion, so that the
TCP keeps up and the trigger (trained on still objects) can fire. ``aim=False`` is the
paper's rule, kept for comparison.

The same loop runs on the simulated cell and on a real one: only the camera, robot and
detector passed in differ (and, in simulation, ``identify``: which ground-truth instance a
chosen detection is, for scoring). The constants of the trigger and of the action scaling
are the training environment's own (:mod:`decograsp.policy.env`), so the policy acts
exactly as it was trained.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from decograsp.cameras.base import Camera
from decograsp.errors import UnreachableError
from decograsp.geometry import wrap_half_turn
from decograsp.perception.detect import Detector
from decograsp.perception.tracking import (
    MIN_VISIBLE,
    Chooser,
    TargetTracker,
    confirmed,
    largest_mask_ratio,
)
from decograsp.policy.env import EPSILON, MAX_STEP_XY, MAX_STEP_YAW, TRIGGER_STEPS
from decograsp.policy.evaluate import Controller
from decograsp.policy.observation import build_observation
from decograsp.robots.base import GRASP_Z, HOVER_Z, Robot
from decograsp.types import Attempt, Detection, Frame, ObjectPose, StepTimes

DESCENT_STEP = 0.02  # m per control step (descend variant)
DESCENT_FLOOR = GRASP_Z + 0.05  # m: the rest of the way is the grasp's own descent
FOLLOW_SPEED = 0.01  # m/s: slower tracked motion is taken for measurement noise
HOVER_TOLERANCE = 0.01  # m: closer to HOVER_Z than this, the loop does not move there first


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
        aim: Aim the grasp at the target (see the module docstring); False: the paper's
            rule, straight down from where the trigger left the TCP.
    """

    max_steps: int = 60
    lost_frames: int = 5
    redetections: int = 2
    latency: float | None = 0.0
    descend: bool = False
    aim: bool = True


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
        identify: Which ground-truth instance a detection in a frame is (simulation);
            None on a real cell.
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
        identify: Callable[[Detection, Frame], str | None] | None = None,
    ) -> None:
        self.camera, self.detector, self.policy, self.robot = camera, detector, policy, robot
        self.wait = wait
        self.settings = settings or LoopSettings()
        self.on_step = on_step
        self.identify = identify
        self.times = StepTimes()
        self.compute_s = 0.0  # every look and policy call, measured (seconds)
        self.waited_s = 0.0  # what a simulated world was made to wait for compute
        self._look = (0.0, 0.0)  # frame and perception seconds of the last look in _choose
        self._target: str | None = None  # ground-truth instance of the current target
        self._step_s = 0.0  # how long the last control step's motion took

    def grasp(self, choose: Chooser = largest_mask_ratio, wanted: str | None = None) -> Attempt:
        """One closed-loop attempt: choose a target, track it, move, grasp, place.

        ``wanted``: the class a semantic grasp asks for; success then also needs the
        lifted object to be of that class (where the robot can tell, i.e. in simulation).
        Otherwise lifting the chosen object is success, whatever label perception gave it.
        """
        s = self.settings
        first, frame = self._choose(choose)
        if first is None:  # named as the class asked for, if any
            return Attempt(wanted or "", "nothing to grasp", False, 0, 0.0)
        self._target = self._instance(first, frame)
        tracker = TargetTracker(first, frame.timestamp, s.lost_frames)
        small, compute, redetections = 0, [], s.redetections
        stale = self._hover()  # the choosing frame shows the world before that motion
        for step in range(1, s.max_steps + 1):
            if step > 1 or stale:  # else the frame read to choose the target is current
                t0 = time.perf_counter()
                frame = self.camera.read()
                t1 = time.perf_counter()
                pose = tracker.update(
                    self.detector.detect(frame), frame.timestamp, self.robot.state().tcp
                )
                look = (t1 - t0, time.perf_counter() - t1)
                self.compute_s += sum(look)
            else:
                pose, look = first.pose, self._look
            if pose is None and redetections > 0:
                # Lost: look again from home and re-choose. (Not from the clear view: its
                # extra motion lets a moving target get away; that is for hidden targets.)
                redetections -= 1
                self.robot.home()
                again, frame = self._look_and_choose(choose)
                if again is not None:
                    # The same object, most likely: it moves on as it did.
                    same = again.class_name == tracker.class_name and tracker.measured
                    first, small = again, 0
                    self._target = self._instance(first, frame)
                    tracker = TargetTracker(
                        first, frame.timestamp, s.lost_frames, tracker.velocity if same else None
                    )
                    pose, look = first.pose, self._look
                    self._hover()
            if pose is None:
                self.robot.home()
                return self._no_grasp(first.class_name, "lost", step, compute)
            age = self._let_time_pass(sum(look), 1.0)  # the world moved on while we looked
            velocity = self._velocity(tracker)
            pose = _moved(pose, velocity, age)  # where the target is now
            t2 = time.perf_counter()
            obs = build_observation(pose, self.robot.state().tcp)
            action, _ = self.policy.predict(obs, deterministic=True)
            action = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
            policy_s = time.perf_counter() - t2
            self.compute_s += policy_s
            self.times.add(*look, policy_s)
            compute.append(look[1] + policy_s)
            age = self._let_time_pass(policy_s, 0.0)
            small = small + 1 if float(np.linalg.norm(action)) < EPSILON else 0
            trigger = small >= TRIGGER_STEPS
            if trigger and s.aim:
                at = self._aim(pose, velocity, age)
                return self._grasp_now(first.class_name, wanted, step, _median_ms(compute), at)
            self._step(action, velocity)  # on the trigger step too, as in the training env
            if trigger:
                return self._grasp_now(first.class_name, wanted, step, _median_ms(compute))
            if self.on_step is not None:
                self.on_step()
        self.robot.home()
        return self._no_grasp(first.class_name, "step limit", s.max_steps, compute)

    def _instance(self, chosen: Detection, frame: Frame) -> str | None:
        return None if self.identify is None else self.identify(chosen, frame)

    def _no_grasp(
        self, target_class: str, outcome: str, steps: int, compute: list[float]
    ) -> Attempt:
        lifted = None if self.identify is None else ()
        return Attempt(
            target_class,
            outcome,
            False,
            steps,
            _median_ms(compute),
            None,
            self._target,
            lifted,
            lifted,
        )

    def _choose(self, choose: Chooser) -> tuple[Detection | None, Frame]:
        """The target and the frame it was chosen in."""
        seen, frame = self._look_once()
        first = choose(seen)
        if first is None or first.mask_ratio < MIN_VISIBLE:
            # Nothing seen, or the best target partly hidden - often by the arm itself
            # (even at home, on the simulated cell): look again without it, before
            # committing, and believe that look where this one confirms it.
            self.robot.clear_view()
            clear, clear_frame = self._look_once()
            self.robot.home()  # the policy starts from home's hover point, as on every attempt
            again = choose(confirmed(clear, seen))
            if again is not None:
                first, frame = again, clear_frame
        return first, frame

    def _look_and_choose(self, choose: Chooser) -> tuple[Detection | None, Frame]:
        seen, frame = self._look_once()
        return choose(seen), frame

    def _look_once(self) -> tuple[list[Detection], Frame]:
        """One frame and its detections; their compute time is kept for the first step."""
        t0 = time.perf_counter()
        frame = self.camera.read()
        t1 = time.perf_counter()
        seen = self.detector.detect(frame)
        self._look = (t1 - t0, time.perf_counter() - t1)
        self.compute_s += sum(self._look)
        return seen, frame

    def _hover(self) -> bool:
        """Go to the hover height the policy was trained at; whether the arm moved.

        Home is higher, so the arm's silhouette in the overhead view is larger there, and
        the grasp's descent longer.
        """
        dz = HOVER_Z - self.robot.state().z
        if abs(dz) < HOVER_TOLERANCE:
            return False
        with contextlib.suppress(UnreachableError):
            self.robot.move_by(0.0, 0.0, 0.0, dz)
        return True

    def _let_time_pass(self, measured: float, share: float) -> float:
        """Let a simulated world catch up with the compute time; the seconds that passed.

        Called twice per step, after the look and after the policy; a fixed
        ``settings.latency`` is the whole step's, split by ``share`` (1 after the look,
        0 after the policy: perception is nearly all of it).
        """
        if self.wait is None:
            return measured  # a real world moved on by itself
        fixed = self.settings.latency
        latency = measured if fixed is None else fixed * share
        if latency > 0:
            self.wait(latency)
            self.waited_s += latency
        return latency

    def _velocity(self, tracker: TargetTracker) -> tuple[float, float]:
        """The target's tracked motion, when the loop aims and it is more than noise."""
        v = tracker.velocity
        return v if self.settings.aim and math.hypot(*v) >= FOLLOW_SPEED else (0.0, 0.0)

    def _step(self, action: np.ndarray, velocity: tuple[float, float]) -> None:
        """Move by the scaled action, carried along with the target's motion.

        The policy sees the target where it is now (a still object, as in training); the
        TCP also moves with the target for as long as the last step took, so that it
        keeps up and the trigger can fire on a moving target. In the descend variant the
        TCP is also lowered.
        """
        dz = 0.0
        if self.settings.descend:
            dz = -min(DESCENT_STEP, max(0.0, self.robot.state().z - DESCENT_FLOOR))
        carry = self._step_s
        with contextlib.suppress(UnreachableError):  # refused before moving: decide anew
            report = self.robot.move_by(
                action[0] * MAX_STEP_XY + velocity[0] * carry,
                action[1] * MAX_STEP_XY + velocity[1] * carry,
                action[2] * MAX_STEP_YAW,
                dz,
            )
            self._step_s = report.duration

    def _aim(self, pose: ObjectPose, velocity: tuple[float, float], age: float) -> ObjectPose:
        """Where the jaws should close on a target that was at ``pose`` ``age`` seconds ago.

        The correction from the TCP to the pose is capped at one action step, so one bad
        frame cannot send the grasp far; the target's motion is then added over ``age``
        plus the descent, whose duration depends on its own length (a fixed point).
        """
        state = self.robot.state()
        tcp = state.tcp
        dx, dy = pose.x - tcp.x, pose.y - tcp.y
        scale = min(1.0, MAX_STEP_XY / max(math.hypot(dx, dy), 1e-9))
        dyaw = float(np.clip(wrap_half_turn(pose.theta - tcp.theta), -MAX_STEP_YAW, MAX_STEP_YAW))
        x, y = tcp.x + dx * scale, tcp.y + dy * scale
        vx, vy = velocity
        drop, lead = state.z - GRASP_Z, 0.0
        for _ in range(10):  # converges by |v| / grasp_speed (< 1) per pass
            ahead = math.hypot(x + vx * (age + lead) - tcp.x, y + vy * (age + lead) - tcp.y)
            lead = math.hypot(ahead, drop) / self.robot.grasp_speed
        return ObjectPose(x + vx * (age + lead), y + vy * (age + lead), tcp.theta + dyaw)

    def _grasp_now(
        self,
        target_class: str,
        wanted: str | None,
        steps: int,
        compute_ms: float,
        at: ObjectPose | None = None,
    ) -> Attempt:
        result = self.robot.grasp(at)
        # On hardware only "something was gripped" is known; in simulation, also what.
        ok = result.success and (wanted is None or result.object_class in (None, wanted))
        removed: tuple[str, ...] | None = None if result.lifted is None else ()
        if result.success:
            removed = self.robot.place_outside()
        else:
            self.robot.open_gripper()
            self.robot.home()
        outcome = "grasped" if ok else "missed"
        return Attempt(
            target_class,
            outcome,
            ok,
            steps,
            compute_ms,
            result.object_name,
            self._target,
            result.lifted,
            removed,
        )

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


def _moved(pose: ObjectPose, velocity: tuple[float, float], seconds: float) -> ObjectPose:
    return ObjectPose(pose.x + velocity[0] * seconds, pose.y + velocity[1] * seconds, pose.theta)


def _median_ms(seconds: list[float]) -> float:
    return round(1000 * float(np.median(seconds)), 1) if seconds else math.nan
