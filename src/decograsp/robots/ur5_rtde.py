"""UR5 on ur_rtde with an RG2, behind the same :class:`Robot` interface as the simulator.

Safety first, in this order, for every motion:

1. the shared safety layer (:class:`~decograsp.robots.safety.SafetyLimits`) rejects
   non-finite, out-of-box and too-fast commands before anything reaches the driver;
2. the RTDE links (:class:`~decograsp.robots.rtde_link.RTDELink`) check both links, the
   stop state and kick the watchdog before each command, run every driver call under its
   deadline, and latch any fault until an operator calls :meth:`UR5Robot.recover`;
3. the controller's watchdog stops the arm if this process stops talking to it.

**Dry run** (the default): every planned motion is logged and nothing is sent; the state
then follows the plan from the pose read at connection, so a whole task can be rehearsed.

Frames: commands arrive in the table frame and are converted once, by
:class:`~decograsp.robots.units.BaseFromTable`, to ur_rtde's base-frame axis-angle poses.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from decograsp.errors import GripperError, RobotError
from decograsp.geometry import wrap_half_turn
from decograsp.robots.base import (
    GRASP_Z,
    HOVER_Z,
    RELEASE_MARGIN,
    MoveReport,
    Robot,
    grasp_descent,
    grasp_legs,
)
from decograsp.robots.motion import PENDANT, SpeedProfile, linear_move
from decograsp.robots.phases import Phase, Timeline
from decograsp.robots.rg2 import MAX_WIDTH, RG2Gripper
from decograsp.robots.rtde_link import RTDELink
from decograsp.robots.safety import CartesianTarget, SafetyLimits, TcpVelocity
from decograsp.robots.streaming import STREAM_HOLD
from decograsp.robots.units import BaseFromTable
from decograsp.types import GraspResult, ObjectPose, RobotState

log = logging.getLogger(__name__)

CLOSED_WIDTH = 0.004  # m: below this the fingers closed on nothing
PRE_GRASP_FORCE = 20.0  # N: the fingers' force while they move to the grasp's opening
DROP = CartesianTarget(0.42, 0.0, 0.22, 0.0)  # beside the workspace (table frame)
CARRY_HOLD = 2.0  # s: a carried close's speedL lasts at most this long (then it brakes)


class UR5Robot(Robot):
    """A UR5 + RG2 cell. Nothing is opened until :meth:`connect`.

    Moves follow a :class:`~decograsp.robots.motion.SpeedProfile` (the simulated arm's
    too): its speeds and accelerations go to ur_rtde, its caps to the safety layer; grasps
    descend and lift at its gentle ``contact_speed``.

    Args:
        host: Robot controller address.
        gripper: The RG2 (connected by :meth:`connect` too).
        base_from_table: Table frame -> robot base frame (from the cell's set-up).
        home_q: Home joint configuration, radians (the arm clear of the camera's view).
        limits: The safety layer (shared with the simulator; default: the profile's caps).
        profile: The speeds and accelerations of every motion (default: ``pendant``, the
            slowest; the cell file can cap it).
        deadline: Longest a single blocking call may take, seconds.
        execute: False (default) is a dry run: log every motion, send none.
        rtde: ``(rtde_control, rtde_receive)`` modules (tests pass fakes).
    """

    def __init__(
        self,
        host: str,
        gripper: RG2Gripper,
        base_from_table: BaseFromTable,
        home_q: NDArray[np.float64],
        limits: SafetyLimits | None = None,
        profile: SpeedProfile = PENDANT,
        deadline: float = 10.0,
        execute: bool = False,
        rtde: tuple[Any, Any] | None = None,
    ) -> None:
        self.host, self.gripper, self.frame = host, gripper, base_from_table
        self.home_q = np.asarray(home_q, dtype=np.float64)
        self.limits = limits or SafetyLimits.of(profile)
        self.limits.check_speed(profile.speed)
        self.limits.check_speed(profile.contact_speed)
        self.profile, self.execute = profile, execute
        self.speed, self.grasp_speed = profile.speed, profile.contact_speed
        self.link = RTDELink(host, deadline, execute, rtde)
        self._planned: CartesianTarget | None = None  # dry run: where the plan has the TCP
        self._connect_target: CartesianTarget | None = None
        self._streaming = False  # a speedL is in force (a moveL must stop it first)
        self._dry_stream: tuple[float, TcpVelocity, float] | None = None  # since, what, hold
        self.planned_motions: list[str] = []
        self.timeline = Timeline(time.monotonic if execute else None)

    # ------------------------------------------------------------------ connection
    def connect(self) -> UR5Robot:
        """Open RTDE (control + receive), arm the watchdog, connect the gripper, read the pose.

        On any failure what was opened is closed again (a stop is sent if control was taken).
        """
        self.link.open()
        try:
            self.gripper.connect()
            self._planned = self._connect_target = self._actual_target()
        except BaseException:
            self.close()
            raise
        return self

    def close(self) -> None:
        """Stop any motion, then close RTDE and the gripper (idempotent, bounded time)."""
        self.link.close()
        self.gripper.close()

    def recover(self) -> None:
        """Operator-initiated recovery once a fault is cleared (:meth:`RTDELink.recover`)."""
        self.link.recover()
        self._planned = self._actual_target()

    # ----------------------------------------------------------------------- state
    def _actual_target(self) -> CartesianTarget:
        pose = self.link.call("getActualTCPPose", self.link.receive.getActualTCPPose)
        x, y, z, yaw = self.frame.table_pose(pose)
        return CartesianTarget(x, y, z, yaw)

    def current_target(self) -> CartesianTarget:
        """The TCP now (dry run: where the plan has put it); refused while faulted."""
        self.link.ready()
        return self._here()

    def _here(self) -> CartesianTarget:
        if not self.execute and self._planned is not None:
            return self._dry_streamed(self._planned)
        return self._actual_target()

    def _dry_streamed(self, planned: CartesianTarget) -> CartesianTarget:
        """A dry run's plan moved on by the streamed velocity since it was sent (no ramps)."""
        if self._dry_stream is None:
            return planned
        since, v, hold = self._dry_stream
        t = min(time.monotonic() - since, hold)
        x, y, z, yaw = planned.values()
        return CartesianTarget(x + v.vx * t, y + v.vy * t, z + v.vz * t, yaw + v.vyaw * t)

    def state(self) -> RobotState:
        """TCP pose (table frame), joints and gripper opening."""
        self.link.ready()
        t = self._here()
        joints = tuple(float(q) for q in self.link.call("getActualQ", self.link.receive.getActualQ))
        return RobotState(ObjectPose(t.x, t.y, t.yaw), t.z, joints, self.gripper.status().width)

    # --------------------------------------------------------------------- motions
    def move_to(self, target: CartesianTarget, speed: float | None = None) -> MoveReport:
        """Linear move to ``target`` (table frame), after the safety checks."""
        self.limits.check_target(target)
        speed = self.speed if speed is None else speed
        self.limits.check_speed(speed)
        return self._move(target, speed, ())

    def move_by(self, dx: float, dy: float, dyaw: float, dz: float = 0.0) -> MoveReport:
        """Relative step, clamped to the step caps and the workspace."""
        self.link.ready()
        target, clamped = self.limits.clamp_step(self._here(), dx, dy, dyaw, dz)
        self.limits.check_target(target)
        return self._move(target, self.speed, clamped)

    def stream(self, velocity: TcpVelocity, hold: float = STREAM_HOLD) -> TcpVelocity:
        """``speedL``: the TCP accelerates to ``velocity`` (table frame) and keeps it.

        Returns at once, with the command as the safety layer bounded it. The controller
        brakes to a stop ``hold`` seconds on (speedL's ``time``) unless another command
        comes, and its watchdog stops the arm if this process goes silent.
        """
        self.link.ready()
        here = self._here()
        velocity, _ = self.limits.clamp_velocity(
            here, velocity, hold, self.speed, self.profile.acceleration
        )
        xd = self.frame.twist(*velocity.values())
        self.planned_motions.append(f"speedL {np.round(xd, 4).tolist()} t={hold}")
        if not self.execute:
            self._planned, self._dry_stream = here, (time.monotonic(), velocity, hold)
            return velocity
        self._streaming = True
        self.link.command("speedL", xd, self.profile.acceleration, hold)
        return velocity

    def _stop_stream(self) -> None:
        """``speedStop`` before any other motion (ur_rtde's speedStop returns nothing)."""
        if self._dry_stream is not None and self._planned is not None:
            self._planned, self._dry_stream = self._here(), None
        if self._streaming:
            self._streaming = False
            self.link.call("speedStop", self.link.control.speedStop, self.profile.acceleration)

    def _move(self, target: CartesianTarget, speed: float, clamped: tuple[str, ...]) -> MoveReport:
        self.link.ready()
        self._stop_stream()
        start = self._here()
        pose = self.frame.tcp_pose(target.x, target.y, target.z, target.yaw)
        self.planned_motions.append(f"moveL {np.round(pose, 4).tolist()} v={speed}")
        if not self.execute:
            log.info("dry run: %s", self.planned_motions[-1])
            self._planned = target
            dist = math.dist((start.x, start.y, start.z), (target.x, target.y, target.z))
            turn = wrap_half_turn(target.yaw - start.yaw)
            planned = linear_move(
                dist, turn, speed, self.profile.acceleration, self.profile.max_yaw_rate
            )
            return MoveReport(target, clamped, 0.0, 0.0, planned.duration)
        t0 = time.monotonic()
        self.link.check(
            self.link.call(
                "moveL", self.link.control.moveL, pose, speed, self.profile.acceleration
            ),
            "moveL",
        )
        duration = time.monotonic() - t0
        reached = self._actual_target()
        err = math.dist((reached.x, reached.y, reached.z), (target.x, target.y, target.z))
        return MoveReport(target, clamped, err, 0.0, duration)

    def set_joints(self, q: NDArray[np.float64]) -> None:
        """Joint move, after checking its forward kinematics against the motion box."""
        self.link.ready()
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise RobotError(f"joint target must be 6 finite angles, got {q!r}")
        self.limits.check_joints(q)
        self._stop_stream()
        if self.link.control is not None:
            pose = self.link.call(
                "getForwardKinematics", self.link.control.getForwardKinematics, list(q)
            )
            x, y, z, yaw = self.frame.table_pose(pose)
            self.limits.check_target(CartesianTarget(x, y, z, yaw))
        self.planned_motions.append(f"moveJ {np.round(q, 4).tolist()}")
        if not self.execute:
            log.info("dry run: %s", self.planned_motions[-1])
            return
        ok = self.link.call(
            "moveJ",
            self.link.control.moveJ,
            list(q),
            self.profile.joint_speed,
            self.profile.joint_acceleration,
        )
        self.link.check(ok, "moveJ")

    def home(self) -> None:
        """Joint move to the home configuration."""
        self.set_joints(self.home_q)
        if not self.execute:
            # Without the controller there is no forward kinematics: a dry run takes the
            # pose read at connection as home (start the rehearsal from home).
            self._planned = self._connect_target

    # --------------------------------------------------------------------- gripper
    def open_gripper(self) -> None:
        """Open fully (GripperError on any gripper fault)."""
        self.link.ready()
        self.planned_motions.append("gripper open")
        if self.execute:
            self.gripper.open()

    def grasp(
        self,
        at: ObjectPose | None = None,
        z: float = GRASP_Z,
        opening: float | None = None,
        carry: TcpVelocity | None = None,
        contact: float | None = None,
    ) -> GraspResult:
        """Descend to TCP height ``z`` (at ``at``), close, lift; success = grip detected.

        ``opening``: the fingers are first driven to this width (None: they stay as they
        are, fully open after the last grasp). ``carry``: streamed down already, the
        fingers close while a ``speedL`` carries the TCP along. A gripper fault ends the
        grasp as failed (the arm has lifted, or never descended); the fault is logged.
        """
        here, timeline = self.current_target(), self.timeline
        low = grasp_descent(here, at, self.limits, z)
        if opening is None and self.profile.blended:  # a blended release left them ajar
            opening = MAX_WIDTH
        with timeline.during(Phase.descent):
            if opening is not None and not self._fingers_to(opening):
                return GraspResult(False, 0.0, 0.0, None, False)
            if carry is None:
                for leg, speed in grasp_legs(here, low, self.profile, contact=contact):
                    self.move_to(leg, speed=speed)
        with timeline.during(Phase.close):
            if carry is not None:  # speedL runs on while the Compute Box closes the fingers
                self.stream(carry, hold=CARRY_HOLD)
            gripped, width = self._grip()
        if carry is not None:
            low = self._here()  # carried along: lift from where the close left it
        with timeline.during(Phase.lift):
            for leg, speed in grasp_legs(low, low, self.profile, lift=True):
                self.move_to(leg, speed=speed)
        if self.execute and gripped:
            try:
                status = self.gripper.status()
                gripped, width = status.grip_detected, status.width
            except GripperError as e:
                log.error("grasp check failed: %s", e)
                gripped = False
        fully_closed = self.execute and width < CLOSED_WIDTH
        return GraspResult(gripped and not fully_closed, width, 0.0, None, fully_closed)

    def place_outside(self, home: bool = True) -> None:
        """Carry the object beside the workspace, release it, go home (if ``home``).

        Returns None: what landed where is not known to the hardware.
        """
        here, blended = self.current_target(), self.profile.blended
        with self.timeline.during(Phase.carry):
            if not blended:
                self.move_to(CartesianTarget(here.x, here.y, max(here.z, HOVER_Z), here.yaw))
            self.move_to(DROP)
        with self.timeline.during(Phase.release):
            # Blended: only as wide as the object needs to fall clear (fully on a fault).
            if not (blended and self._fingers_to(self._width() + RELEASE_MARGIN)):
                self.open_gripper()
        if home:
            with self.timeline.during(Phase.ret):
                self.home()
        return None

    def _fingers_to(self, opening: float) -> bool:
        """Drive the fingers to ``opening`` (a pre-grasp or a release); False on a gripper fault."""
        width = min(max(opening, 0.0), MAX_WIDTH)
        self.planned_motions.append(f"gripper to {width * 1000:.0f} mm")
        if self.execute:
            try:
                self.gripper.move(width, PRE_GRASP_FORCE)
            except GripperError as e:
                log.error("grasp not started: %s", e)
                return False
        return True

    def _width(self) -> float:
        """The fingers' opening now (0 in a dry run, or when the gripper cannot say)."""
        if not self.execute:
            return 0.0
        try:
            return self.gripper.status().width
        except GripperError as e:
            log.error("gripper status failed: %s", e)
            return 0.0

    def _grip(self) -> tuple[bool, float]:
        """Close with the grip force: whether a grip was detected, and the width."""
        self.planned_motions.append("gripper grip")
        if not self.execute:
            return False, 0.0
        try:
            return self.gripper.grip(), self.gripper.status().width
        except GripperError as e:
            log.error("grasp failed: %s", e)
            return False, 0.0
