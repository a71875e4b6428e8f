"""The simulated world: one compiled cell, its state, and physics stepping with guards.

``SimWorld`` owns the MuJoCo model and data. It knows where the arm's joints and the
objects live in ``qpos``, places and parks objects, drives a sliding object along a path,
and steps the physics while watching MuJoCo's warning counters: MuJoCo silently resets the
state on NaN or huge values, so every step compares the counters and raises
:class:`~decograsp.errors.SimulationError` instead of carrying on with a reset state.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np
from numpy.typing import NDArray

from decograsp.errors import ConfigError, SimulationError
from decograsp.geometry import wrap_half_turn
from decograsp.sim.gripper import STROKE, GripperHandles
from decograsp.sim.scene import TABLE_HALF_SIZE, SceneConfig, build_spec, park_position
from decograsp.sim.ur5 import JOINT_NAMES
from decograsp.types import ObjectPose, ObjectState

_WATCHED_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)
# Home: TCP 0.30 m above (0, -0.22), jaws along x, elbow up, the arm almost out of the
# camera view (found once by the IK solver; see tests/test_ik.py).
HOME_Q = np.array([-0.5768, -2.3087, 1.8923, -1.1544, -1.5708, -2.1476])
# Clear view: TCP 0.40 m above (0, -0.30), same branch; no part of the arm is in the
# camera's view there (at home the gripper hides the table around (0, -0.23)).
VIEW_Q = np.array([-1.1410, -2.3994, 1.5828, -0.7542, -1.5708, -2.7118])


@dataclass(frozen=True)
class Placement:
    """Where a layout puts one object instance.

    Attributes:
        name: Instance name in the world's roster.
        x: Table-frame x of the object origin, metres.
        y: Table-frame y, metres.
        yaw: Rotation about z of the object's main axis, radians.
        z: Height of the object origin above the table at release, metres (0 to rest on
            the table; more to drop it onto others).
        quat: Full orientation at release as a unit quaternion ``(w, x, y, z)``, for
            objects dropped on their side; ``None``: upright (the resting pose) at ``yaw``.

    """

    name: str
    x: float
    y: float
    yaw: float
    z: float = 0.0
    quat: tuple[float, float, float, float] | None = None


class SimWorld:
    """A compiled grasping cell and its physics state.

    Args:
        config: Scene configuration (background, camera size, roster of instances).

    """

    def __init__(self, config: SceneConfig | None = None) -> None:
        self.config = config or SceneConfig()
        self.spec = build_spec(self.config)
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.gripper = GripperHandles()
        self.arm_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in JOINT_NAMES])
        self.arm_dof = np.array([m.jnt_dofadr[m.joint(n).id] for n in JOINT_NAMES])
        self.arm_act = np.array([m.actuator(f"{n}_servo").id for n in JOINT_NAMES])
        self.finger_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in self.gripper.joints])
        self.finger_dof = np.array([m.jnt_dofadr[m.joint(n).id] for n in self.gripper.joints])
        self.gripper_act = m.actuator(self.gripper.actuator).id
        self.tcp_site = m.site(self.gripper.tcp_site).id
        self.object_names = self.config.instance_names()
        self.object_classes = dict(zip(self.object_names, self.config.roster, strict=True))
        self.object_body = {n: m.body(n).id for n in self.object_names}
        self.object_qpos = {n: m.jnt_qposadr[m.joint(f"{n}_free").id] for n in self.object_names}
        self.object_dof = {n: m.jnt_dofadr[m.joint(f"{n}_free").id] for n in self.object_names}
        self.object_geoms = {
            n: np.flatnonzero(m.geom_bodyid == self.object_body[n]) for n in self.object_names
        }
        self._contype = m.geom_contype.copy()
        self._conaffinity = m.geom_conaffinity.copy()
        # Geom id -> object instance index (-1: table, robot, floor).
        self.geom_instance = np.full(m.ngeom, -1, dtype=np.int32)
        for k, n in enumerate(self.object_names):
            self.geom_instance[self.object_geoms[n]] = k
        robot_bodies = {m.body(b).id for b in ("gripper", *self.gripper.finger_bodies)}
        self.gripper_geoms = np.flatnonzero(np.isin(m.geom_bodyid, list(robot_bodies)))
        self._drive: _Drive | None = None
        self._observer: Callable[[], None] | None = None
        self._controller: Callable[[], None] | None = None
        self._observer_period = 0.0
        self._observer_next = 0.0
        self.reset()

    # ----------------------------------------------------------------------------- state
    @property
    def time(self) -> float:
        """Simulated time since the last reset, seconds."""
        return float(self.data.time)

    def reset(self, arm_q: NDArray[np.float64] | None = None) -> None:
        """Return to a clean state: arm at ``arm_q`` (default home), gripper open, all parked."""
        mujoco.mj_resetData(self.model, self.data)
        self._drive = None
        self._controller = None
        for slot, name in enumerate(self.object_names):
            self._write_object(name, park_position(slot), 0.0)
            self._set_active(name, False)
        self.set_arm_joints(HOME_Q if arm_q is None else arm_q)
        self.data.qpos[self.finger_qpos] = STROKE / 2  # open
        self.data.ctrl[self.gripper_act] = STROKE / 2
        mujoco.mj_forward(self.model, self.data)

    def set_arm_joints(self, q: NDArray[np.float64]) -> None:
        """Teleport the arm to joint angles ``q`` (servo targets follow, velocities zero)."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise ConfigError(f"arm joint vector must be 6 finite numbers, got {q!r}")
        self.data.qpos[self.arm_qpos] = q
        self.data.qvel[self.arm_dof] = 0.0
        self.data.ctrl[self.arm_act] = q
        mujoco.mj_forward(self.model, self.data)

    def arm_joints(self) -> NDArray[np.float64]:
        """Current arm joint angles, radians."""
        return self.data.qpos[self.arm_qpos].copy()

    def gripper_width(self) -> float:
        """Measured opening between the pad faces, metres."""
        return float(self.data.qpos[self.finger_qpos].sum())

    def tcp_position(self) -> NDArray[np.float64]:
        """World position of the TCP, metres."""
        return self.data.site_xpos[self.tcp_site].copy()

    # --------------------------------------------------------------------------- objects
    def _set_active(self, name: str, active: bool) -> None:
        """Switch an instance's contacts and gravity on (in the scene) or off (parked).

        A parked object floats without contacts, so the physics spends nothing on it;
        only these two model fields change, the compiled structure stays the same.
        """
        g = self.object_geoms[name]
        m = self.model
        m.geom_contype[g] = self._contype[g] if active else 0
        m.geom_conaffinity[g] = self._conaffinity[g] if active else 0
        m.body_gravcomp[self.object_body[name]] = 0.0 if active else 1.0

    def _write_object(
        self, name: str, pos: Iterable[float], yaw: float, quat: NDArray[np.float64] | None = None
    ) -> None:
        adr = self.object_qpos[name]
        self.data.qpos[adr : adr + 3] = list(pos)
        if quat is None:
            quat = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
        self.data.qpos[adr + 3 : adr + 7] = quat
        dof = self.object_dof[name]
        self.data.qvel[dof : dof + 6] = 0.0

    def place(self, placements: Iterable[Placement]) -> None:
        """Put objects at their placements; every other object stays where it is."""
        for p in placements:
            if p.name not in self.object_qpos:
                raise ConfigError(f"no object instance {p.name!r} in this world's roster")
            self._write_object(p.name, (p.x, p.y, p.z + 1e-4), p.yaw, _unit_quat(p))
            self._set_active(p.name, True)
        mujoco.mj_forward(self.model, self.data)

    def park(self, name: str) -> None:
        """Take an object out of the scene (its slot on the floor, out of the camera's view)."""
        if self._drive is not None and self._drive.name == name:
            self._drive = None
        self._write_object(name, park_position(self.object_names.index(name)), 0.0)
        self._set_active(name, False)
        mujoco.mj_forward(self.model, self.data)

    def object_state(self, name: str) -> ObjectState:
        """Ground truth of one instance."""
        adr = self.object_qpos[name]
        x, y, z = self.data.qpos[adr : adr + 3]
        w, qx, qy, qz = self.data.qpos[adr + 3 : adr + 7]
        # Yaw of the body's x axis projected on the table (robust to small tilts).
        yaw = math.atan2(2 * (w * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
        on_table = (
            abs(x) <= TABLE_HALF_SIZE[0]
            and abs(y) <= TABLE_HALF_SIZE[1]
            and z > -0.05
            and self.model.body_gravcomp[self.object_body[name]] == 0.0
        )
        return ObjectState(
            name=name,
            class_name=self.object_classes[name],
            pose=ObjectPose(float(x), float(y), wrap_half_turn(yaw)),
            z=float(z),
            on_table=bool(on_table),
        )

    def objects_on_table(self) -> list[ObjectState]:
        """Ground truth of every instance currently on the table, in roster order."""
        states = (self.object_state(n) for n in self.object_names)
        return [s for s in states if s.on_table]

    def touching_gripper(self, name: str) -> bool:
        """True when any contact joins the gripper and the instance ``name``."""
        body = self.object_body[name]
        d = self.data
        for i in range(d.ncon):
            g1, g2 = d.contact.geom1[i], d.contact.geom2[i]
            b1, b2 = self.model.geom_bodyid[g1], self.model.geom_bodyid[g2]
            if (b1 == body and g2 in self.gripper_geoms) or (
                b2 == body and g1 in self.gripper_geoms
            ):
                return True
        return False

    @property
    def driven_object(self) -> str | None:
        """Name of the object currently slid by a motion path, if any."""
        return None if self._drive is None else self._drive.name

    def driven_velocity(self) -> tuple[float, float]:
        """The planar velocity the drive gives its object now, m/s ((0, 0): none driven)."""
        drive = self._drive
        if drive is None:
            return 0.0, 0.0
        p = self.object_state(drive.name).pose
        return drive.path.velocity(self.time - drive.t0, np.array([p.x, p.y]))

    def drive(self, name: str, path: MotionPath | None) -> None:
        """Make ``name`` slide along ``path`` until it is lifted off the table (None: stop).

        The drive is a motor's (a toy's wheels, a belt): a finger that touches the object
        pushes it aside through contact physics, and it drives on from where it was pushed.
        """
        if path is not None and name not in self.object_qpos:
            raise ConfigError(f"no object instance {name!r} in this world's roster")
        self._drive = None if path is None else _Drive(name, path, self.time)

    # --------------------------------------------------------------------------- physics
    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` steps.

        Raises:
            SimulationError: if MuJoCo flagged a bad state (NaN, huge velocity or
                acceleration); the data were reset by MuJoCo and the episode must end.

        """
        m, d = self.model, self.data
        before = [d.warning[w].number for w in _WATCHED_WARNINGS]
        for _ in range(n):
            if self._drive is not None:
                self._apply_drive()
            if self._controller is not None:
                self._controller()
            mujoco.mj_step(m, d)
            if self._observer is not None and d.time >= self._observer_next:
                self._observer_next = d.time + self._observer_period
                self._observer()
        after = [d.warning[w].number for w in _WATCHED_WARNINGS]
        if after != before or not np.all(np.isfinite(d.qpos)):
            bad = [
                w.name for w, b, a in zip(_WATCHED_WARNINGS, before, after, strict=True) if a != b
            ]
            raise SimulationError(f"physics diverged at t={d.time:.3f} s ({', '.join(bad)})")

    def control(self, callback: Callable[[], None] | None) -> None:
        """Call ``callback`` before every physics step (None: stop).

        The robot's own controller, running beside the world whoever steps it: a streamed
        motion goes on while the loop computes (:mod:`decograsp.robots.streaming`).
        """
        self._controller = callback

    @property
    def controller(self) -> Callable[[], None] | None:
        """The callback of :meth:`control` (None after a reset)."""
        return self._controller

    def observe(self, callback: Callable[[], None] | None, period: float = 0.2) -> None:
        """Call ``callback`` every ``period`` seconds of simulated time (None: stop).

        Used to record videos of motions that run inside the controller.
        """
        self._observer = callback
        self._observer_period = period
        self._observer_next = self.time

    def settle(self, seconds: float = 0.5) -> None:
        """Let the physics run with the current servo targets for ``seconds``."""
        self.step(max(1, round(seconds / self.model.opt.timestep)))

    def _apply_drive(self) -> None:
        drive = self._drive
        assert drive is not None
        name = drive.name
        state = self.object_state(name)
        if state.z > 0.01:
            self._drive = None  # lifted: its wheels (or the belt) no longer reach it
            return
        vx, vy = drive.path.velocity(self.time - drive.t0, np.array([state.pose.x, state.pose.y]))
        # Kinematic drive: advance the pose directly (friction would eat a velocity set on
        # the free joint within one step) and keep the planar velocity zero, so the table's
        # friction holds the object in place between steps - like a hidden conveyor. A
        # contact's push within a step moves the object before the next step zeroes it.
        dt = self.model.opt.timestep
        adr, dof = self.object_qpos[name], self.object_dof[name]
        self.data.qpos[adr] += vx * dt
        self.data.qpos[adr + 1] += vy * dt
        if math.hypot(vx, vy) > 1e-6:
            # Turn the main axis toward the heading (a mouse runs nose first).
            err = wrap_half_turn(math.atan2(vy, vx) - state.pose.theta)
            turn = np.zeros(4)
            mujoco.mju_axisAngle2Quat(turn, np.array([0.0, 0.0, 1.0]), err * dt / 0.1)
            quat = self.data.qpos[adr + 3 : adr + 7].copy()
            mujoco.mju_mulQuat(quat, turn, quat)
            self.data.qpos[adr + 3 : adr + 7] = quat
        self.data.qvel[[dof, dof + 1, dof + 5]] = 0.0

    def class_of(self, name: str) -> str:
        """Catalog class name of an instance."""
        return self.object_classes[name]


def _unit_quat(p: Placement) -> NDArray[np.float64] | None:
    """The placement's orientation normalised (MuJoCo wants unit quaternions), or None."""
    if p.quat is None:
        return None
    q = np.asarray(p.quat, dtype=np.float64)
    norm = float(np.linalg.norm(q)) if q.shape == (4,) else 0.0
    # A near-zero or non-finite quaternion has no direction to normalise to.
    if not (math.isfinite(norm) and norm > 1e-6):
        raise ConfigError(f"orientation of {p.name} must be a non-zero quaternion, got {p.quat}")
    return q / norm


class MotionPath(Protocol):
    """Velocity field of a sliding object (implementations in :mod:`decograsp.sim.layouts`)."""

    def velocity(self, t: float, xy: NDArray[np.float64]) -> tuple[float, float]:
        """Planar velocity (m/s) at time ``t`` since the start, at position ``xy``."""
        ...


@dataclass
class _Drive:
    name: str
    path: MotionPath
    t0: float
