"""Choosing the target among the detections, and following it from frame to frame.

**Choice** (once per grasp attempt):

- :func:`largest_mask_ratio` - the paper's clutter ordering: the object with the largest
  r = m / M is the least occluded, so it is grasped first. Ties (within
  ``RATIO_TIE`` = 0.05) go to the higher segmenter score, then to the object nearest the
  robot base (smallest y), whose grasp disturbs nothing still to be picked.
- :func:`named` - semantic grasping: the highest-scoring detection of a class, ties
  (within 0.05 in score) to the one nearest the gripper.

A second look (the clear view, when the first is empty or its best target partly
hidden) is believed only where the first confirms it: :func:`confirmed` keeps a detection
the first look also saw (same class, within ``MAX_JUMP``) or one scoring at least
``LONE_SCORE`` on its own. The clear view shows a frame the segmenter rarely sees, and a
phantom there (a milk carton at score 0.54 on a bare table) once cost a whole trial.

**Tracking** (every control step): :class:`TargetTracker` keeps the target's class and
matches the nearest detection of that class within ``MAX_JUMP`` of where it expects the
object. The arm hangs between the overhead camera and the object during the approach and
hides part of it, which biases the centre of a cut-down mask; a match whose visible area
falls below ``MIN_VISIBLE`` of the largest area seen is therefore treated as occluded and
only the prediction is used. The prediction is the last good pose moved by a smoothed
velocity estimate (zero for still objects, the belt speed for moving ones), measured
only between two clean views (at least ``CLEAN_VIEW`` of the area: the centre of a mask
the arm cuts is biased, and a still object would seem to move). The estimate is used
only once the target is known to move: two measurements in a row of at least
``MOVING_SPEED`` within ``MOVING_AGREE`` of one direction (one jumpy view of a still
remote control once read 1.1 cm/s, and while a disturbance hid it for 4 s its
prediction drifted 5 cm off). A measurement is taken
whole, not smoothed, when it is the first, or when the target turned up more than
``TURNED`` from where it was expected (a sliding object that bounced off an edge:
smoothing the old course in would leave the gripper behind it for several steps). A
target that moves may also have turned while it was hidden, so the search radius grows
by twice its speed for every second since the last good view (``MAX_RADIUS`` at most).
After
``lost_frames`` frames in a row with no match at all the target is lost, unless it is
expected right under the gripper (``UNDER_GRIPPER``), where the arm hides it completely,
or something is detected within the target's own footprint (half its longest top-view
side, from the catalog, and at most ``MAX_JUMP``): the segmenter often labels the visible
end of a half-hidden object as another class, so such a *partial sighting* keeps the
target (at its predicted pose) without moving it.
A target chosen in a view the arm already cut (mask ratio under ``MIN_VISIBLE``) is not
trusted: the search radius doubles until a clean view of it comes.

**Angle continuity**: an object's angle is defined modulo a half turn and reported in
[-pi/2, pi/2). For an object lying near +-pi/2, pixel noise flips the reading from one
end of the range to the other between frames, which the policy sees as a half-turn jump
and chases back and forth (a lemon at -89 deg never got grasped in 60 steps). The tracker
therefore keeps the side of the boundary the target was on while a reading crosses it by
less than ``WRAP_HOLD``, and accepts the wrap only beyond that (a real rotation).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace

from decograsp.geometry import wrap_half_turn
from decograsp.objects.catalog import CATALOG
from decograsp.types import Detection, ObjectPose

RATIO_TIE = 0.05
SCORE_TIE = 0.05
MAX_JUMP = 0.06  # m between expected and detected centre
MIN_VISIBLE = 0.85  # fraction of the largest visible area still trusted
UNDER_GRIPPER = 0.05  # m: a target this close under the TCP may vanish behind the arm
CLEAN_VIEW = 0.95  # fraction of it needed for a velocity measurement
MAX_SPEED = 0.15  # m/s: faster "motion" is a measurement glitch (the belt tops at 0.1)
VELOCITY_GAIN = 0.5  # weight of a new velocity measurement in the smoothed estimate
TURNED = 0.02  # m off the prediction: the target changed course, its old velocity is void
MOVING_SPEED = 0.01  # m/s: two measurements in a row this fast, and agreeing, mean it moves
MOVING_AGREE = math.radians(45.0)  # ... agreeing: their directions this close
MAX_RADIUS = 0.25  # m: the search radius of a hidden moving target grows to this at most
DEFAULT_REACH = 0.05  # m: footprint half-length of a class the catalog does not know
LONE_SCORE = 0.8  # a detection only the second look has must be this confident
WRAP_HOLD = math.radians(10.0)  # readings this far across +-pi/2 keep the previous side

Chooser = Callable[[Sequence[Detection]], Detection | None]


def largest_mask_ratio(detections: Sequence[Detection]) -> Detection | None:
    """The paper's clutter ordering (see the module docstring for the tie-break)."""
    if not detections:
        return None
    best = max(d.mask_ratio for d in detections)
    tied = [d for d in detections if d.mask_ratio >= best - RATIO_TIE]
    top = max(d.score for d in tied)
    return min((d for d in tied if d.score >= top - SCORE_TIE), key=lambda d: d.pose.y)


