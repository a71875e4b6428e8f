"""The loop's eyes: frames stamped with the arm, looks, and what their compute costs.

A *look* is one frame and its detections (choosing a target, looking again); a
*perceive* is one control step's view of the followed target: a detection pass on the
frame, or with passes at their own rate (:mod:`decograsp.loop.passes`) the template in
this frame and whatever pass has ended. Every second of compute is measured and charged
to the cell's time: the world moves on meanwhile (:mod:`decograsp.loop.clock`) and, unless
the arm streams, it waits (the ``perception`` phase of :mod:`decograsp.robots.phases`).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from decograsp.cameras.base import Camera
from decograsp.loop.clock import Clock
from decograsp.loop.config import LoopConfig
from decograsp.loop.passes import DetectionPasses, follow
from decograsp.loop.target import AttemptTarget, Look
from decograsp.loop.view import LoopView
from decograsp.perception.arm_filter import Silhouette
from decograsp.perception.detect import Detector
from decograsp.robots.base import Robot
from decograsp.robots.phases import Phase
from decograsp.types import Detection, Frame, ObjectPose, RobotState, StepTimes


class Eyes:
    """Camera, detector (and passes), and the compute they cost on the cell's clock.

    Attributes:
        compute_s: Every look's and policy call's compute, measured (seconds).
        times: Every control step's compute by stage.
        look: The last look's compute (frame, detection), seconds.
        look_elapsed: The seconds the world moved on during it.
        depth: The last look's depth image (None: the camera gives none).
        frame_time: The capture time of the last frame read.
    """

    def __init__(
        self,
        camera: Camera,
        detector: Detector,
        robot: Robot,
        clock: Clock,
        config: LoopConfig,
        view: LoopView,
        passes: DetectionPasses | None = None,
        silhouette: Silhouette | None = None,
    ) -> None:
        self.camera, self.detector, self.robot, self.clock = camera, detector, robot, clock
        self.config, self.view, self.passes, self.silhouette = config, view, passes, silhouette
        self.times = StepTimes()
        self.compute_s = 0.0
        self.look: Look = (0.0, 0.0)
        self.look_elapsed = 0.0
        self.depth: np.ndarray | None = None
        self.frame_time = 0.0

    def read(self) -> tuple[Frame, RobotState]:
        """A camera frame stamped with the arm's state (perception masks the robot out)."""
        arm = self.robot.state()
        frame = replace(self.camera.read(), arm=arm)
        self.frame_time = frame.timestamp
        return frame, arm

    def look_once(self) -> tuple[list[Detection], Frame]:
        """One frame and its detections; their compute is kept for the first step."""
        t0 = time.perf_counter()
        frame, _ = self.read()
        t1 = time.perf_counter()
        seen = self.detector.detect(frame)
        self.look = (t1 - t0, time.perf_counter() - t1)
        self.view.looked(frame, seen)
        self.depth = frame.depth
        self.look_elapsed = self.computed(sum(self.look), 1.0)
        return seen, frame

    def perceive(self, target: AttemptTarget, fresh: bool) -> tuple[ObjectPose | None, Look, float]:
        """Pose in a new frame (or the choosing one), the look's compute, seconds since it."""
        if not fresh:
            return target.chosen.pose, self.look, self.look_elapsed
        t0 = time.perf_counter()
        frame, arm = self.read()
        t1 = time.perf_counter()
        tracker, offloaded = target.tracker, 0.0
        if self.passes is not None:
            pose, offloaded = follow(tracker, self.passes, frame, arm.tcp, self.silhouette)
            self.view.looked(frame, ())
        else:  # the arm has not moved since the frame
            seen = self.detector.detect(frame)
            self.view.looked(frame, seen)
            pose = tracker.update(seen, frame.timestamp, arm.tcp)
        # A pass on the loop's own cores is the loop's compute; on a device of its own not.
        kept = 0.0 if self.config.inline_passes else offloaded
        look = (t1 - t0, time.perf_counter() - t1 - kept)
        return pose, look, self.computed(sum(look), 1.0)

    def computed(self, seconds: float, share: float) -> float:
        """Charge ``seconds`` of compute (``share`` of a step's) to the cell's time.

        The arm waits meanwhile, unless it streams. Returns the seconds the world moved on.
        """
        timeline = self.robot.timeline
        with timeline.during(timeline.phase if self.config.stream else Phase.perception):
            self.compute_s += seconds
            return self.clock.elapse(seconds, share)
