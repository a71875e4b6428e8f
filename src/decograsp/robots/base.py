"""The robot interface: what the grasping loop needs from an arm with a parallel gripper.

Implementations: :class:`~decograsp.robots.sim_ur5.SimUR5` (MuJoCo) and, behind the
``real`` extra, the UR5 + RG2 adapters. All poses are in the table frame (see
:mod:`decograsp.types`); every command passes the shared safety layer first.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from decograsp.devices import Closing
from decograsp.geometry import wrap_half_turn
from decograsp.robots.motion import PENDANT, SpeedProfile
from decograsp.robots.phases import Timeline
from decograsp.robots.safety import CartesianTarget, SafetyLimits, TcpVelocity
from decograsp.robots.streaming import STREAM_HOLD
from decograsp.types import GraspResult, ObjectPose, RobotState

# The heights of the paper's 3-DOF grasp, shared by every robot (sim and real).
HOVER_Z = 0.18  # TCP height while the policy moves: pads clear the tallest object
GRASP_Z = 0.02  # fixed grasp height (the RG2 pads span 5..35 mm above the table)
LIFT_Z = 0.20  # TCP height after lifting
RELEASE_MARGIN = 0.02  # m: a blended release opens the fingers this much past the object


@dataclass(frozen=True)
class JawGeometry:
    """The open gripper's shape near the table, for landing checks (metres, TCP frame).

    Defaults: the RG2 as the simulated cell models it (:mod:`decograsp.sim.gripper`).

    Attributes:
        opening: Gap between the pad faces when fully open.
        finger_thickness: Each finger's extent along the closing direction, pad face out.
        finger_width: Each finger's extent along the jaw faces.
        pad_half_height: How far the pads reach below the TCP (and above it).
        body_height: Height of the gripper body's underside above the TCP.
        body_half_size: Half extents of the body's underside (closing direction, jaw faces).
    """

    opening: float = 0.110
    finger_thickness: float = 0.014
    finger_width: float = 0.022
    pad_half_height: float = 0.015
    body_height: float = 0.070
    body_half_size: tuple[float, float] = (0.040, 0.022)


@dataclass(frozen=True)
class MoveReport:
    """What a motion command did.

    Attributes:
        target: The target actually commanded (after any clamping).
        clamped: Names of the safety clamps that acted on a relative step.
        pos_error: Distance between the commanded and the reached TCP position, metres.
        yaw_error: Remaining jaw-yaw error, radians (modulo a half turn).
        duration: Time the motion took, seconds.

    """

    target: CartesianTarget
    clamped: tuple[str, ...]
    pos_error: float
    yaw_error: float
    duration: float


def grasp_descent(
    start: CartesianTarget, at: ObjectPose | None, limits: SafetyLimits, z: float = GRASP_Z
) -> CartesianTarget:
    """Where a grasp's descent from ``start`` ends: at TCP height ``z`` below ``at``.

    ``None`` means straight below the TCP. Otherwise the jaws turn to ``at.theta`` the
    short way (they are symmetric under a half turn, so the wrist never turns more than a
    quarter turn), and the point is kept inside the workspace the policy acts in. ``z``
    is kept between ``GRASP_Z`` (the pads just clear the table) and ``HOVER_Z``.
    """
    z = min(max(z, GRASP_Z), HOVER_Z)
    if at is None:
        return CartesianTarget(start.x, start.y, z, start.yaw)
    x = min(max(at.x, limits.workspace_x[0]), limits.workspace_x[1])
    y = min(max(at.y, limits.workspace_y[0]), limits.workspace_y[1])
    return CartesianTarget(x, y, z, start.yaw + wrap_half_turn(at.theta - start.yaw))


def gentle_from(profile: SpeedProfile, z: float, contact: float | None) -> float | None:
    """The TCP height below which a grasp down to ``z`` moves at the gentle contact speed.

    The profile's contact height above ``z``, or ``contact`` (the TCP height where a finger
    could first touch something, from depth) where that is higher; None: the profile has
    no contact height, the whole descent is gentle.
    """
    if profile.contact_height is None:
        return None
    return max(z + profile.contact_height, -math.inf if contact is None else contact)


def grasp_legs(
    start: CartesianTarget,
    low: CartesianTarget,
    profile: SpeedProfile,
    lift: bool = False,
    contact: float | None = None,
) -> list[tuple[CartesianTarget, float]]:
    """The legs (target, TCP speed) of a grasp's descent to ``low``, or of its lift.

    The descent goes from ``start``; with ``lift``, the lift from ``low`` to ``LIFT_Z``.
    Below :func:`gentle_from` the arm moves at the gentle ``contact_speed``, the rest at
    the profile's ``speed``.
    """
    top = CartesianTarget(low.x, low.y, LIFT_Z, low.yaw)
    gentle = gentle_from(profile, low.z, contact)
    h = None if gentle is None else gentle - low.z
    far = (top.z if lift else start.z) - low.z
    if h is None or far <= h:
        return [(top if lift else low, profile.contact_speed)]
    near = CartesianTarget(low.x, low.y, low.z + h, low.yaw)
    if lift:
        return [(near, profile.contact_speed), (top, profile.speed)]
    return [(near, profile.speed), (low, profile.contact_speed)]


class Robot(Closing, abc.ABC):
    """An arm with a parallel gripper pointing down at the table (3-DOF grasping).

    Attributes:
        limits: The safety layer every command passes.
        grasp_speed: TCP speed of the grasp's descent and lift, m/s (the loop needs it to
            time a grasp on a moving object).
        profile: The speeds of every motion (:mod:`decograsp.robots.motion`).
        jaws: The open gripper's shape, for the loop's landing check.
        timeline: Where the arm charges the time of its phases
            (:mod:`decograsp.robots.phases`); records nothing until given a clock.
    """

    limits: SafetyLimits
    grasp_speed: float = PENDANT.contact_speed
    profile: SpeedProfile = PENDANT
    jaws: JawGeometry = JawGeometry()
    timeline: Timeline = Timeline()

    def close(self) -> None:
        """Release connections; the robot accepts no commands afterwards."""

    @abc.abstractmethod
    def state(self) -> RobotState:
        """Current TCP pose, joint angles and gripper opening."""

    @abc.abstractmethod
    def current_target(self) -> CartesianTarget:
        """The TCP pose as a motion target (the yaw as the wrist holds it, a full turn)."""

    @abc.abstractmethod
    def move_to(self, target: CartesianTarget, speed: float | None = None) -> MoveReport:
        """Move the TCP to an absolute target (rejected if outside the motion box)."""

    @abc.abstractmethod
    def move_by(self, dx: float, dy: float, dyaw: float, dz: float = 0.0) -> MoveReport:
        """Move the TCP by a planar step (plus an optional descent ``dz``), clamped to the caps."""

    @abc.abstractmethod
    def stream(self, velocity: TcpVelocity, hold: float = STREAM_HOLD) -> TcpVelocity:
        """Stream a TCP velocity (``speedL``) and return at once; the arm moves on meanwhile.

        The arm accelerates toward ``velocity`` under its caps and keeps it until the next
        command; ``hold`` seconds without one, it brakes to a stop. Any other motion stops
        the stream first. Returns the command as the safety layer bounded it
        (:meth:`~decograsp.robots.safety.SafetyLimits.clamp_velocity`).
        """

    @abc.abstractmethod
    def grasp(
        self,
        at: ObjectPose | None = None,
        z: float = GRASP_Z,
        opening: float | None = None,
        carry: TcpVelocity | None = None,
        contact: float | None = None,
    ) -> GraspResult:
        """Descend to the grasp height, close, lift, and check success (the paper's rule).

        ``at``: where the jaws close (table frame, see :func:`grasp_descent`); the descent
        is one straight line from the TCP to it. ``None``: straight below the TCP. ``z``:
        the TCP's height there (default: the paper's fixed height). ``opening``: the gap
        between the pads during the descent, so that the fingers land beside the target
        rather than on its neighbours (None: fully open, as the paper). ``carry``: the
        caller has streamed the jaws down to ``z`` over a moving target; they close while
        the TCP keeps this velocity (the target's), with no descent of their own.
        ``contact``: the TCP height where a finger could first touch the target or its
        neighbours (from depth); the descent is gentle below it (:func:`grasp_legs`).
        """

    @abc.abstractmethod
    def place_outside(self, home: bool = True) -> tuple[str, ...] | None:
        """Carry whatever is held out of the workspace, release it, and return home.

        ``home=False``: stay over the drop zone (out of the camera's view), for a loop
        that looks for its next target from there. Returns the instances that reached the
        drop zone where the cell can tell (the simulator), None where it cannot (hardware).
        """

    @abc.abstractmethod
    def open_gripper(self) -> None:
        """Open the fingers fully."""

    @abc.abstractmethod
    def home(self) -> None:
        """Return to the home configuration above the workspace."""

    def clear_view(self) -> None:
        """Move the arm wholly out of the camera's view, to see the whole table.

        By default this is :meth:`home`: a real cell's home is taught clear of the view
        (docs/real-robot.md). The simulated arm's home is not quite, so it overrides this.
        """
        self.home()

    @abc.abstractmethod
    def set_joints(self, q: NDArray[np.float64]) -> None:
        """Drive the arm to a joint configuration (used to disturb it mid-task)."""
