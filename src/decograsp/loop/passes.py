"""Mask R-CNN at its own rate, beside a loop that follows the target in every frame.

With ``LoopSettings(tracker="template")`` a detection pass runs on one frame and ends some
time later; meanwhile the loop goes on at camera rate with the template tracker
(:class:`~decograsp.perception.tracking.fused.FollowedTarget`), and the pass is fused, for its
own frame, when it ends (:func:`follow`).

- :class:`SimulatedPasses`: a simulated world stands still while Python runs, so a pass is
  computed at once, its wall time measured, and its result released to the first frame
  whose simulated time reaches the pass's frame time plus that time: a detector on its own
  core (or GPU) beside the loop's. The loop's own compute excludes it.
- :class:`ThreadedPasses`: a real cell's: the pass runs on a worker thread and is released
  when it finishes.
"""

from __future__ import annotations

import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from decograsp.perception.arm_filter import Silhouette
from decograsp.perception.detect import Detector
from decograsp.perception.tracking.base import Tracker
from decograsp.types import Detection, Frame, ObjectPose


@dataclass(frozen=True)
class Pass:
    """One finished detection pass.

    Attributes:
        frame: The frame it ran on (stamped with the arm's state).
        detections: What it found.
        seconds: Its compute time, measured.
    """

    frame: Frame
    detections: list[Detection]
    seconds: float


def timed_pass(detector: Detector, frame: Frame) -> Pass:
    """One detection pass on ``frame``, its compute time measured."""
    t0 = time.perf_counter()
    detections = detector.detect(frame)
    return Pass(frame, detections, time.perf_counter() - t0)


class DetectionPasses(Protocol):
    """Runs one detection pass at a time beside the loop."""

    seconds: list[float]  # every pass's compute time, measured

    @property
    def idle(self) -> bool:
        """No pass is running."""
        ...

    def start(self, frame: Frame) -> float:
        """Start a pass on ``frame`` if idle; the seconds the caller spent on it."""
        ...

    def finished(self, now: float) -> Pass | None:
        """The running pass, once it has ended by ``now`` (a frame's capture time)."""
        ...


@dataclass
class SimulatedPasses:
    """Passes computed at once and released at their frame's time plus their compute time."""

    detector: Detector
    seconds: list[float] = field(default_factory=list)
    _running: tuple[Pass, float] | None = None

    @property
    def idle(self) -> bool:
        """No pass is running."""
        return self._running is None

    def start(self, frame: Frame) -> float:
        """Compute a pass on ``frame`` now (if idle); the seconds it took."""
        if self._running is not None:
            return 0.0
        done = timed_pass(self.detector, frame)
        self.seconds.append(done.seconds)
        self._running = (done, frame.timestamp + done.seconds)
        return done.seconds

    def finished(self, now: float) -> Pass | None:
        """The pass, once ``now`` has reached the time it ends."""
        if self._running is None or now < self._running[1]:
            return None
        done, self._running = self._running[0], None
        return done


class ThreadedPasses:
    """Passes on a worker thread (a real cell); :meth:`close` waits for the last one."""

    def __init__(self, detector: Detector) -> None:
        self.detector = detector
        self.seconds: list[float] = []
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="detection")
        self._running: Future[Pass] | None = None

    @property
    def idle(self) -> bool:
        """No pass is running."""
        return self._running is None

    def start(self, frame: Frame) -> float:
        """Submit a pass on ``frame`` (if idle); the loop does not wait for it."""
        if self._running is None:
            self._running = self._pool.submit(self._run, frame)
        return 0.0

    def finished(self, now: float) -> Pass | None:
        """The pass, once its thread is done (its errors are raised here)."""
        if self._running is None or not self._running.done():
            return None
        running, self._running = self._running, None
        return running.result()

    def close(self) -> None:
        """Wait for the running pass and stop the thread."""
        self._pool.shutdown(wait=True)

    def _run(self, frame: Frame) -> Pass:
        done = timed_pass(self.detector, frame)
        self.seconds.append(done.seconds)
        return done


def follow(
    target: Tracker,
    passes: DetectionPasses,
    frame: Frame,
    gripper: ObjectPose | None,
    silhouette: Silhouette | None = None,
) -> tuple[ObjectPose | None, float]:
    """One frame of the detect-then-track loop.

    The template is found in ``frame`` (with ``silhouette``, on the pixels the arm, at the
    frame's joints, leaves seen); a pass that has ended meanwhile is fused for its own
    frame; a new pass starts on ``frame`` if none runs.

    Returns:
        The target's pose at the frame's time (None once it is lost), and the seconds the
        caller spent on a pass (a simulated detector's, not the loop's own compute).
    """
    arm = frame.arm
    hidden = None
    if silhouette is not None and arm is not None:
        hidden = silhouette.mask(np.asarray(arm.joints), arm.gripper_width)
    target.track(frame.rgb, frame.timestamp, gripper, hidden)
    done = passes.finished(frame.timestamp)
    if done is not None:
        seen, arm = done.frame, done.frame.arm
        target.update(done.detections, seen.timestamp, None if arm is None else arm.tcp, seen.rgb)
    offloaded = passes.start(frame)
    pose = None if target.lost else target.predict(frame.timestamp)
    return pose, offloaded
