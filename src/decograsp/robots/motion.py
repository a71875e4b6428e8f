"""The speeds and accelerations the UR5 is run at, and the trapezoidal profile it follows.

Three named :class:`SpeedProfile` s (``--speed-profile``): ``pendant``, the caps every
figure before them was made with; ``cobot``, the 250 mm/s of a cell beside people; and
``rated``, the UR5's own limits. :class:`~decograsp.robots.ur5_rtde.UR5Robot` passes a
profile's numbers to ur_rtde's ``moveL`` / ``moveJ`` / ``speedL``, and
:class:`~decograsp.robots.sim_ur5.SimUR5` moves the simulated arm with the same
trapezoids, so simulated seconds per pick are a real arm's.

A UR controller plans each move as a trapezoid (accelerate, cruise, decelerate). For
``moveL`` it fits one to the path length (``speed``, ``acceleration``) and one to the
rotation angle with four times the linear limits in rad/s and rad/s^2, and the slower of
the two sets the timing; ``moveJ`` fits one to the largest joint motion.

The numbers here are the only copy: the safety layer's caps
(:meth:`~decograsp.robots.safety.SafetyLimits.of`) and the cell file's check
(:class:`~decograsp.experiments.cell_file.CellConfig`, whose ``speed`` can cap a profile)
read them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import StrEnum

UR5_RATED_TCP_SPEED = 1.0  # m/s: the UR5 datasheet's typical TCP speed, the arm's rating
UR5_RATED_JOINT_SPEED = 3.14  # rad/s: 180 deg/s at every joint (the datasheet), ur_rtde's cap
UR5_REACH = 0.85  # m: the UR5's reach, base axis to wrist flange (the datasheet)
COBOT_TCP_SPEED = 0.25  # m/s: the reduced speed of collaborative operation (ISO 10218-1)
ANGULAR_PER_LINEAR = 4.0  # moveL rotation limits: 4x the linear ones, in rad/s and rad/s^2
CONTACT_HEIGHT = 0.03  # m above the grasp height: where the fingertips may meet the table


class ProfileName(StrEnum):
    """The named speed profiles (:data:`PROFILES`)."""

    pendant = "pendant"
    cobot = "cobot"
    rated = "rated"


@dataclass(frozen=True)
class SpeedProfile:
    """How fast the arm moves, and the caps the safety layer holds its commands to.

    One profile drives both cells: ur_rtde's ``moveL`` / ``moveJ`` / ``speedL`` on the
    real UR5 and the simulated arm's trapezoids, so simulated seconds are a real arm's.

    Attributes:
        name: The profile's name.
        speed: TCP speed of ``moveL`` moves and of streamed steps, m/s.
        acceleration: TCP acceleration of those, m/s^2 (rotation: ``ANGULAR_PER_LINEAR``
            times, in rad/s and rad/s^2, as a UR controller).
        joint_speed: Speed of the leading joint of a ``moveJ``, rad/s.
        joint_acceleration: Its acceleration, rad/s^2.
        contact_speed: TCP speed of a grasp's descent and lift, m/s: a first contact
            should be gentle.
        max_speed: The safety layer's cap on any TCP speed commanded, m/s.
        max_yaw_rate: Its cap on the TCP's rotation rate, rad/s (constant-speed moves
            rotate at it).
        trapezoids: Moves follow the controller's trapezoids; False: the simulated arm
            moves at constant speed (the training environment's quicker approximation).
        contact_height: A grasp descends at ``speed`` to this height above its grasp
            height, and only the rest at ``contact_speed`` (the lift likewise, the other
            way), m; None: the whole way at ``contact_speed``.
        blended: The transfer after a grasp runs without rest stops: the lift goes on
            into the carry and the carry is one move to the drop zone, where the
            fingers open only as wide as the held object needs to fall clear; False: each
            leg to rest, and the fingers fully open.
        rated_gripper: The simulated RG2 moves its fingers at its rated top speed, from
            where they are, and closes only until its grip force holds; False: the
            fingers' target ramps through its whole travel at 110 mm/s (every figure
            before the profiles). A real RG2 moves at its own speed either way.
    """

    name: str
    speed: float
    acceleration: float
    joint_speed: float
    joint_acceleration: float
    contact_speed: float
    max_speed: float
    max_yaw_rate: float
    trapezoids: bool = True
    contact_height: float | None = None
    blended: bool = False
    rated_gripper: bool = False

    def capped(self, speed: float | None) -> SpeedProfile:
        """The profile with its TCP speeds held to ``speed`` (a cell file's cap; None: none)."""
        if speed is None or speed >= self.max_speed:
            return self
        return replace(
            self,
            speed=min(self.speed, speed),
            contact_speed=min(self.contact_speed, speed),
            max_speed=speed,
        )


# Today's caps, the ones every figure so far was made with: ur_rtde's moveL default
# speed, a gentle acceleration, slow joints, the whole grasp at 0.1 m/s; the safety
# layer's cap at half the UR5's rated TCP speed.
PENDANT = SpeedProfile("pendant", 0.25, 0.5, 0.5, 1.0, 0.1, 0.5, 3.0)
# A cell beside people: every TCP speed at the 250 mm/s of collaborative operation,
# PolyScope's default accelerations (1.2 m/s^2, 80 deg/s^2), and joints slow enough
# (0.29 rad/s) that the flange at the UR5's 850 mm reach stays under 250 mm/s; the grasp
# gentle for its last 3 cm only, the transfer blended.
COBOT = SpeedProfile(
    "cobot",
    COBOT_TCP_SPEED,
    1.2,
    COBOT_TCP_SPEED / UR5_REACH,
    1.4,
    0.1,
    COBOT_TCP_SPEED,
    1.0,
    contact_height=CONTACT_HEIGHT,
    blended=True,
    rated_gripper=True,
)
# The UR5's own limits: 1 m/s at the tool, 180 deg/s at every joint (the datasheet; the
# wrist's 180 deg/s caps the jaws' rotation). The datasheet rates no acceleration: 2.5
# m/s^2 and 4 rad/s^2 are two to three times PolyScope's defaults, and the simulated arm
# follows them (tests/robots/test_speed_profiles.py).
RATED = SpeedProfile(
    "rated",
    UR5_RATED_TCP_SPEED,
    2.5,
    UR5_RATED_JOINT_SPEED,
    4.0,
    0.1,
    UR5_RATED_TCP_SPEED,
    UR5_RATED_JOINT_SPEED,
    contact_height=CONTACT_HEIGHT,
    blended=True,
    rated_gripper=True,
)
PROFILES = {p.name: p for p in (PENDANT, COBOT, RATED)}


@dataclass(frozen=True)
class Trapezoid:
    """A rest-to-rest motion over ``distance`` under a speed and an acceleration cap.

    Attributes:
        distance: Path length (m) or angle (rad); 0 is a motion of no duration.
        speed: Cruise-speed cap (per second).
        acceleration: Acceleration and deceleration cap (per second squared).
    """

    distance: float
    speed: float
    acceleration: float

    @property
    def ramp(self) -> float:
        """Seconds spent accelerating (and again decelerating)."""
        full = self.speed / self.acceleration
        if self.speed * full >= self.distance:  # never reaches the cruise speed
            return math.sqrt(self.distance / self.acceleration)
        return full

    @property
    def duration(self) -> float:
        """Seconds from rest to rest."""
        if self.distance <= 0.0:
            return 0.0
        ramp = self.ramp
        cruise = self.distance - self.acceleration * ramp * ramp
        return 2 * ramp + max(0.0, cruise) / self.speed

    @property
    def peak_speed(self) -> float:
        """The highest speed reached (the cruise speed, or the top of a triangle)."""
        return self.acceleration * self.ramp

    def slowed_for(self, per_unit: float, limit: float) -> Trapezoid:
        """The motion time-stretched so that ``per_unit`` times its speed stays in ``limit``.

        ``per_unit`` is a rate per unit of distance (a joint's radians per unit of path),
        held within ``limit`` at the peak speed. The shape is kept (the speed divided by
        a factor, the acceleration by its square), so the duration grows by the factor.
        A UR controller slows a ``moveL`` in the same way where a joint would pass its
        speed limit.
        """
        factor = per_unit * self.peak_speed / limit
        if factor <= 1.0:
            return self
        return Trapezoid(self.distance, self.speed / factor, self.acceleration / factor**2)

    def progress(self, u: float) -> float:
        """Fraction of the distance covered at a fraction ``u`` of the duration."""
        u = min(max(u, 0.0), 1.0)
        duration = self.duration
        if duration <= 0.0:
            return 1.0
        tau = self.ramp / duration  # the ramp's share of the duration
        peak = 1.0 / (1.0 - tau)  # normalised cruise speed: the profile's area is 1
        if u < tau:
            return 0.5 * peak * u * u / tau
        if u <= 1.0 - tau:
            return peak * (u - 0.5 * tau)
        return 1.0 - 0.5 * peak * (1.0 - u) ** 2 / tau


def linear_move(
    distance: float, angle: float, speed: float, acceleration: float, max_rate: float = math.inf
) -> Trapezoid:
    """The profile of a ``moveL`` over ``distance`` (m) turning by ``angle`` (rad).

    The rotation's limits are ``ANGULAR_PER_LINEAR`` times the linear ones, its speed at
    most ``max_rate`` (rad/s: the wrist's rating, which a UR controller holds too). The
    slower of the translation and the rotation profile sets the timing; it is returned
    scaled to a unit distance, so that :meth:`Trapezoid.progress` is the fraction of the
    path (the other motion follows in step).
    """
    lin = Trapezoid(distance, speed, acceleration)
    turn_speed = min(ANGULAR_PER_LINEAR * speed, max_rate)
    rot = Trapezoid(abs(angle), turn_speed, ANGULAR_PER_LINEAR * acceleration)
    lead = lin if lin.duration >= rot.duration else rot
    if lead.distance <= 0.0:
        return Trapezoid(0.0, 1.0, 1.0)
    return Trapezoid(1.0, lead.speed / lead.distance, lead.acceleration / lead.distance)
