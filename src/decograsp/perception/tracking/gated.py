"""The paper's loop's tracker: a detection pass on every frame, gated to the target.

:meth:`TargetTracker.update` runs the stages of :mod:`~decograsp.perception.tracking.views`
(gate, classify the view, angle continuity) on each frame's detections; the target's
velocity is the motion filter's (:class:`~decograsp.perception.tracking.kalman.
MotionFilter`), fed the clean views, so the prediction follows a moving object and not the
noise of a still one. A seen view gives the target its pose as seen.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from decograsp.perception.tracking.kalman import FilterNoise, Measurement, MotionFilter
from decograsp.perception.tracking.views import (
    TrackerSettings,
    View,
    ViewCount,
    classify_view,
    continuous_theta,
    footprint_reach,
    gate,
)
from decograsp.types import Detection, ObjectPose

# Views come about a second apart in the paper's loop (a pass and a move each), so the
# filter's model must be stiffer than at camera rate: with the frame-rate model (accel
# 0.02) the velocity may wander by 2 cm/s between views and a 2 cm/s target never becomes
# significant. Chosen on dev (docs/experiments.md, "One velocity estimator").
SPARSE_VIEWS = TrackerSettings(noise=FilterNoise(accel=0.005))


class TargetTracker(ViewCount):
    """Follows one chosen object across frames (the stages: see the module docstring).

    Args:
        first: The chosen detection.
        timestamp: Capture time of its frame, seconds.
        lost_frames: Missed views in a row before the target is lost.
        velocity: The target's velocity, m/s, where it is known already (the same object
            chosen again after it was lost); None: measured from the views to come.
        settings: The tuning constants; None: :data:`SPARSE_VIEWS`.

    Attributes:
        class_name: The target's class; only detections of it match.
        last: The last seen detection (its angle made continuous).
        last_time: Capture time of ``last``, seconds.
        best_pixels: The largest area seen, the reference of the visible shares. A first
            view already cut by the arm counts at its full area M = m / r.
        trusted: The last seen view was not cut; False only for a first view under
            ``min_visible``, whose centre may be off, so the gate looks twice as far.
        filter: The velocity stage: clean views fused in time
            (:class:`~decograsp.perception.tracking.kalman.MotionFilter`); None until
            the first clean view.
        handed_on: The velocity handed on at the start, if any.
        missed: Missed views in a row.
        view: What the last frame showed (:attr:`View.SEEN` before any update).
        reach: Footprint reach of a partial sighting, m (:func:`footprint_reach`).
    """

    def __init__(
        self,
        first: Detection,
        timestamp: float,
        lost_frames: int = 5,
        velocity: tuple[float, float] | None = None,
        settings: TrackerSettings | None = None,
    ) -> None:
        self.settings = settings = settings or SPARSE_VIEWS
        self.class_name = first.class_name
        self.last = first
        self.last_time = timestamp
        self.best_pixels = max(first.n_pixels, first.n_pixels / max(first.mask_ratio, 1e-3))
        self.trusted = first.n_pixels >= settings.min_visible * self.best_pixels
        self.handed_on = velocity
        self.filter: MotionFilter | None = None
        if first.n_pixels >= settings.clean_view * self.best_pixels:
            self._measure(first, timestamp)
        self.lost_frames = lost_frames
        self.missed = 0
        self.view = View.SEEN
        self.reach = footprint_reach(first.class_name, settings)

    @property
    def velocity(self) -> tuple[float, float]:
        """The planar velocity, m/s: the filter's, zero while it is not significant."""
        if self.filter is None:
            return self.handed_on or (0.0, 0.0)
        return self.filter.significant_velocity(self.settings.significance)

    @property
    def measured(self) -> bool:
        """A velocity is known (measured, or handed on): worth handing on after a loss."""
        return self.handed_on is not None or (self.filter is not None and self.filter.fused > 1)

    def predict(self, timestamp: float) -> ObjectPose:
        """Where the target is expected at ``timestamp``: the last pose moved on."""
        dt = max(0.0, timestamp - self.last_time)
        p, (vx, vy) = self.last.pose, self.velocity
        return ObjectPose(p.x + vx * dt, p.y + vy * dt, p.theta)

    def search_radius(self, timestamp: float) -> float:
        """The gate's radius at ``timestamp``, m.

        ``max_jump``, doubled while the estimate comes from a cut view (it may be off by a
        few centimetres); a moving target may also have turned while hidden, so the
        radius grows by twice its speed per second since the last seen view, up to
        ``max_radius``.
        """
        s = self.settings
        radius = s.max_jump if self.trusted else 2 * s.max_jump
        hidden_for = max(0.0, timestamp - self.last_time)
        return min(s.max_radius, radius + 2 * math.hypot(*self.velocity) * hidden_for)

    def classify(
        self, m: Detection | None, seen: Sequence[Detection], at: ObjectPose, tcp: ObjectPose | None
    ) -> View:
        """The classify stage: what this frame shows of the target (:func:`classify_view`)."""
        return classify_view(m, seen, at, tcp, self.best_pixels, self.reach, self.settings)

    def update(
        self,
        detections: Sequence[Detection],
        timestamp: float,
        gripper: ObjectPose | None = None,
        rgb: NDArray[np.uint8] | None = None,
    ) -> ObjectPose | None:
        """The target's pose at ``timestamp`` given this frame's detections.

        Args:
            detections: This frame's detections.
            timestamp: Capture time of the frame, seconds.
            gripper: Where the TCP is; a target expected right under it (within
                ``under_gripper``) is hidden by the arm, not missed.
            rgb: The frame (unused: no template).

        Returns:
            The seen pose, or the prediction; None once the target is lost.
        """
        expected = self.predict(timestamp)
        match = gate(detections, self.class_name, expected, self.search_radius(timestamp))
        self.view = self.classify(match, detections, expected, gripper)
        if self.view is View.SEEN and match is not None:
            return self._accept(match, timestamp)
        if self.view is View.MISSED:
            self.missed += 1
            return None if self.lost else expected
        return expected  # occluded or partial: still there, its seen centre biased

    def _accept(self, match: Detection, timestamp: float) -> ObjectPose:
        """A seen view: measure the velocity, keep the angle continuous, move the target.

        Only clean views measure: the centre of a mask the arm cuts is biased, and a still
        object would seem to move.
        """
        s = self.settings
        if match.n_pixels >= s.clean_view * self.best_pixels:
            self._measure(match, timestamp)
        previous = self.last.pose.theta
        # A round object's angle is arbitrary: keep the jaws' course. Others: continuity.
        if match.ambiguous:
            theta = previous
        else:
            theta = continuous_theta(match.pose.theta, previous, s.wrap_hold)
        match = replace(match, pose=ObjectPose(match.pose.x, match.pose.y, theta))
        self.last, self.last_time, self.missed, self.trusted = match, timestamp, 0, True
        self.best_pixels = max(self.best_pixels, match.n_pixels)
        return match.pose

    def _measure(self, seen: Detection, timestamp: float) -> None:
        """Fuse a clean view's centre (the first one starts the filter)."""
        p, sigma = seen.pose, self.settings.detection_sigma
        m = Measurement(timestamp, p.x, p.y, sigma)
        if self.filter is None:
            self.filter = MotionFilter(m, self.settings.noise, self.handed_on)
        else:
            self.filter.update(m)

    # The Tracker protocol's frame-rate hooks: this tracker has only detections.
    def track(
        self,
        rgb: NDArray[np.uint8],
        timestamp: float,
        gripper: ObjectPose | None,
        hidden: NDArray[np.bool_] | None = None,
    ) -> bool:
        """Between detection passes there is nothing to follow the target by: not found."""
        return False
