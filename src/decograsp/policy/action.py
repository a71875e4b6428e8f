"""The policy's action, as the training env and the vision loop both execute it.

An action ``a = (dx, dy, dtheta)`` in [-1, 1]^3 moves the TCP by ``a * (MAX_STEP_XY,
MAX_STEP_XY, MAX_STEP_YAW)`` in one control step (:func:`scale_action`). The grasp is
triggered by the paper's rule: ``|a| < EPSILON`` for ``TRIGGER_STEPS`` consecutive steps
(:class:`GraspTrigger`). A step at its own pace is a move (:func:`step_motion`), a step
streamed at camera rate a velocity (:func:`stream_velocity`), and a streamed descent
follows the target frame by frame (:func:`track_down`). The env
(:mod:`decograsp.policy.env`) and the loop (:mod:`decograsp.loop.system`) use these, so
the policy acts in the loop exactly as it was trained.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from enum import StrEnum
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from decograsp.geometry import wrap_half_turn
from decograsp.robots.base import GRASP_Z, Robot, gentle_from
from decograsp.robots.safety import TcpVelocity
from decograsp.types import ObjectPose

MAX_STEP_XY = 0.03  # m per control step at |action| = 1
MAX_STEP_YAW = math.radians(20.0)  # rad per control step at |action| = 1 (the safety cap)
EPSILON = 0.25  # action-norm threshold of the grasp trigger
TRIGGER_STEPS = 2  # consecutive small actions that trigger the grasp
DESCENT_STEP = 0.02  # m per control step (descend variant)
DESCENT_FLOOR = GRASP_Z + 0.05  # m: the rest of the way is the grasp's own descent
# s: a streamed step closes the action's offset at this rate (1 / the loop's gain), slow
# enough against the camera-rate loop's period and the arm's lag to keep it stable.
STREAM_HORIZON = 0.15
DESCENT_SPEED = 0.03  # m/s while streaming (descend variant): about 2 cm a blocking step
Z_REACHED = 0.003  # m: a streamed descent this close to its height has arrived
MAX_DESCENT_FRAMES = 300  # a streamed descent gives up after this many frames

Velocity = tuple[float, float]


class ControllerKind(StrEnum):
    """What turns observations into actions (``--controller``)."""

    policy = "policy"  # the shipped (or a given) PPO policy
    scripted = "scripted"  # the straight-line controller of decograsp.policy.scripted


class Controller(Protocol):
    """Anything with SB3's ``predict`` signature: the PPO policy, the scripted controller."""

    def predict(
        self, observation: NDArray[np.float32], deterministic: bool = True
    ) -> tuple[NDArray[np.float32], Any]:
        """Action for one observation."""
        ...


def clip_action(action: ArrayLike) -> NDArray[np.float64]:
    """The action as float64, clipped to the action space [-1, 1]^3."""
    return np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)


def scale_action(action: NDArray[np.float64]) -> tuple[float, float, float]:
    """``(dx, dy, dyaw)`` in metres and radians of a clipped action."""
    return (action[0] * MAX_STEP_XY, action[1] * MAX_STEP_XY, action[2] * MAX_STEP_YAW)


class GraspTrigger:
    """The paper's grasp trigger: ``steps`` consecutive actions of norm under ``epsilon``.

    Args:
        epsilon: Action-norm threshold.
        steps: Consecutive small actions that fire it.
    """

    def __init__(self, epsilon: float = EPSILON, steps: int = TRIGGER_STEPS) -> None:
        self.epsilon, self.steps = epsilon, steps
        self.small = 0  # small actions in a row so far

    def update(self, action: NDArray[np.float64]) -> bool:
        """Count one executed action; whether the grasp fires now."""
        self.small = self.small + 1 if float(np.linalg.norm(action)) < self.epsilon else 0
        return self.small >= self.steps

    def reset(self) -> None:
        """Forget the count (a new episode or target)."""
        self.small = 0


def step_motion(
    action: np.ndarray, velocity: Velocity, carry: float, z: float, descend: bool
) -> tuple[float, float, float, float]:
    """``(dx, dy, dyaw, dz)`` of one control step.

    The scaled action, plus the target's motion over ``carry`` seconds (how long the last
    step's motion took); in the descend variant the TCP (at height ``z``) is also lowered
    by ``DESCENT_STEP``, down to ``DESCENT_FLOOR``.
    """
    dx, dy, dyaw = scale_action(action)
    dz = -min(DESCENT_STEP, max(0.0, z - DESCENT_FLOOR)) if descend else 0.0
    return dx + velocity[0] * carry, dy + velocity[1] * carry, dyaw, dz


def stream_velocity(action: np.ndarray, velocity: Velocity, z: float, descend: bool) -> TcpVelocity:
    """The TCP velocity of one streamed control step (:meth:`Robot.stream`).

    The scaled action, as an offset to close in ``STREAM_HORIZON``, plus the target's own
    motion; in the descend variant the TCP (at height ``z``) also sinks at
    ``DESCENT_SPEED``, down to ``DESCENT_FLOOR``.
    """
    dx, dy, dyaw = scale_action(action)
    vz = -DESCENT_SPEED if descend and z > DESCENT_FLOOR else 0.0
    h = STREAM_HORIZON
    return TcpVelocity(dx / h + velocity[0], dy / h + velocity[1], vz, dyaw / h)


def track_down(
    robot: Robot,
    where: Callable[[], tuple[ObjectPose, Velocity] | None],
    z: float,
    contact: float | None = None,
) -> TcpVelocity:
    """Stream the jaws down to TCP height ``z`` over a moving target, following it.

    Every frame, ``where`` says where the target is now and how it moves (None: not seen
    this frame, the last command is renewed); the TCP moves with it, closes the offset in
    ``STREAM_HORIZON`` and sinks: fast down to where a grasp turns gentle
    (:func:`~decograsp.robots.base.gentle_from`, with ``contact`` from depth), braking
    to the robot's gentle grasp speed there. So the jaws arrive over the
    target where it is then, bounces included, rather than where a prediction made at the
    top said it would be. Returns the target's velocity at the bottom: the jaws close
    carried along at it (``Robot.grasp(carry=...)``).
    """
    h, command, carry = STREAM_HORIZON, TcpVelocity(), TcpVelocity()
    profile = robot.profile
    gentle = gentle_from(profile, z, contact)
    gentle = math.inf if gentle is None else gentle
    for _ in range(MAX_DESCENT_FRAMES):
        seen = where()
        state = robot.state()
        if state.z <= z + Z_REACHED:
            break
        if seen is not None:
            pose, (vx, vy) = seen
            carry = TcpVelocity(vx, vy)
            dyaw = wrap_half_turn(pose.theta - state.tcp.theta)
            # As fast as lets it brake to the grasp speed by ``gentle``, at half the
            # profile's acceleration (a frame's delay before the next command).
            above = max(state.z - gentle, 0.0)
            brake = math.sqrt(robot.grasp_speed**2 + profile.acceleration * above)
            vz = -min(profile.speed, brake, (state.z - z) / h)
            dx, dy = pose.x - state.tcp.x, pose.y - state.tcp.y
            command = TcpVelocity(vx + dx / h, vy + dy / h, vz, dyaw / h)
        robot.stream(command)
    return carry
