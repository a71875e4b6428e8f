"""The simulated UR5 + RG2: a Cartesian controller and grasp routine on ``SimWorld``.

Cartesian motions are split into short straight waypoints; each is solved by the DLS IK
(gripper pointing down) and tracked by the joint position servos under full physics, so
collisions, gripper contacts and servo lag are all simulated. Because the jaws are
symmetric under a half turn, a yaw target is met by whichever of ``yaw`` and
``yaw + pi`` is closer to the current wrist angle.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from decograsp.errors import ConfigError, SafetyViolation, UnreachableError
from decograsp.geometry import tool_yaw, wrap_half_turn
from decograsp.robots.base import (
    GRASP_Z,
    HOVER_Z,
    RELEASE_MARGIN,
    MoveReport,
    Robot,
    grasp_descent,
    grasp_legs,
)
from decograsp.robots.motion import (
    PENDANT,
    UR5_RATED_JOINT_SPEED,
    SpeedProfile,
    Trapezoid,
    linear_move,
)
from decograsp.robots.phases import Phase, Timeline
from decograsp.robots.safety import CartesianTarget, SafetyLimits, TcpVelocity
from decograsp.robots.sim_servo import follow_path, ramp_fingers, settle_arm
from decograsp.robots.streaming import CONTROL_PERIOD, STREAM_HOLD, VelocityRamp
from decograsp.sim.gripper import STROKE
from decograsp.sim.ik import DLSSolver, solve_down
from decograsp.sim.ur5 import JOINT_NAMES
from decograsp.sim.world import HOME_Q, VIEW_Q, SimWorld
from decograsp.types import GraspResult, ObjectPose, RobotState

LIFT_CLEAR = 0.05  # an object counts as lifted when it rose at least this much (m)
CLOSED_WIDTH = 0.004  # below this opening the gripper closed on nothing (m)
DROP_TARGET = CartesianTarget(0.42, 0.0, 0.22, 0.0)  # above the drop zone
DROP_ZONE_X = 0.36  # m: the drop zone is the table beyond this x, outside the camera's view
CARRY_HOLD = 2.0  # s: a carried close lasts at most this long (the RG2's full stroke is 1 s)
FINGER_SPEED = 0.055  # half-opening rate, m/s (110 mm/s full stroke, like the RG2)
RATED_FINGER_SPEED = 0.0635  # the RG2 datasheet's top closing speed, 127 mm/s full stroke
WAYPOINT_STEP = 0.01  # Cartesian path resolution, m


class SimUR5(Robot):
    """UR5 with an RG2-style gripper in the simulated cell.

    The arm moves like the real UR5 at its speed profile (:mod:`decograsp.robots.motion`),
    so that simulated time is a real cell's.

    Args:
        world: The simulated world the arm lives in.
        limits: Safety limits checked before every command (default: the profile's caps).
        profile: The speeds and accelerations of every motion, as the real arm's
            (:class:`~decograsp.robots.motion.SpeedProfile`).
        kinematic_steps: Relative steps (:meth:`move_by`) put the arm at the end of its
            path at once, through the same IK and the same refusals, with no physics
            stepped and no simulated time passing (the report keeps the move's duration).
            For training's approach at the hover height, where nothing is touched; the
            grasp, streams and joint moves stay physical.
    """

    def __init__(
        self,
        world: SimWorld,
        limits: SafetyLimits | None = None,
        profile: SpeedProfile = PENDANT,
        kinematic_steps: bool = False,
    ) -> None:
        self.world = world
        self.kinematic_steps = kinematic_steps
        self.limits = limits or SafetyLimits.of(profile)
        self.limits.check_speed(profile.speed, profile.max_yaw_rate)
        self.limits.check_speed(profile.contact_speed)
        self.profile = profile
        self.speed = profile.speed
        self.grasp_speed = profile.contact_speed
        self.timeline = Timeline()
        self._carried: tuple[str, ...] = ()  # what the last grasp lifted
        self.ik = DLSSolver(world.model, JOINT_NAMES, world.gripper.tcp_site)
        self._ramp: VelocityRamp | None = None  # a streamed motion's setpoint
        self._q_stream = world.arm_joints()  # its last joint target
        self._last_tick = 0.0  # the streaming controller's last tick (simulated s)

    # ------------------------------------------------------------------------- queries
    def state(self) -> RobotState:
        """Current TCP pose (jaw yaw wrapped to a half turn), joints and opening."""
        w = self.world
        pos = w.tcp_position()
        yaw = tool_yaw(w.data.site_xmat[w.tcp_site])
        return RobotState(
            tcp=ObjectPose(float(pos[0]), float(pos[1]), wrap_half_turn(yaw)),
            z=float(pos[2]),
            joints=tuple(float(q) for q in w.arm_joints()),
            gripper_width=w.gripper_width(),
        )

    def current_target(self) -> CartesianTarget:
        """The current TCP pose as a target (full-turn yaw, as the wrist holds it)."""
        w = self.world
        pos = w.tcp_position()
        return CartesianTarget(
            float(pos[0]), float(pos[1]), float(pos[2]), tool_yaw(w.data.site_xmat[w.tcp_site])
        )

    def solve(
        self, target: CartesianTarget, q_seed: NDArray[np.float64] | None = None
    ) -> NDArray[np.float64]:
        """Joint angles that put the TCP at ``target`` (either jaw direction).

        Raises:
            UnreachableError: when no solution within tolerance and joint limits exists.
        """
        seed = self.world.arm_joints() if q_seed is None else q_seed
        pos = np.array([target.x, target.y, target.z])
        return solve_down(self.ik, pos, target.yaw, (seed, HOME_Q))

    # ------------------------------------------------------------------------ motions
    def move_to(self, target: CartesianTarget, speed: float | None = None) -> MoveReport:
        """Straight-line TCP motion to ``target``; rejected by the safety layer if unsafe."""
        return self._transfer(target, speed, settle=True)

    def move_by(self, dx: float, dy: float, dyaw: float, dz: float = 0.0) -> MoveReport:
        """Planar step (and ``dz``), clamped to the step caps and the workspace."""
        current = self.current_target()
        target, clamped = self.limits.clamp_step(current, dx, dy, dyaw, dz)
        self.limits.check_target(target)
        return self._move(target, self.speed, clamped, jump=self.kinematic_steps)

    def stream(self, velocity: TcpVelocity, hold: float = STREAM_HOLD) -> TcpVelocity:
        """Stream a TCP velocity (``speedL``): returns at once, the arm goes on meanwhile.

        The controller ramps toward ``velocity`` under the acceleration cap at 125 Hz as
        the world runs, and brakes to a stop ``hold`` seconds on unless another command
        comes. A waypoint out of reach stops the stream where it is. Returns the command
        as the safety layer bounded it.
        """
        live = self._ramp if self.world.controller == self._tick else None
        # Bounded from the controller's setpoint, not the measured TCP: when the arm lags
        # (the fingers pressing on the table or an object) the setpoint runs ahead, and a
        # bound from the TCP would let it leave the workspace, dragging the arm after it.
        here = live.setpoint if live is not None else self.current_target()
        acceleration = self.profile.acceleration
        velocity, _ = self.limits.clamp_velocity(here, velocity, hold, self.speed, acceleration)
        if live is None:
            live = self._ramp = VelocityRamp(here, acceleration)
            self._q_stream = self.world.arm_joints()
            self._last_tick = self.world.time
            self.world.control(self._tick)
        live.send(velocity, self.world.time + hold)
        return velocity

    def _tick(self) -> None:
        """The streaming controller, before a physics step: a new joint target at 125 Hz."""
        ramp, now = self._ramp, self.world.time
        if ramp is None or now < self._last_tick + CONTROL_PERIOD - 1e-9:
            return
        setpoint = ramp.advance(now, now - self._last_tick)
        self._last_tick = now
        try:
            self._q_stream = self.solve(setpoint, self._q_stream)
        except UnreachableError:
            ramp.send(TcpVelocity(), now)
            ramp.velocity = TcpVelocity()
        self.world.data.ctrl[self.world.arm_act] = self._q_stream
        if not ramp.moving:
            self._end_stream()

    def _end_stream(self) -> None:
        """Brake a streamed motion to a stop (``speedStop``) before any other motion."""
        ramp = self._ramp
        if ramp is not None and self.world.controller == self._tick:
            ramp.send(TcpVelocity(), self.world.time)
            while ramp.moving and self.world.controller == self._tick:
                self.world.step()
        if self.world.controller == self._tick:
            self.world.control(None)
        self._ramp = None

    def _transfer(
        self, target: CartesianTarget, speed: float | None = None, settle: bool = False
    ) -> MoveReport:
        """``move_to``; without ``settle``, on into the next motion without waiting at rest."""
        self.limits.check_target(target)
        speed = self.speed if speed is None else speed
        self.limits.check_speed(speed)
        return self._move(target, speed, clamped=(), settle=settle)

    def _move(
        self,
        target: CartesianTarget,
        speed: float,
        clamped: tuple[str, ...],
        jump: bool = False,
        settle: bool = True,
    ) -> MoveReport:
        self._end_stream()
        start = self.current_target()
        t0 = self.world.time
        dyaw = wrap_half_turn(target.yaw - start.yaw)
        p0 = np.array([start.x, start.y, start.z])
        p1 = np.array([target.x, target.y, target.z])
        dist = float(np.linalg.norm(p1 - p0))
        n = max(1, math.ceil(max(dist / WAYPOINT_STEP, abs(dyaw) / 0.1)))
        if not self.profile.trapezoids:
            profile = None
            # constant speed: the rotation at the profile's cap
            duration = max(dist / speed, abs(dyaw) / self.profile.max_yaw_rate, 0.02)
        else:
            caps = self.profile.acceleration, self.profile.max_yaw_rate
            profile = linear_move(dist, dyaw, speed, *caps)
            duration = max(profile.duration, 0.02)
        # Solve every waypoint first: an unreachable path is refused before any motion.
        q = self.world.arm_joints()
        waypoints = [self.world.data.ctrl[self.world.arm_act].copy()]
        for k in range(1, n + 1):
            s = k / n
            p = p0 + s * (p1 - p0)
            wp = CartesianTarget(float(p[0]), float(p[1]), float(p[2]), start.yaw + s * dyaw)
            q = self.solve(wp, q)
            waypoints.append(q)
        if profile is not None:  # no joint past the UR5's rating (the IK may ask for more)
            per_unit = n * float(np.abs(np.diff(waypoints, axis=0)).max())
            profile = profile.slowed_for(per_unit, UR5_RATED_JOINT_SPEED)
            duration = max(profile.duration, 0.02)
        if jump:  # kinematic: no simulated time passes; the report keeps the move's own
            self.world.set_arm_joints(waypoints[-1])
            elapsed = duration
        else:
            follow_path(self.world, waypoints, duration, profile)
            if settle:
                settle_arm(self.world, waypoints[-1])
            elapsed = self.world.time - t0
        reached = self.current_target()
        pos_err = float(np.linalg.norm(np.array([reached.x, reached.y, reached.z]) - p1))
        yaw_err = abs(wrap_half_turn(reached.yaw - target.yaw))
        return MoveReport(target, clamped, pos_err, yaw_err, elapsed)

    def _joint_move(self, q_goal: NDArray[np.float64]) -> None:
        """A ``moveJ``: the leading joint follows the UR5's joint-space trapezoid."""
        self._end_stream()
        q_start = self.world.data.ctrl[self.world.arm_act].copy()
        leading = float(np.abs(q_goal - q_start).max())
        profile = Trapezoid(leading, self.profile.joint_speed, self.profile.joint_acceleration)
        follow_path(self.world, [q_start, q_goal], max(profile.duration, 0.05), profile)
        settle_arm(self.world, q_goal)

    def set_joints(self, q: NDArray[np.float64]) -> None:
        """Drive the arm in joint space to ``q``; the TCP must stay inside the motion box."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise SafetyViolation(f"joint target must be 6 finite angles, got {q!r}")
        self.limits.check_joints(q)
        pos, _ = self.ik.site_pose(q)
        self.limits.check_target(
            CartesianTarget(
                float(pos[0]),
                float(pos[1]),
                float(pos[2]),
                tool_yaw(self.ik.data.site_xmat[self.ik.site_id]),
            )
        )
        self._joint_move(q)

    def home(self) -> None:
        """Joint-space move to the home configuration (TCP above the workspace)."""
        self._joint_move(HOME_Q.copy())

    def clear_view(self) -> None:
        """Joint move to the clear-view configuration (TCP 0.40 m above (0, -0.30))."""
        self._joint_move(VIEW_Q.copy())

    # ------------------------------------------------------------------------ gripper
    def open_gripper(self, width: float = STROKE) -> None:
        """Open to ``width`` (default: fully, 110 mm)."""
        self._fingers(min(width, STROKE) / 2, hold=0.1)

    def close_gripper(self) -> None:
        """Close until the force limit stops the fingers (or they meet)."""
        self._fingers(0.0, hold=0.3)

    def _fingers(self, half: float, hold: float) -> None:
        rated = self.profile.rated_gripper
        speed = RATED_FINGER_SPEED if rated else FINGER_SPEED
        ramp_fingers(self.world, half, speed, hold, as_rated=rated)

    # -------------------------------------------------------------------------- grasp
    def grasp(
        self,
        at: ObjectPose | None = None,
        z: float = GRASP_Z,
        opening: float | None = None,
        carry: TcpVelocity | None = None,
        contact: float | None = None,
    ) -> GraspResult:
        """The paper's 3-DOF grasp: descend to height ``z`` (at ``at``), close, lift.

        The arguments are :meth:`Robot.grasp <decograsp.robots.base.Robot.grasp>`'s.

        Success: some object rose by at least ``LIFT_CLEAR`` while touching the gripper,
        and the opening stayed above ``CLOSED_WIDTH`` (the fingers did not close fully).
        ``lifted`` names every object that rose that far, held or resting on what is.
        """
        w, timeline = self.world, self.timeline
        half = STROKE / 2 if opening is None else min(max(opening, 0.0), STROKE) / 2
        with timeline.during(Phase.descent):
            if abs(w.gripper_width() - 2 * half) > 0.002:
                self._fingers(half, hold=0.1)
            z_before = {s.name: s.z for s in w.objects_on_table()}
            here = self.current_target()
            low = grasp_descent(here, at, self.limits, z)
            if carry is None:
                for leg, speed in grasp_legs(here, low, self.profile, contact=contact):
                    self.move_to(leg, speed=speed)
        with timeline.during(Phase.close):
            if carry is not None:  # closing rides along with the target; the lift brakes it
                self.stream(carry, hold=CARRY_HOLD)
            self.close_gripper()
        if carry is not None:  # carried along: lift from where the close left it
            low = self.current_target()
        blended = self.profile.blended
        with timeline.during(Phase.lift):
            *gentle, (top, speed) = grasp_legs(low, low, self.profile, lift=True)
            for leg, slow in gentle:
                self.move_to(leg, speed=slow)
            if blended:  # judged at the top, on the way: the carry follows at once
                self._transfer(top, speed)
            else:
                self.move_to(top, speed=speed)
                w.settle(0.3)
        width = w.gripper_width()
        rise = {name: w.object_state(name).z - z0 for name, z0 in z_before.items()}
        lifted = tuple(name for name, dz in rise.items() if dz > LIFT_CLEAR)
        held = [name for name in lifted if w.touching_gripper(name)]
        held_name = max(held, key=rise.__getitem__) if held else None
        fully_closed = width < CLOSED_WIDTH
        self._carried = lifted
        return GraspResult(
            success=held_name is not None and not fully_closed,
            finger_width=width,
            lifted_height=0.0 if held_name is None else rise[held_name],
            object_name=held_name,
            fully_closed=fully_closed,
            object_class=None if held_name is None else w.class_of(held_name),
            lifted=lifted,
        )

    def place_outside(self, home: bool = True) -> tuple[str, ...]:
        """Carry what the last grasp lifted to the drop zone, release it, go home.

        ``home=False``: stay above the drop zone.

        The drop zone is the table beyond ``DROP_ZONE_X`` (out of the camera's view) and
        the floor past its edge. Of the objects the last grasp lifted, those that come to
        rest there are parked off the scene, like a bin emptied after each pick, and
        returned; nothing else is moved: an object dropped on the way, or pushed out of
        view by a grasp, stays where physics put it.
        """
        w, timeline = self.world, self.timeline
        here = self.current_target()
        blended = self.profile.blended
        with timeline.during(Phase.carry):
            if blended:
                self._transfer(DROP_TARGET)
            else:
                if here.z < DROP_TARGET.z:
                    self.move_to(CartesianTarget(here.x, here.y, DROP_TARGET.z, here.yaw))
                self.move_to(DROP_TARGET)
        with timeline.during(Phase.release):
            self.open_gripper(w.gripper_width() + RELEASE_MARGIN if blended else STROKE)
            w.settle(0.4)
        removed = tuple(n for n in self._carried if w.object_state(n).pose.x >= DROP_ZONE_X)
        for name in removed:
            w.park(name)
        self._carried = ()
        if home:
            with timeline.during(Phase.ret):
                self.home()
        return removed

    def move_to_hover(self, pose: ObjectPose) -> MoveReport:
        """Move the TCP above ``pose`` at the hover height with the jaws at its angle."""
        if not all(math.isfinite(v) for v in (pose.x, pose.y, pose.theta)):
            raise ConfigError(f"non-finite pose {pose}")
        here = self.current_target()
        if abs(here.z - HOVER_Z) > 0.005:
            self.move_to(CartesianTarget(here.x, here.y, HOVER_Z, here.yaw))
        return self.move_to(CartesianTarget(pose.x, pose.y, HOVER_Z, pose.theta))
