"""UR5 on ur_rtde with an RG2, behind the same :class:`Robot` interface as the simulator.

Safety first, in this order, for every motion:

1. the shared safety layer (:class:`~decograsp.robots.safety.SafetyLimits`) rejects
   non-finite, out-of-box and too-fast commands before anything reaches the driver;
2. before each command both RTDE links are checked (``isConnected()``), then the stop
   state, then the watchdog is kicked;
3. a robot that faulted (protective or emergency stop, a motion call returning False, a
   call past its deadline or raising anything, a link down) refuses every further command
   without calling the driver, until an operator has cleared the cause and called
   :meth:`UR5Robot.recover`; nothing is ever retried automatically;
4. **every** driver call, status reads included, runs on its own daemon thread under the
   deadline (:mod:`decograsp.robots.guarded`): a hung call raises :class:`RobotError` at the
   deadline and cannot keep the process alive, and :meth:`UR5Robot.close` sends ``stopL``
   and ``stopScript`` on fresh threads, so a stuck motion call cannot hold the stop back;
5. the controller's watchdog stops the arm if this process stops talking to it.

**Dry run** (the default): every planned motion is logged and nothing is sent; the state
then follows the plan from the pose read at connection, so a whole task can be rehearsed.

Frames: commands arrive in the table frame and are converted once, by
:class:`~decograsp.robots.units.BaseFromTable`, to ur_rtde's base-frame axis-angle poses.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from decograsp.errors import GripperError, MissingDependency, RobotError
from decograsp.geometry import wrap_half_turn
from decograsp.robots.base import GRASP_Z, HOVER_Z, LIFT_Z, MoveReport, Robot, grasp_descent
from decograsp.robots.guarded import CallFailed, GuardedCalls
from decograsp.robots.motion import (
    GRASP_SPEED,
    JOINT_ACCELERATION,
    JOINT_SPEED,
    TCP_SPEED,
    linear_move,
)
from decograsp.robots.motion import TCP_ACCELERATION as ACCELERATION
from decograsp.robots.rg2 import MAX_WIDTH, RG2Gripper
from decograsp.robots.safety import CartesianTarget, SafetyLimits
from decograsp.robots.units import BaseFromTable
from decograsp.types import GraspResult, ObjectPose, RobotState

log = logging.getLogger(__name__)

WATCHDOG_HZ = 0.5  # the controller stops the arm after 2 s without a kick
CLOSED_WIDTH = 0.004  # m: below this the fingers closed on nothing
PRE_GRASP_FORCE = 20.0  # N: the fingers' force while they move to the grasp's opening
CLOSE_DEADLINE = 2.0  # s: longest close() waits for each stop / disconnect call
DROP = CartesianTarget(0.42, 0.0, 0.22, 0.0)  # beside the workspace (table frame)


def _import_rtde() -> tuple[Any, Any]:
    try:
        import rtde_control
        import rtde_receive
    except ImportError:
        raise MissingDependency(
            "the UR5 adapter needs ur_rtde: pip install 'decograsp[real]'"
        ) from None
    return rtde_control, rtde_receive


class UR5Robot(Robot):
    """A UR5 + RG2 cell. Nothing is opened until :meth:`connect`.

    Moves use the caps of :mod:`decograsp.robots.motion` (the simulated arm's too); grasps
    descend and lift at ``GRASP_SPEED`` = 0.1 m/s: a real first contact should be gentle.

    Args:
        host: Robot controller address.
        gripper: The RG2 (connected by :meth:`connect` too).
        base_from_table: Table frame -> robot base frame (from the cell's set-up).
        home_q: Home joint configuration, radians (the arm clear of the camera's view).
        limits: The safety layer (shared with the simulator).
        speed: Default TCP speed, m/s (checked against ``limits.max_speed``).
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
        speed: float = TCP_SPEED,
        deadline: float = 10.0,
        execute: bool = False,
        rtde: tuple[Any, Any] | None = None,
    ) -> None:
        self.host, self.gripper, self.frame = host, gripper, base_from_table
        self.home_q = np.asarray(home_q, dtype=np.float64)
        self.limits = limits or SafetyLimits()
        self.limits.check_speed(speed)
        self.speed, self.deadline, self.execute = speed, deadline, execute
        self.grasp_speed = GRASP_SPEED
        self._rtde = rtde
        self._control: Any = None
        self._receive: Any = None
        self._fault: str | None = None
        self._planned: CartesianTarget | None = None  # dry run: where the plan has the TCP
        self._connect_target: CartesianTarget | None = None
        self._guard = GuardedCalls(deadline)  # checks the deadline too
        self.planned_motions: list[str] = []

    # ------------------------------------------------------------------ connection
    def connect(self) -> UR5Robot:
        """Open RTDE (control + receive) under the deadline, arm the watchdog, read the pose.

        On any failure what was opened is closed again (a stop is sent if control was taken).
        """
        control_mod, receive_mod = self._rtde or _import_rtde()
        try:
            self._receive = self._call(
                "RTDEReceiveInterface", receive_mod.RTDEReceiveInterface, self.host
            )
            if self.execute:
                # Uploads ur_rtde's script and stops any program (the pendant must be in
                # Remote Control on PolyScope > 5.5).
                self._control = self._call(
                    "RTDEControlInterface", control_mod.RTDEControlInterface, self.host
                )
                ok = self._call("setWatchdog", self._control.setWatchdog, WATCHDOG_HZ)
                self._check(ok, "setWatchdog")
            self._check_links()
            self.gripper.connect()
            self._planned = self._connect_target = self._actual_target()
        except BaseException:
            self.close()
            raise
        return self

    def close(self) -> None:
        """Stop any motion, then close RTDE and the gripper (idempotent, bounded time).

        Each call goes out on its own thread with a short wait, whatever is stuck: a hung
        ``moveL`` does not hold back ``stopL``, and a failed ``stopL`` does not skip
        ``stopScript``. Failures are logged; there is nothing more to send.
        """
        control, self._control = self._control, None
        receive, self._receive = self._receive, None
        if control is not None:
            self._send_quietly("stopL", control.stopL, ACCELERATION)
            self._send_quietly("stopScript", control.stopScript)
            self._send_quietly("control disconnect", control.disconnect)
        if receive is not None:
            self._send_quietly("receive disconnect", receive.disconnect)
        self.gripper.close()

    def _send_quietly(self, what: str, fn: Callable[..., Any], *args: Any) -> None:
        try:
            self._guard.call(what, fn, *args, deadline=min(self.deadline, CLOSE_DEADLINE))
        except CallFailed as e:
            log.error("while closing: %s", e)

    # --------------------------------------------------------------- guarded calls
    def _call(self, what: str, fn: Callable[..., Any], *args: Any) -> Any:
        """A driver call under the deadline; any exception or a timeout faults the robot."""
        try:
            return self._guard.call(what, fn, *args)
        except CallFailed as e:
            self._fault = str(e)
        except BaseException:  # Ctrl-C while waiting: the call's outcome is unknown
            self._fault = f"{what} was interrupted before it returned"
            raise
        raise RobotError(f"{self._fault}; the robot accepts no commands until recover()")

    def _latch(self, fault: str, advice: str) -> RobotError:
        self._fault = fault
        return RobotError(f"{fault}; {advice}")

    def _check(self, ok: bool, what: str) -> None:
        """ur_rtde answers a refused or interrupted motion with False, not an exception."""
        if ok:
            return
        fault = f"{what} returned False"
        try:
            if self._stopped():
                fault += " (protective/emergency stop)"
        except RobotError:
            fault += f"; then {self._fault}"
        raise self._latch(fault, "clear it on the pendant, then call recover()")

    def _stopped(self) -> bool:
        return bool(
            self._call("isProtectiveStopped", self._receive.isProtectiveStopped)
            or self._call("isEmergencyStopped", self._receive.isEmergencyStopped)
        )

    def _check_links(self) -> None:
        """ur_rtde's receive getters return the last values after a link drops: ask first."""
        links = [("receive", self._receive)]
        if self._control is not None:
            links.append(("control", self._control))
        for name, interface in links:
            if not self._call(f"{name} isConnected", interface.isConnected):
                raise self._latch(
                    f"the RTDE {name} link is down (isConnected() is False)",
                    "reconnect the cell, then call recover()",
                )

    def _ready(self) -> None:
        if self._receive is None:
            raise RobotError("robot not connected: call connect() first")
        if self._fault is not None:
            raise RobotError(f"robot faulted ({self._fault}); call recover() after clearing it")
        self._check_links()
        if self._stopped():
            raise self._latch(
                "protective or emergency stop",
                "the robot is stopped (protective or emergency); call recover()",
            )
        if self._control is not None:
            self._check(self._call("kickWatchdog", self._control.kickWatchdog), "kickWatchdog")

    def recover(self) -> None:
        """Operator-initiated recovery after the cause of a fault has been cleared.

        A protective stop must be unlocked on the pendant (or the Dashboard server, at least
        5 s after the stop); this checks that no abandoned call is still inside the driver,
        that both links are up and the arm is no longer stopped (each read under the
        deadline), re-uploads ur_rtde's control script, re-arms and kicks the watchdog, and
        only then clears the fault. Any failure on the way keeps the robot faulted.
        """
        if self._receive is None:
            raise RobotError("robot not connected: call connect() first")
        stuck = self._guard.still_running()
        if stuck:
            raise RobotError(
                f"{', '.join(stuck)} from before is still running in the driver: "
                "close() and connect again"
            )
        self._check_links()
        if self._stopped():
            raise RobotError("still stopped: unlock the protective / emergency stop first")
        if self._control is not None:
            ok = self._call("reuploadScript", self._control.reuploadScript)
            self._check(ok, "reuploadScript")
            self._check(
                self._call("setWatchdog", self._control.setWatchdog, WATCHDOG_HZ), "setWatchdog"
            )
            self._check(self._call("kickWatchdog", self._control.kickWatchdog), "kickWatchdog")
        planned = self._actual_target()
        self._fault = None
        self._planned = planned

    # ----------------------------------------------------------------------- state
    def _actual_target(self) -> CartesianTarget:
        pose = self._call("getActualTCPPose", self._receive.getActualTCPPose)
        x, y, z, yaw = self.frame.table_pose(pose)
        return CartesianTarget(x, y, z, yaw)

    def current_target(self) -> CartesianTarget:
        """The TCP now (dry run: where the plan has put it); refused while faulted."""
        self._ready()
        return self._here()

    def _here(self) -> CartesianTarget:
        if not self.execute and self._planned is not None:
            return self._planned
        return self._actual_target()

    def state(self) -> RobotState:
        """TCP pose (table frame), joints and gripper opening."""
        self._ready()
        t = self._here()
        joints = tuple(float(q) for q in self._call("getActualQ", self._receive.getActualQ))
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
        self._ready()
        target, clamped = self.limits.clamp_step(self._here(), dx, dy, dyaw, dz)
        self.limits.check_target(target)
        return self._move(target, self.speed, clamped)

    def _move(self, target: CartesianTarget, speed: float, clamped: tuple[str, ...]) -> MoveReport:
        self._ready()
        start = self._here()
        pose = self.frame.tcp_pose(target.x, target.y, target.z, target.yaw)
        self.planned_motions.append(f"moveL {np.round(pose, 4).tolist()} v={speed}")
        if not self.execute:
            log.info("dry run: %s", self.planned_motions[-1])
            self._planned = target
            dist = math.dist((start.x, start.y, start.z), (target.x, target.y, target.z))
            planned = linear_move(dist, wrap_half_turn(target.yaw - start.yaw), speed, ACCELERATION)
            return MoveReport(target, clamped, 0.0, 0.0, planned.duration)
        t0 = time.monotonic()
        self._check(self._call("moveL", self._control.moveL, pose, speed, ACCELERATION), "moveL")
        duration = time.monotonic() - t0
        reached = self._actual_target()
        err = math.dist((reached.x, reached.y, reached.z), (target.x, target.y, target.z))
        return MoveReport(target, clamped, err, 0.0, duration)

    def set_joints(self, q: NDArray[np.float64]) -> None:
        """Joint move, after checking its forward kinematics against the motion box."""
        self._ready()
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise RobotError(f"joint target must be 6 finite angles, got {q!r}")
        if self._control is not None:
            pose = self._call("getForwardKinematics", self._control.getForwardKinematics, list(q))
            x, y, z, yaw = self.frame.table_pose(pose)
            self.limits.check_target(CartesianTarget(x, y, z, yaw))
        self.planned_motions.append(f"moveJ {np.round(q, 4).tolist()}")
        if not self.execute:
            log.info("dry run: %s", self.planned_motions[-1])
            return
        ok = self._call("moveJ", self._control.moveJ, list(q), JOINT_SPEED, JOINT_ACCELERATION)
        self._check(ok, "moveJ")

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
        self._ready()
        self.planned_motions.append("gripper open")
        if self.execute:
            self.gripper.open()

    def grasp(
        self, at: ObjectPose | None = None, z: float = GRASP_Z, opening: float | None = None
    ) -> GraspResult:
        """Descend to TCP height ``z`` (at ``at``), close, lift; success = grip detected.

        ``opening``: the fingers are first driven to this width (None: they stay as they
        are, fully open after the last grasp). A gripper fault ends the grasp as failed
        (the arm has lifted, or never descended); the fault itself is logged.
        """
        low = grasp_descent(self.current_target(), at, self.limits, z)
        if opening is not None:
            width = min(max(opening, 0.0), MAX_WIDTH)
            self.planned_motions.append(f"gripper to {width * 1000:.0f} mm")
            if self.execute:
                try:
                    self.gripper.move(width, PRE_GRASP_FORCE)
                except GripperError as e:
                    log.error("grasp not started: %s", e)
                    return GraspResult(False, 0.0, 0.0, None, False)
        self.move_to(low, speed=self.grasp_speed)
        self.planned_motions.append("gripper grip")
        gripped, width, fully_closed = False, 0.0, False
        if self.execute:
            try:
                gripped = self.gripper.grip()
                width = self.gripper.status().width
            except GripperError as e:
                log.error("grasp failed: %s", e)
        self.move_to(CartesianTarget(low.x, low.y, LIFT_Z, low.yaw), speed=self.grasp_speed)
        if self.execute and gripped:
            try:
                status = self.gripper.status()
                gripped, width = status.grip_detected, status.width
            except GripperError as e:
                log.error("grasp check failed: %s", e)
                gripped = False
        fully_closed = self.execute and width < CLOSED_WIDTH
        return GraspResult(gripped and not fully_closed, width, 0.0, None, fully_closed)

    def place_outside(self) -> None:
        """Carry the object beside the workspace, release it, go home.

        Returns None: what landed where is not known to the hardware.
        """
        here = self.current_target()
        self.move_to(CartesianTarget(here.x, here.y, max(here.z, HOVER_Z), here.yaw))
        self.move_to(DROP)
        self.open_gripper()
        self.home()
        return None
