"""The grasping system: the paper's Algorithm 1, camera to gripper, in one loop.

Read this first. Once per attempt the target is chosen (largest mask ratio, or a named
class) and the arm goes to the hover height of training; then every control step::

    frame      = camera.read()
    detections = detector.detect(frame)           # Mask R-CNN -> PCA -> calibration
    pose       = tracker.update(detections)       # the target, followed across frames
    s          = build_observation(pose, robot.state().tcp)   # the training env's builder
    a          = policy.predict(s)
    if trigger(a): grasp (aimed), and place the object outside   # |a| < EPSILON, twice
    else: robot.move_by(a * max step)
    (target lost: go home, look again and re-choose, at most ``redetections`` times)

With depth, the grasp's height and a free landing for the fingers come from the choosing
look's depth image (:mod:`decograsp.loop.landing`); while clearing, the failed grasps are
remembered by object, so that none is repeated unchanged and a twice-failed object goes
last (:mod:`decograsp.loop.memory`).

The trigger, the action scaling and the motions are the training env's own
(:mod:`decograsp.policy.action`), so the policy acts exactly as it was trained; where the
grasp aims, :mod:`decograsp.loop.aiming`; frames, looks and what their compute costs,
:mod:`decograsp.loop.eyes`. With ``pipeline``, the next target is chosen while the arm
waits over the drop zone, out of view, and the arm goes straight to its hover point
(``LoopConfig.pipeline``). With ``passes`` (:mod:`decograsp.loop.passes`)
Mask R-CNN runs at its own rate and the tracker (:mod:`decograsp.perception.tracking`)
follows the target in every frame between them.

The same loop runs on the simulated cell and on a real one: only the camera, robot,
detector and clock differ (and ``identify``, in simulation: which true instance it chose).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable

import numpy as np

from decograsp.cameras.base import Camera
from decograsp.errors import UnreachableError
from decograsp.loop.aiming import aim_point, followed, go_to_hover, moved
from decograsp.loop.clock import Clock, WallClock
from decograsp.loop.config import AttemptLimits, LoopConfig
from decograsp.loop.eyes import Eyes
from decograsp.loop.landing import LandingPlanner
from decograsp.loop.memory import FailureMemory
from decograsp.loop.passes import DetectionPasses
from decograsp.loop.target import AttemptTarget, Look
from decograsp.loop.view import LoopView
from decograsp.perception.arm_filter import Silhouette
from decograsp.perception.choose import Chooser, confirmed, largest_mask_ratio, preferring
from decograsp.perception.detect import Detector
from decograsp.perception.tracking.base import make_tracker
from decograsp.perception.tracking.views import MIN_VISIBLE
from decograsp.policy.action import (
    Controller,
    clip_action,
    step_motion,
    stream_velocity,
    track_down,
)
from decograsp.policy.observation import build_observation
from decograsp.robots.base import GRASP_Z, Robot
from decograsp.robots.phases import Phase
from decograsp.types import Attempt, Detection, Frame, ObjectPose, Outcome, StepTimes


class GraspingSystem:
    """Camera, detector, policy and robot, wired as the paper's Algorithm 1.

    Args:
        camera: Source of frames (simulated or RealSense).
        detector: Frame -> table-frame detections.
        policy: Anything with SB3's ``predict`` (the PPO policy or the scripted controller).
        robot: The arm and gripper (simulated or UR5 + RG2).
        clock: How the world's time passes while the loop computes (default: real time).
        config: The loop's options (aim, descend, streaming, grasp planning, memory).
        limits: Limits of an attempt.
        on_step: Called after every control step (videos, logs).
        identify: Which ground-truth instance a detection in a frame is (simulation);
            None on a real cell.
        passes: Detection passes at their own rate, the target followed in every frame
            between them (:mod:`decograsp.loop.passes`); None: a pass on every frame.
        silhouette: The arm as the camera sees it; the template is matched beside it.
        view: Told every look, choice, step and attempt (:mod:`decograsp.loop.view`).
    """

    def __init__(
        self,
        camera: Camera,
        detector: Detector,
        policy: Controller,
        robot: Robot,
        clock: Clock | None = None,
        config: LoopConfig | None = None,
        limits: AttemptLimits | None = None,
        on_step: Callable[[], None] | None = None,
        identify: Callable[[Detection, Frame], str | None] | None = None,
        passes: DetectionPasses | None = None,
        silhouette: Silhouette | None = None,
        view: LoopView | None = None,
    ) -> None:
        self.camera, self.detector, self.policy, self.robot = camera, detector, policy, robot
        self.clock = clock or WallClock()
        self.config, self.limits = config or LoopConfig(), limits or AttemptLimits()
        self.on_step, self.identify, self.passes = on_step, identify, passes
        self.view = view or LoopView()
        self.eyes = Eyes(
            camera, detector, robot, self.clock, self.config, self.view, passes, silhouette
        )
        self._step_s = 0.0  # how long the last control step's motion took
        self.memory: FailureMemory | None = None  # the failures of the table being cleared
        self._planner: LandingPlanner | None = None
        self._out_of_view = False  # the arm waits above the drop zone (pipelined)

    @property
    def times(self) -> StepTimes:
        """Every control step's compute, by stage (kept by :mod:`decograsp.loop.eyes`)."""
        return self.eyes.times

    def grasp(self, choose: Chooser = largest_mask_ratio, wanted: str | None = None) -> Attempt:
        """One closed-loop attempt: choose a target, track it, move, grasp, place.

        ``wanted``: the class a semantic grasp asks for; success then also needs the
        lifted object to be of that class (where the robot can tell, i.e. in simulation).
        Otherwise lifting the chosen object is success, whatever label perception gave it.
        """
        with self.robot.timeline.during(Phase.approach):
            attempt = self._attempt(self._preferred(choose), wanted)
        self.view.attempted(attempt)
        return attempt

    def _attempt(self, choose: Chooser, wanted: str | None) -> Attempt:
        first, frame = self._choose(choose)
        if first is None:  # named as the class asked for, if any
            return Attempt(
                target_class=wanted or "",
                outcome=Outcome.NOTHING,
                success=False,
                steps=0,
                compute_ms=0.0,
            )
        self.view.chose(first)
        target = self._track(first, frame, self.limits.redetections)
        over = first.pose if self.config.pipeline else None
        stale = go_to_hover(self.robot, over)  # the choosing frame shows the world before it
        self._out_of_view = False
        step, started = 0, frame.timestamp
        while not self._spent(step, started):
            step += 1
            pose, look, elapsed = self.eyes.perceive(target, fresh=step > 1 or stale)
            if pose is None and target.redetections > 0:
                target, pose, look, elapsed = self._look_again(target, choose)
            if pose is None:
                self.robot.home()
                return self._no_grasp(target, Outcome.LOST, step)
            velocity = followed(target.tracker.velocity, self.config.aim)
            pose = moved(pose, velocity, elapsed)  # where it is now
            action, age = self._decide(pose, look, elapsed, target)
            fire = target.trigger.update(action)
            self.view.stepped(pose, self.robot.state(), action, fire)
            if fire and self.config.aim:
                state = self.robot.state()
                at = aim_point(pose, velocity, age, state, self.robot.grasp_speed)
                return self._grasp_now(target, wanted, step, at)
            self._step(action, velocity)  # on the trigger step too, as in the training env
            if fire:
                return self._grasp_now(target, wanted, step)
            if self.on_step is not None:
                self.on_step()
        self.robot.home()
        return self._no_grasp(target, Outcome.STEP_LIMIT, step)

    def clear(
        self,
        choose: Chooser = largest_mask_ratio,
        max_failures: int = 3,
        max_attempts: int = 30,
        on_attempt: Callable[[Attempt], None] | None = None,
    ) -> list[Attempt]:
        """Grasp until nothing is left to grasp, or the limit.

        With the failure memory, an object is tried at most ``max_failures`` times;
        without it, the table ends after ``max_failures`` failures in a row.
        ``on_attempt`` is called after each attempt (a live table, a log).
        """
        attempts: list[Attempt] = []
        failures = 0
        memory = self.config.memory
        self.memory = FailureMemory(max_tries=max_failures) if memory else None
        while len(attempts) < max_attempts and (memory or failures < max_failures):
            attempt = self.grasp(choose)
            if attempt.outcome == Outcome.NOTHING:
                break
            attempts.append(attempt)
            failures = 0 if attempt.success else failures + 1
            if on_attempt is not None:
                on_attempt(attempt)
        return attempts

    def _spent(self, steps: int, started: float) -> bool:
        """The attempt's budget is used up: its steps, or streamed, its seconds of frames."""
        streamed, s = self.config.stream, self.limits
        return self.eyes.frame_time - started >= s.max_track_s if streamed else steps >= s.max_steps

    # ------------------------------------------------------------------ the stages
    def _track(
        self,
        chosen: Detection,
        frame: Frame,
        redetections: int,
        velocity: tuple[float, float] | None = None,
    ) -> AttemptTarget:
        """Start following ``chosen`` (seen in ``frame``)."""
        lost, kind = self.limits.lost_frames, self.config.tracker
        tracker = make_tracker(kind, chosen, frame, self.camera.model, lost, velocity)
        instance = None if self.identify is None else self.identify(chosen, frame)
        return AttemptTarget(chosen, tracker, instance, redetections, frame.depth)

    def _where(self, target: AttemptTarget) -> tuple[ObjectPose, tuple[float, float]] | None:
        """The target now, in a new frame, and its motion (None: not in this frame)."""
        pose, _, elapsed = self.eyes.perceive(target, fresh=True)
        if pose is None:
            return None
        velocity = followed(target.tracker.velocity, self.config.aim)
        return moved(pose, velocity, elapsed), velocity

    def _look_again(
        self, target: AttemptTarget, choose: Chooser
    ) -> tuple[AttemptTarget, ObjectPose | None, Look, float]:
        """Lost: look again from home and re-choose.

        Not from the clear view: its extra motion lets a moving target get away; that is
        for hidden targets. The same object, most likely, moves on as it did.
        """
        self.robot.home()
        seen, frame = self.eyes.look_once()
        again = choose(seen)
        left = target.redetections - 1
        if again is None:
            target.redetections = left
            return target, None, self.eyes.look, self.eyes.look_elapsed
        self.view.chose(again)
        old = target.tracker
        same = again.class_name == old.class_name and old.measured
        new = self._track(again, frame, left, old.velocity if same else None)
        new.compute = target.compute
        go_to_hover(self.robot, again.pose if self.config.pipeline else None)
        return new, again.pose, self.eyes.look, self.eyes.look_elapsed

    def _decide(
        self, pose: ObjectPose, look: Look, elapsed: float, target: AttemptTarget
    ) -> tuple[np.ndarray, float]:
        """The action on ``pose``, ``elapsed`` s after its frame; the frame's age then."""
        t2 = time.perf_counter()
        obs = build_observation(pose, self.robot.state().tcp)
        action = clip_action(self.policy.predict(obs, deterministic=True)[0])
        policy_s = time.perf_counter() - t2
        age = self.eyes.computed(policy_s, 0.0)
        # The detection the action rests on: this frame's, or an earlier pass's.
        detection_age = self.eyes.frame_time - target.tracker.last_time + elapsed + age
        self.eyes.times.add(*look, policy_s, detection_age)
        target.compute.append(look[1] + policy_s)
        return action, age

    def _step(self, action: np.ndarray, velocity: tuple[float, float]) -> None:
        """Move by the scaled action, carried along with the target's motion."""
        z = self.robot.state().z
        if self.config.stream:
            self.robot.stream(stream_velocity(action, velocity, z, self.config.descend))
            return
        motion = step_motion(action, velocity, self._step_s, z, self.config.descend)
        with contextlib.suppress(UnreachableError):  # refused before moving: decide anew
            self._step_s = self.robot.move_by(*motion).duration

    def _grasp_now(
        self, target: AttemptTarget, wanted: str | None, steps: int, at: ObjectPose | None = None
    ) -> Attempt:
        if at is None:  # the paper's rule: straight down, at its fixed height
            where, z, variant, opening, contact = self.robot.state().tcp, GRASP_Z, None, None, None
        else:
            tried = () if self.memory is None else self.memory.tried(target.chosen)
            plan = self.planner.plan(at, target.chosen, target.depth, tried)
            where, z, variant, opening = plan.pose, plan.z, plan.variant, plan.opening
            contact = plan.contact
        carry = None
        if at is not None and self.config.stream:  # down with the target, in its frame
            carry = track_down(self.robot, lambda: self._where(target), z, contact)
            where = self.robot.state().tcp
        result = self.robot.grasp(None if at is None else where, z, opening, carry, contact)
        grasp = (round(where.x, 4), round(where.y, 4), round(where.theta, 3), round(z, 4))
        # On hardware only "something was gripped" is known; in simulation, also what.
        ok = result.success and (wanted is None or result.object_class in (None, wanted))
        if self.memory is not None:
            self.memory.record(target.chosen, variant, ok)
        removed: tuple[str, ...] | None = None if result.lifted is None else ()
        if result.success:
            removed = self.robot.place_outside(home=not self.config.pipeline)
            self._out_of_view = self.config.pipeline
        else:
            with self.robot.timeline.during(Phase.ret):
                self.robot.open_gripper()
                self.robot.home()
        return Attempt(
            target_class=target.chosen.class_name,
            outcome=Outcome.GRASPED if ok else Outcome.MISSED,
            success=ok,
            steps=steps,
            compute_ms=target.compute_ms,
            held=result.object_name,
            target_instance=target.instance,
            lifted=result.lifted,
            removed=removed,
            grasp=grasp,
            variant=variant,
        )

    def _no_grasp(self, target: AttemptTarget, outcome: Outcome, steps: int) -> Attempt:
        if self.memory is not None:
            self.memory.record(target.chosen, None, False)
        lifted = None if self.identify is None else ()
        return Attempt(
            target_class=target.chosen.class_name,
            outcome=outcome,
            success=False,
            steps=steps,
            compute_ms=target.compute_ms,
            target_instance=target.instance,
            lifted=lifted,
            removed=lifted,
        )

    # -------------------------------------------------------------- choosing a target
    @property
    def planner(self) -> LandingPlanner:
        """The grasp planner on the camera's model (built at first use: after connect)."""
        if self._planner is None:
            s = self.config
            self._planner = LandingPlanner(
                self.camera.model, self.robot.jaws, s.grasp_height, s.landing
            )
        return self._planner

    def _preferred(self, choose: Chooser) -> Chooser:
        """``choose``, after the memory's order and preferring a free landing."""
        if self.config.landing:  # on the depth of the look that ``choose`` is given
            choose = preferring(choose, lambda d: self.planner.is_free(d, self.eyes.depth))
        return choose if self.memory is None else self.memory.prefer(choose)

    def _choose(self, choose: Chooser) -> tuple[Detection | None, Frame]:
        """The target and the frame it was chosen in."""
        seen, frame = self.eyes.look_once()
        first = choose(seen)
        if not self._out_of_view and (first is None or first.mask_ratio < MIN_VISIBLE):
            # Nothing seen, or the best target partly hidden - often by the arm itself
            # (even at home, on the simulated cell): look again without it, before
            # committing, and believe that look where this one confirms it. Over the drop
            # zone the arm is out of view already.
            self.robot.clear_view()
            clear, clear_frame = self.eyes.look_once()
            self.robot.home()  # the policy starts from home's hover point, as on every attempt
            again = choose(confirmed(clear, seen))
            if again is not None:
                first, frame = again, clear_frame
        return first, frame
