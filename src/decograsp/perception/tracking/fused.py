"""Following the chosen target in every frame: detections and a template, fused in time.

The detect-then-track tracker of the camera-rate loop (``--tracker template``; the paper's
loop uses :class:`~decograsp.perception.tracking.gated.TargetTracker`), and three sources
of truth:

- **detections**, whenever a Mask R-CNN pass ends (:meth:`FollowedTarget.update`), for the
  frame it was run on, which may be older than the frames tracked since: the gate and the
  view classes of :mod:`~decograsp.perception.tracking.views` decide whether the pass saw the
  target; a seen view is fused at its frame's time and renews the template;
- the **template** of the last clean view, found again in every camera frame
  (:class:`~decograsp.perception.tracking.template.MaskTemplate`);
- the **motion filter** (:class:`~decograsp.perception.tracking.kalman.MotionFilter`),
  which fuses both with their frames' capture times and predicts the target through the
  arm's occlusion and to any later time; the angle is the last seen view's, kept
  continuous. The target moves once the filter's velocity is significant
  (:meth:`~decograsp.perception.tracking.kalman.MotionFilter.significant_velocity`).
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from decograsp.cameras.model import PinholeCamera
from decograsp.errors import PerceptionError
from decograsp.perception.tracking.kalman import Measurement, MotionFilter
from decograsp.perception.tracking.template import MaskTemplate
from decograsp.perception.tracking.views import (
    DEFAULTS,
    TrackerSettings,
    View,
    ViewCount,
    classify_view,
    continuous_theta,
    footprint_reach,
    gate,
)
from decograsp.types import Detection, ObjectPose


@dataclass(frozen=True)
class FollowSettings:
    """The template's noise, and the constants shared with the paper's tracker.

    Attributes:
        template_sigma: A template match's centre error, per axis, m.
        template: Track the template between detections; False: detections only.
        views: The gate's, the view classes' and the motion filter's constants (the
            detections' noise among them).
    """

    # Measured as the detections' (TrackerSettings.detection_sigma): the per-axis spread
    # of the template's matches given to the filter, on moving dev scenes
    # (benchmarks/tracker_error.py, BENCHMARKS.md).
    template_sigma: float = 0.006
    template: bool = True
    views: TrackerSettings = DEFAULTS


class FollowedTarget(ViewCount):
    """One chosen object, followed across frames.

    Args:
        first: The chosen detection (with its mask, for the template).
        rgb: The image it was detected in.
        timestamp: That frame's capture time, seconds.
        camera: The camera model the detections were computed with.
        lost_frames: Frames in a row with no sign of the target (and it not under the
            gripper) before it is lost.
        velocity: The target's velocity, m/s, where it is known already; None: measured.
        settings: The noise model and limits.
    """

    def __init__(
        self,
        first: Detection,
        rgb: NDArray[np.uint8],
        timestamp: float,
        camera: PinholeCamera,
        lost_frames: int = 5,
        velocity: tuple[float, float] | None = None,
        settings: FollowSettings | None = None,
    ) -> None:
        self.settings = s = settings or FollowSettings()
        self.class_name = first.class_name
        self.camera = camera
        self.lost_frames = lost_frames
        self.best_pixels = max(first.n_pixels, first.n_pixels / max(first.mask_ratio, 1e-3))
        self.reach = footprint_reach(first.class_name, s.views)
        p = first.pose
        self.filter = MotionFilter(
            Measurement(timestamp, p.x, p.y, s.views.detection_sigma), s.views.noise, velocity
        )
        self.theta = p.theta
        self.handed_on = velocity is not None
        self.template: MaskTemplate | None = None
        self._renew(rgb, first)
        self.missed = 0
        self.view = View.SEEN
        self.last_time = timestamp  # capture time of the last detection fused

    # ------------------------------------------------------------------------ queries
    @property
    def velocity(self) -> tuple[float, float]:
        """The planar velocity, m/s: the filter's, or zero while it is not significant."""
        return self.filter.significant_velocity(self.settings.views.significance)

    @property
    def measured(self) -> bool:
        """A velocity is known: measured from two views, or handed on."""
        return self.handed_on or self.filter.fused > 1

    def predict(self, timestamp: float) -> ObjectPose:
        """Where the target is expected at ``timestamp``: moved on at :attr:`velocity`."""
        last = self.filter.last_time
        if timestamp < last:  # a late detection's frame: the belief then
            x, y = self.filter.predict(timestamp).position
            return ObjectPose(x, y, self.theta)
        (x, y), (vx, vy) = self.filter.predict(last).position, self.velocity
        return ObjectPose(x + vx * (timestamp - last), y + vy * (timestamp - last), self.theta)

    def search_radius(self, timestamp: float, sigma: float) -> float:
        """How far from the prediction a view of ``sigma`` is looked for at ``timestamp``, m.

        The filter's gate, widened by where a target that changed course since its last
        view could be at the tracker's ``max_speed`` (at most ``max_radius``): a view found
        out there is not fused at once but waits for the next to confirm the new course
        (:meth:`MotionFilter.update <decograsp.perception.motion_filter.MotionFilter.update>`).
        """
        v = self.settings.views
        since = max(0.0, timestamp - self.filter.last_time)
        return min(v.max_radius, self.filter.gate_radius(timestamp, sigma) + v.max_speed * since)

    # ------------------------------------------------------------------------ updates
    def track(
        self,
        rgb: NDArray[np.uint8],
        timestamp: float,
        gripper: ObjectPose | None,
        hidden: NDArray[np.bool_] | None = None,
    ) -> bool:
        """Find the template in the frame at ``timestamp``; whether it was found and fused.

        ``hidden``: where the arm covers the frame (its silhouette), left out of the match.
        """
        if self.template is None:
            return False
        sigma = self.settings.template_sigma
        expected = self.predict(timestamp)
        radius = self.search_radius(timestamp, sigma)
        match = self.template.locate(rgb, expected, radius, hidden)
        found = match is not None and self.filter.update(
            Measurement(timestamp, match.pose.x, match.pose.y, sigma)
        )
        self._count(found, expected, gripper)
        return found

    def update(
        self,
        detections: Sequence[Detection],
        timestamp: float,
        gripper: ObjectPose | None = None,
        rgb: NDArray[np.uint8] | None = None,
    ) -> ObjectPose | None:
        """Take a detection pass on the frame at ``timestamp`` (``rgb``: that frame).

        Returns:
            The target's pose at ``timestamp`` (seen, or predicted); None once lost.
        """
        s = self.settings
        sigma = s.views.detection_sigma
        expected = self.predict(timestamp)
        radius = self.search_radius(timestamp, sigma)
        match = gate(detections, self.class_name, expected, radius)
        self.view = classify_view(
            match, detections, expected, gripper, self.best_pixels, self.reach, s.views
        )
        if self.view is View.SEEN and match is not None:
            p = match.pose
            if self.filter.update(Measurement(timestamp, p.x, p.y, sigma)):
                self.last_time = max(self.last_time, timestamp)
                if not match.ambiguous:  # a round object's angle is arbitrary: keep the course
                    self.theta = continuous_theta(p.theta, self.theta, s.views.wrap_hold)
                clean = match.n_pixels >= s.views.clean_view * self.best_pixels
                self.best_pixels = max(self.best_pixels, match.n_pixels)
                if rgb is not None and clean:
                    self._renew(rgb, match)
                self.missed = 0
        elif self.view is View.MISSED:
            self.missed += 1
        return None if self.lost else self.predict(timestamp)

    # ---------------------------------------------------------------------- internals
    def _renew(self, rgb: NDArray[np.uint8], seen: Detection) -> None:
        """Take the template from a clean view (kept as it was when there is none)."""
        if not self.settings.template or seen.mask is None:
            return
        with contextlib.suppress(PerceptionError):  # a sliver of a mask: keep the last one
            self.template = MaskTemplate(rgb, seen, self.camera)

    def _count(self, found: bool, expected: ObjectPose, gripper: ObjectPose | None) -> None:
        """A frame with no sign of the target counts, unless it is under the gripper."""
        if found:
            self.missed = 0
            return
        views = self.settings.views
        if classify_view(None, (), expected, gripper, 0.0, 0.0, views) is View.MISSED:
            self.missed += 1
