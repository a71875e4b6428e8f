"""UR5 on ur_rtde with an RG2, behind the same :class:`Robot` interface as the simulator.

Safety first, in this order, for every motion:

1. the shared safety layer (:class:`~decograsp.robots.safety.SafetyLimits`) rejects
   non-finite, out-of-box and too-fast commands before anything reaches the driver;
2. a robot that faulted (protective or emergency stop, a motion call returning False, a
   call past its deadline, a lost connection) refuses every further command until an
   operator has cleared the cause on the pendant and called :meth:`UR5Robot.recover`;
   nothing is ever retried automatically;
3. blocking calls run under a deadline, because some ur_rtde calls wait without one;
4. the controller's watchdog stops the arm if this process stops talking to it.

**Dry run** (the default): every planned motion is logged and nothing is sent; the state
then follows the plan from the pose read at connection, so a whole task can be rehearsed.

Frames: commands arrive in the table frame and are converted once, by
:class:`~decograsp.robots.units.BaseFromTable`, to ur_rtde's base-frame axis-angle poses.
"""

from __future__ import annotations

import concurrent.futures
import logging
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from decograsp.errors import GripperError, MissingDependency, RobotError
from decograsp.geometry import wrap_half_turn
from decograsp.robots.base import HOVER_Z, LIFT_Z, MoveReport, Robot, grasp_descent
from decograsp.robots.motion import (
    GRASP_SPEED,
    JOINT_ACCELERATION,
    JOINT_SPEED,
    TCP_SPEED,
    linear_move,
)
from decograsp.robots.motion import TCP_ACCELERATION as ACCELERATION
from decograsp.robots.rg2 import RG2Gripper
from decograsp.robots.safety import CartesianTarget, SafetyLimits
from decograsp.robots.units import BaseFromTable
from decograsp.types import GraspResult, ObjectPose, RobotState

log = logging.getLogger(__name__)

WATCHDOG_HZ = 0.5  # the controller stops the arm after 2 s without a kick
CLOSED_WIDTH = 0.004  # m: below this the fingers closed on nothing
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
        self._pool = concurrent.futures.ThreadPoolExecutor(max_workers=1)
        self.planned_motions: list[str] = []

    # ------------------------------------------------------------------ connection
    def connect(self) -> UR5Robot:
        """Open RTDE (control + receive) under the deadline, arm the watchdog, read the pose."""
        control_mod, receive_mod = self._rtde or _import_rtde()
        self._receive = self._call(
            "RTDEReceiveInterface", receive_mod.RTDEReceiveInterface, self.host
        )
        if self.execute:
            # Uploads ur_rtde's script and stops any program (the pendant must be in Remote
            # Control on PolyScope > 5.5).
            self._control = self._call(
                "RTDEControlInterface", control_mod.RTDEControlInterface, self.host
            )
            self._check(
                self._call("setWatchdog", self._control.setWatchdog, WATCHDOG_HZ), "setWatchdog"
            )
        self.gripper.connect()
        self._planned = self._connect_target = self._actual_target()
        return self

    def close(self) -> None:
        """Stop any motion, then close RTDE and the gripper (idempotent)."""
        if self._control is not None:
            try:
                self._call("stopL", self._control.stopL, ACCELERATION)
                self._control.stopScript()
                self._control.disconnect()
            except RobotError:
                pass  # already faulted: nothing more to send
            self._control = None
        if self._receive is not None:
            self._receive.disconnect()
            self._receive = None
        self.gripper.close()
        self._pool.shutdown(wait=False, cancel_futures=True)

    # --------------------------------------------------------------- guarded calls
    def _call(self, what: str, fn: Callable[..., Any], *args: Any) -> Any:
        """Run a blocking driver call under the deadline; any failure faults the robot."""
        future = self._pool.submit(fn, *args)
        try:
            return future.result(timeout=self.deadline)
        except concurrent.futures.TimeoutError:
            self._fault = f"{what} did not return within {self.deadline} s"
        except RuntimeError as e:  # ur_rtde raises RuntimeError on a lost connection
            self._fault = f"{what} failed: {e}"
        raise RobotError(f"{self._fault}; the robot accepts no commands until recover()")

    def _check(self, ok: bool, what: str) -> None:
        """ur_rtde answers a refused or interrupted motion with False, not an exception."""
        if ok:
            return
        stopped = self._receive.isProtectiveStopped() or self._receive.isEmergencyStopped()
        self._fault = f"{what} returned False" + (" (protective/emergency stop)" if stopped else "")
        raise RobotError(f"{self._fault}; clear it on the pendant, then call recover()")

    def _ready(self) -> None:
        if self._receive is None:
            raise RobotError("robot not connected: call connect() first")
        if self._fault is not None:
            raise RobotError(f"robot faulted ({self._fault}); call recover() after clearing it")
        if self._receive.isProtectiveStopped() or self._receive.isEmergencyStopped():
            self._fault = "protective or emergency stop"
            raise RobotError("the robot is stopped (protective or emergency); call recover()")
        if self._control is not None:
            self._control.kickWatchdog()

    def recover(self) -> None:
        """Operator-initiated recovery after the cause of a fault has been cleared.

        A protective stop must be unlocked on the pendant (or the Dashboard server, at least
        5 s after the stop); this only checks that the arm is no longer stopped, re-uploads
        ur_rtde's control script and clears the fault.
        """
        if self._receive.isProtectiveStopped() or self._receive.isEmergencyStopped():
            raise RobotError("still stopped: unlock the protective / emergency stop first")
        if self._control is not None:
            self._check(
                self._call("reuploadScript", self._control.reuploadScript), "reuploadScript"
            )
            self._control.setWatchdog(WATCHDOG_HZ)
        self._fault = None
        self._planned = self._actual_target()

    # ----------------------------------------------------------------------- state
    def _actual_target(self) -> CartesianTarget:
        pose = self._call("getActualTCPPose", self._receive.getActualTCPPose)
        x, y, z, yaw = self.frame.table_pose(pose)
        return CartesianTarget(x, y, z, yaw)

    def current_target(self) -> CartesianTarget:
        """The TCP now (dry run: where the plan has put it)."""
        if not self.execute and self._planned is not None:
            return self._planned
        return self._actual_target()

    def state(self) -> RobotState:
        """TCP pose (table frame), joints and gripper opening."""
        self._ready()
        t = self.current_target()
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
        target, clamped = self.limits.clamp_step(self.current_target(), dx, dy, dyaw, dz)
        self.limits.check_target(target)
        return self._move(target, self.speed, clamped)

    def _move(self, target: CartesianTarget, speed: float, clamped: tuple[str, ...]) -> MoveReport:
        self._ready()
        start = self.current_target()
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

    def grasp(self, at: ObjectPose | None = None) -> GraspResult:
        """Descend to the grasp height (at ``at``), close, lift; success = grip detected.

        A gripper fault ends the grasp as failed (the arm has lifted or stays where it
        is); the fault itself is logged.
        """
        low = grasp_descent(self.current_target(), at, self.limits)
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
