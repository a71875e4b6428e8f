"""What one frame shows of a tracked target: the stages both trackers share.

- **gate** (:func:`gate`): the nearest detection of the target's class within the search
  radius of where the target is expected.
- **classify the view** (:class:`View`, :func:`classify_view`): *seen*, *occluded*,
  *partial* or *missed*. Only a seen view moves the target; in the others the prediction
  stands, and after ``lost_frames`` missed views in a row the target is lost
  (:class:`ViewCount`).
- **angle continuity** (:func:`continuous_theta`): a reading that crosses +-pi/2 by a
  little keeps the previous side, so the policy never sees a false half-turn.

The tuning constants are :class:`TrackerSettings`; docs/experiments.md ("Tracking: what
each rule is for") names the failure each rule answers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum

from decograsp.geometry import wrap_half_turn
from decograsp.objects.catalog import CATALOG
from decograsp.perception.tracking.kalman import FilterNoise
from decograsp.types import Detection, ObjectPose


@dataclass(frozen=True)
class TrackerSettings:
    """The tracker's tuning constants ("area" is the mask's pixel count).

    Attributes:
        max_jump: Search radius around the expected centre after a trusted view, m.
        min_visible: Share of the largest area seen below which a view is occluded.
        under_gripper: Distance from the TCP within which the arm hides the target, m.
        clean_view: Share of the largest area both views of a velocity measurement need.
        max_speed: The fastest a target moves (the belt tops at 0.1), m/s: how far one
            that changed course while unseen may be.
        max_radius: Most the search radius of a hidden moving target grows to, m.
        default_reach: Footprint half-length of a class the catalog does not know, m.
        wrap_hold: Distance past +-pi/2 within which a reading keeps its side, rad.
        detection_sigma: A seen detection's centre error, per axis, m.
        significance: Standard deviations of its velocity estimate by which a target must
            move for its motion to be believed.
        noise: The motion filter's model (:class:`~decograsp.perception.tracking.kalman.
            FilterNoise`).
    """

    max_jump: float = 0.06
    min_visible: float = 0.85
    under_gripper: float = 0.05
    clean_view: float = 0.95
    max_speed: float = 0.15
    max_radius: float = 0.25
    default_reach: float = 0.05
    wrap_hold: float = math.radians(10.0)
    # Measured: the per-axis spread (median |error| / 0.6745) of the shipped Mask R-CNN's
    # detections on moving dev scenes (benchmarks/tracker_error.py, BENCHMARKS.md); true
    # masks give about 1 mm.
    detection_sigma: float = 0.005
    significance: float = 3.0
    noise: FilterNoise = field(default_factory=FilterNoise)


DEFAULTS = TrackerSettings()
MIN_VISIBLE = DEFAULTS.min_visible  # the loop also looks again at a target chosen under it


class View(StrEnum):
    """What one frame shows of the target (the classify stage).

    Attributes:
        SEEN: A match visible enough (``min_visible``) to trust its centre.
        OCCLUDED: A match the arm cuts (its centre is biased), or no match where the
            target is expected right under the gripper (``under_gripper``).
        PARTIAL: No match, but something detected inside the target's footprint: the
            segmenter often labels the visible end of a half-hidden object another class.
        MISSED: Nothing of the target.
    """

    SEEN = "seen"
    OCCLUDED = "occluded"
    PARTIAL = "partial"
    MISSED = "missed"


def gate(
    detections: Sequence[Detection], class_name: str, expected: ObjectPose, radius: float
) -> Detection | None:
    """The gate stage: the nearest detection of ``class_name`` within ``radius`` metres.

    Args:
        detections: This frame's detections.
        class_name: The target's class; other classes never match.
        expected: Where the target is expected (its centre counts, not its angle).
        radius: Search radius, m.

    Returns:
        The match (the first of equally near ones), or None.
    """
    candidates = [
        (math.hypot(d.pose.x - expected.x, d.pose.y - expected.y), d)
        for d in detections
        if d.class_name == class_name
    ]
    candidates = [(dist, d) for dist, d in candidates if dist <= radius]
    return min(candidates, key=lambda c: c[0])[1] if candidates else None


def continuous_theta(
    measured: float, previous: float, wrap_hold: float = DEFAULTS.wrap_hold
) -> float:
    """``measured`` (an angle modulo a half turn) on ``previous``'s side of +-pi/2.

    Args:
        measured: This frame's angle reading, rad.
        previous: The target's angle so far, rad in [-pi/2, pi/2).
        wrap_hold: How far beyond +-pi/2 the result is held on ``previous``'s side, rad.

    Returns:
        The representative of ``measured`` nearest ``previous``, held just inside
        [-pi/2, pi/2) when it lies beyond the boundary by less than ``wrap_hold``;
        otherwise the wrapped reading itself (a real rotation).
    """
    theta = previous + wrap_half_turn(measured - previous)
    limit = math.pi / 2
    if limit <= abs(theta) < limit + wrap_hold:
        return math.copysign(limit - 1e-6, theta)
    return wrap_half_turn(theta)


def classify_view(
    match: Detection | None,
    detections: Sequence[Detection],
    expected: ObjectPose,
    gripper: ObjectPose | None,
    best_pixels: float,
    reach: float,
    settings: TrackerSettings = DEFAULTS,
) -> View:
    """The classify stage: what one frame shows of the target (see :class:`View`).

    ``match`` is the gate's; ``detections`` (any class) may give a partial sighting within
    ``reach`` m of ``expected``; ``gripper`` is the TCP (None: nothing is under it);
    ``best_pixels`` is the largest area seen of the target, the reference of visible shares.
    """
    if match is not None:
        cut = match.n_pixels < settings.min_visible * best_pixels
        return View.OCCLUDED if cut else View.SEEN
    if gripper is not None and (
        math.hypot(gripper.x - expected.x, gripper.y - expected.y) < settings.under_gripper
    ):
        return View.OCCLUDED
    if any(math.hypot(d.pose.x - expected.x, d.pose.y - expected.y) <= reach for d in detections):
        return View.PARTIAL
    return View.MISSED


def footprint_reach(class_name: str, settings: TrackerSettings = DEFAULTS) -> float:
    """Reach of a partial sighting, metres from the expected centre.

    Half the class's longest top-view side, at most ``max_jump``; ``default_reach`` for a
    class the catalog lacks.
    """
    cls = CATALOG.get(class_name)
    if cls is None:
        return settings.default_reach
    hx, hy, _ = cls.bounds()
    return min(max(hx, hy), settings.max_jump)


class ViewCount:
    """What a tracker's last views showed (``view``) and how many missed in a row."""

    view: View
    missed: int
    lost_frames: int

    @property
    def occluded(self) -> bool:
        """The last view showed the target hidden or cut, not missing (the prediction)."""
        return self.view in (View.OCCLUDED, View.PARTIAL)

    @property
    def lost(self) -> bool:
        """True once the target has been missed ``lost_frames`` times in a row."""
        return self.missed >= self.lost_frames