def named(class_name: str, gripper: ObjectPose | None = None) -> Chooser:
    """A chooser of the best detection of ``class_name`` (semantic grasping)."""

    def choose(detections: Sequence[Detection]) -> Detection | None:
        of_class = [d for d in detections if d.class_name == class_name]
        if not of_class:
            return None
        top = max(d.score for d in of_class)
        tied = [d for d in of_class if d.score >= top - SCORE_TIE]
        if gripper is None:
            return max(tied, key=lambda d: d.score)
        return min(tied, key=lambda d: math.hypot(d.pose.x - gripper.x, d.pose.y - gripper.y))

    return choose


def confirmed(
    detections: Sequence[Detection], earlier: Sequence[Detection], lone_score: float = LONE_SCORE
) -> list[Detection]:
    """The ``detections`` of a second look that ``earlier`` (the first look) confirms.

    A detection counts if the first look saw the same class within ``MAX_JUMP`` of it, or
    if it scores at least ``lone_score`` by itself (an object the arm hid completely).
    """

    def seen_before(d: Detection) -> bool:
        return any(
            e.class_name == d.class_name
            and math.hypot(e.pose.x - d.pose.x, e.pose.y - d.pose.y) <= MAX_JUMP
            for e in earlier
        )

    return [d for d in detections if d.score >= lone_score or seen_before(d)]


def continuous_theta(measured: float, previous: float) -> float:
    """``measured`` (an angle modulo a half turn) on ``previous``'s side of +-pi/2.

    The result is the representative of ``measured`` nearest ``previous``, held just
    inside [-pi/2, pi/2) when it lies beyond the boundary by less than ``WRAP_HOLD``
    (otherwise the wrapped reading itself).
    """
    theta = previous + wrap_half_turn(measured - previous)
    limit = math.pi / 2
    if limit <= abs(theta) < limit + WRAP_HOLD:
        return math.copysign(limit - 1e-6, theta)
    return wrap_half_turn(theta)


def footprint_reach(class_name: str) -> float:
    """Reach of a partial sighting: half the longest top-view side, at most ``MAX_JUMP``."""
    cls = CATALOG.get(class_name)
    if cls is None:
        return DEFAULT_REACH
    hx, hy, _ = cls.bounds()
    return min(max(hx, hy), MAX_JUMP)


