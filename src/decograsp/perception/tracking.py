"""Following the chosen target from frame to frame, once per control step.

The arm hangs between the overhead camera and the object during the approach, so the
target is often cut, hidden or mislabelled, and a moving one keeps moving meanwhile.
:meth:`TargetTracker.update` therefore runs four named stages on each frame:

1. **gate** (:func:`gate`): the nearest detection of the target's class within the search
   radius of where the target is expected (:meth:`TargetTracker.search_radius`).
2. **classify the view** (:class:`View`): *seen*, *occluded*, *partial* or *missed*. Only
   a seen view moves the target; in the others the prediction stands, and after
   ``lost_frames`` missed views in a row the target is lost.
3. **velocity** (:class:`VelocityEstimator`): measured between two clean views, used only
   once two measurements agree, so that the prediction follows a moving object and not
   the noise of a still one.
4. **angle continuity** (:func:`continuous_theta`): a reading that crosses +-pi/2 by a
   little keeps the previous side, so the policy never sees a false half-turn.

The tuning constants are :class:`TrackerSettings`; docs/experiments.md ("Tracking: what
each rule is for") names the failure each rule answers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import StrEnum

from decograsp.geometry import wrap_half_turn
from decograsp.objects.catalog import CATALOG
from decograsp.types import Detection, ObjectPose


@dataclass(frozen=True)
class TrackerSettings:
    """The tracker's tuning constants ("area" is the mask's pixel count).

    Attributes:
        max_jump: Search radius around the expected centre after a trusted view, m.
        min_visible: Share of the largest area seen below which a view is occluded.
        under_gripper: Distance from the TCP within which the arm hides the target, m.
        clean_view: Share of the largest area both views of a velocity measurement need.
        max_speed: Measured speed above which it is a glitch (the belt tops at 0.1), m/s.
        velocity_gain: Weight of a new velocity measurement in the smoothed estimate.
        turned: Distance off the prediction at which the target changed course, m.
        moving_speed: Speed two measurements in a row need for the target to move, m/s.
        moving_agree: Angle within which those two measurements' directions agree, rad.
        max_radius: Most the search radius of a hidden moving target grows to, m.
        default_reach: Footprint half-length of a class the catalog does not know, m.
        wrap_hold: Distance past +-pi/2 within which a reading keeps its side, rad.
    """

    max_jump: float = 0.06
    min_visible: float = 0.85
    under_gripper: float = 0.05
    clean_view: float = 0.95
    max_speed: float = 0.15
    velocity_gain: float = 0.5
    turned: float = 0.02
    moving_speed: float = 0.01
    moving_agree: float = math.radians(45.0)
    max_radius: float = 0.25
    default_reach: float = 0.05
    wrap_hold: float = math.radians(10.0)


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


class VelocityEstimator:
    """The target's smoothed planar velocity, from the motion between seen views.

    - **clean views**: a measurement needs this view and the previous one both clean
      (``clean_view``): the centre of a mask the arm cuts is biased, and a still object
      would seem to move. Speeds over ``max_speed`` are glitches and are dropped.
    - **agreement**: the estimate is reported (:attr:`velocity`) only once the target
      moves: two measurements in a row of at least ``moving_speed`` whose directions
      agree within ``moving_agree``. A handed-on velocity that fast moves at once.
    - **turn**: a measurement is taken whole when it is the first, or when the view was
      more than ``turned`` off the prediction (the target changed course); otherwise it
      is smoothed in with ``velocity_gain``.

    Args:
        settings: The tracker's constants.
        velocity: A velocity known already (m/s), handed on; None: none yet.
        clean: Whether the first view may start a measurement.

    Attributes:
        vx: Smoothed estimate along x, m/s, whether or not the target moves.
        vy: Smoothed estimate along y, m/s.
        measured: A velocity is known (measured, or handed on).
        moving: The estimate is reported (the agreement rule held once).
        last_raw: The last accepted measurement, m/s; None before the first.
        last_clean: Whether the last seen view was clean.
    """

    def __init__(
        self,
        settings: TrackerSettings = DEFAULTS,
        velocity: tuple[float, float] | None = None,
        clean: bool = False,
    ) -> None:
        self.settings = settings
        self.vx, self.vy = velocity or (0.0, 0.0)
        self.measured = velocity is not None
        self.moving = math.hypot(self.vx, self.vy) >= settings.moving_speed
        self.last_raw: tuple[float, float] | None = None
        self.last_clean = clean

    @property
    def velocity(self) -> tuple[float, float]:
        """The smoothed planar velocity estimate, m/s; zero until the target moves."""
        return (self.vx, self.vy) if self.moving else (0.0, 0.0)

    def observe(
        self, previous: ObjectPose, seen: ObjectPose, dt: float, off_course: float, clean: bool
    ) -> None:
        """Take one seen view into the estimate.

        Args:
            previous: The last seen pose.
            seen: This view's pose.
            dt: Seconds since ``previous``; views closer than a microsecond measure nothing.
            off_course: Distance of ``seen`` from the prediction, m (the turn rule).
            clean: Whether this view is clean.
        """
        if dt > 1e-6 and clean and self.last_clean:
            vx = (seen.x - previous.x) / dt
            vy = (seen.y - previous.y) / dt
            if math.hypot(vx, vy) <= self.settings.max_speed:
                self._measure(vx, vy, off_course)
        self.last_clean = clean

    def _measure(self, vx: float, vy: float, off_course: float) -> None:
        """Smooth in one measurement (m/s), or take it whole (first, or after a turn)."""
        s = self.settings
        self.moving = self.moving or self._agrees(vx, vy)
        self.last_raw = (vx, vy)
        gain = s.velocity_gain if self.measured and off_course <= s.turned else 1.0
        self.vx += gain * (vx - self.vx)
        self.vy += gain * (vy - self.vy)
        self.measured = True

    def _agrees(self, vx: float, vy: float) -> bool:
        """The agreement rule: this and the last measurement both fast, one direction."""
        a, s = self.last_raw, self.settings
        if a is None or min(math.hypot(*a), math.hypot(vx, vy)) < s.moving_speed:
            return False
        cos = (a[0] * vx + a[1] * vy) / (math.hypot(*a) * math.hypot(vx, vy))
        return cos >= math.cos(s.moving_agree)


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


class TargetTracker(ViewCount):
    """Follows one chosen object across frames (the stages: see the module docstring).

    Args:
        first: The chosen detection.
        timestamp: Capture time of its frame, seconds.
        lost_frames: Missed views in a row before the target is lost.
        velocity: The target's velocity, m/s, where it is known already (the same object
            chosen again after it was lost); None: measured from the views to come.
        settings: The tuning constants.

    Attributes:
        class_name: The target's class; only detections of it match.
        last: The last seen detection (its angle made continuous).
        last_time: Capture time of ``last``, seconds.
        best_pixels: The largest area seen, the reference of the visible shares. A first
            view already cut by the arm counts at its full area M = m / r.
        trusted: The last seen view was not cut; False only for a first view under
            ``min_visible``, whose centre may be off, so the gate looks twice as far.
        estimator: The velocity stage.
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
        settings: TrackerSettings = DEFAULTS,
    ) -> None:
        self.settings = settings
        self.class_name = first.class_name
        self.last = first
        self.last_time = timestamp
        self.best_pixels = max(first.n_pixels, first.n_pixels / max(first.mask_ratio, 1e-3))
        self.trusted = first.n_pixels >= settings.min_visible * self.best_pixels
        clean = first.n_pixels >= settings.clean_view * self.best_pixels
        self.estimator = VelocityEstimator(settings, velocity, clean=self.trusted and clean)
        self.lost_frames = lost_frames
        self.missed = 0
        self.view = View.SEEN
        self.reach = footprint_reach(first.class_name, settings)

    @property
    def velocity(self) -> tuple[float, float]:
        """The smoothed planar velocity estimate, m/s; zero until the target moves."""
        return self.estimator.velocity

    @property
    def measured(self) -> bool:
        """A velocity is known (measured, or handed on): worth handing on after a loss."""
        return self.estimator.measured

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
    ) -> ObjectPose | None:
        """The target's pose at ``timestamp`` given this frame's detections.

        Args:
            detections: This frame's detections.
            timestamp: Capture time of the frame, seconds.
            gripper: Where the TCP is; a target expected right under it (within
                ``under_gripper``) is hidden by the arm, not missed.

        Returns:
            The seen pose, or the prediction; None once the target is lost.
        """
        expected = self.predict(timestamp)
        match = gate(detections, self.class_name, expected, self.search_radius(timestamp))
        self.view = self.classify(match, detections, expected, gripper)
        if self.view is View.SEEN and match is not None:
            return self._accept(match, timestamp, expected)
        if self.view is View.MISSED:
            self.missed += 1
            return None if self.lost else expected
        return expected  # occluded or partial: still there, its seen centre biased

    def _accept(self, match: Detection, timestamp: float, expected: ObjectPose) -> ObjectPose:
        """A seen view: measure the velocity, keep the angle continuous, move the target."""
        s = self.settings
        clean = match.n_pixels >= s.clean_view * self.best_pixels
        off_course = math.hypot(match.pose.x - expected.x, match.pose.y - expected.y)
        dt = timestamp - self.last_time
        self.estimator.observe(self.last.pose, match.pose, dt, off_course, clean)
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