class TargetTracker:
    """Follows one chosen object across frames (see the module docstring).

    Args:
        first: The chosen detection.
        timestamp: Capture time of its frame, seconds.
        lost_frames: Frames in a row without a good match before the target is lost.
        velocity: The target's velocity, where it is known already (the same object
            chosen again after it was lost); None: measured from the views to come.
    """

    def __init__(
        self,
        first: Detection,
        timestamp: float,
        lost_frames: int = 5,
        velocity: tuple[float, float] | None = None,
    ) -> None:
        self.class_name = first.class_name
        self.last = first
        self.last_time = timestamp
        # The full top-view area M (= m / r): a first view already cut by the arm is known
        # as such and does not become the reference.
        self.best_pixels = max(first.n_pixels, first.n_pixels / max(first.mask_ratio, 1e-3))
        self.trusted = first.n_pixels >= MIN_VISIBLE * self.best_pixels
        self.last_clean = first.n_pixels >= CLEAN_VIEW * self.best_pixels
        self.vx, self.vy = velocity or (0.0, 0.0)
        self.measured = velocity is not None  # a velocity is known (measured, or handed on)
        self.moving = math.hypot(self.vx, self.vy) >= MOVING_SPEED
        self.last_raw: tuple[float, float] | None = None  # the last velocity measurement
        self.lost_frames = lost_frames
        self.missed = 0
        self.occluded = False
        self.reach = footprint_reach(first.class_name)

    @property
    def velocity(self) -> tuple[float, float]:
        """The smoothed planar velocity estimate, m/s; zero until the target is moving."""
        return (self.vx, self.vy) if self.moving else (0.0, 0.0)

    @property
    def lost(self) -> bool:
        """True once the target has been missing for ``lost_frames`` frames."""
        return self.missed >= self.lost_frames

    def predict(self, timestamp: float) -> ObjectPose:
        """Where the target is expected at ``timestamp``."""
        dt = max(0.0, timestamp - self.last_time)
        p, (vx, vy) = self.last.pose, self.velocity
        return ObjectPose(p.x + vx * dt, p.y + vy * dt, p.theta)

    def update(
        self,
        detections: Sequence[Detection],
        timestamp: float,
        gripper: ObjectPose | None = None,
    ) -> ObjectPose | None:
        """The target's pose at ``timestamp`` given this frame's detections (None: lost).

        ``gripper``: where the TCP is; a target missing right under it (within
        ``UNDER_GRIPPER``) is hidden by the arm, not lost.
        """
        expected = self.predict(timestamp)
        candidates = [
            (math.hypot(d.pose.x - expected.x, d.pose.y - expected.y), d)
            for d in detections
            if d.class_name == self.class_name
        ]
        # An estimate from an occluded view may be off by a few centimetres: look wider.
        radius = MAX_JUMP if self.trusted else 2 * MAX_JUMP
        # A moving target may have turned since it was last seen well: as far again.
        hidden_for = max(0.0, timestamp - self.last_time)
        radius = min(MAX_RADIUS, radius + 2 * math.hypot(*self.velocity) * hidden_for)
        candidates = [(dist, d) for dist, d in candidates if dist <= radius]
        match = min(candidates, key=lambda c: c[0])[1] if candidates else None
        self.occluded = match is not None and match.n_pixels < MIN_VISIBLE * self.best_pixels
        if self.occluded:  # still there, partly hidden (usually by the arm): predict
            return expected
        if match is None:
            under = gripper is not None and (
                math.hypot(gripper.x - expected.x, gripper.y - expected.y) < UNDER_GRIPPER
            )
            partial = any(
                math.hypot(d.pose.x - expected.x, d.pose.y - expected.y) <= self.reach
                for d in detections
            )
            if under or partial:
                self.occluded = True
                return expected
            self.missed += 1
            return None if self.lost else expected
        dt = timestamp - self.last_time
        clean = match.n_pixels >= CLEAN_VIEW * self.best_pixels
        if dt > 1e-6 and self.trusted and clean and self.last_clean:
            vx = (match.pose.x - self.last.pose.x) / dt
            vy = (match.pose.y - self.last.pose.y) / dt
            if math.hypot(vx, vy) <= MAX_SPEED:
                # One jumpy view of a still object gives one fast measurement; motion is
                # two in a row that agree.
                self.moving = self.moving or _agree(self.last_raw, (vx, vy))
                self.last_raw = (vx, vy)
                # Taken whole the first time (smoothing it in from zero would leave the
                # estimate low for the few views the arm allows) and after a turn.
                turned = math.hypot(match.pose.x - expected.x, match.pose.y - expected.y)
                gain = VELOCITY_GAIN if self.measured and turned <= TURNED else 1.0
                self.vx += gain * (vx - self.vx)
                self.vy += gain * (vy - self.vy)
                self.measured = True
        previous = self.last.pose.theta
        # A round object's angle is arbitrary: keep the jaws' course. Others: continuity.
        theta = previous if match.ambiguous else continuous_theta(match.pose.theta, previous)
        match = replace(match, pose=ObjectPose(match.pose.x, match.pose.y, theta))
        self.last, self.last_time, self.missed, self.trusted = match, timestamp, 0, True
        self.last_clean = clean
        self.best_pixels = max(self.best_pixels, match.n_pixels)
        return match.pose


def _agree(a: tuple[float, float] | None, b: tuple[float, float]) -> bool:
    """Two velocity measurements of a moving target: both fast, in about one direction."""
    if a is None or min(math.hypot(*a), math.hypot(*b)) < MOVING_SPEED:
        return False
    cos = (a[0] * b[0] + a[1] * b[1]) / (math.hypot(*a) * math.hypot(*b))
    return cos >= math.cos(MOVING_AGREE)
