"""Where to move and where to grasp, given a tracked target and its motion.

The trigger tolerates ``|a| < EPSILON``, so a policy leaves the TCP off the object's
centre even with perfect poses (a median 5.4 mm for the shipped one, 11.6 mm for the one
trained on the paper's reward), and a moving object slides on during the 1-2 s of the
descent. The aimed grasp (``LoopSettings(aim=True)``) therefore descends, in
one straight line, to where the target will be when the jaws arrive (:func:`aim_point`);
while tracking, each step carries the TCP along with the target's motion
(:func:`step_motion`), so that it keeps up and the trigger, trained on still objects,
can fire. ``aim=False`` is the paper's rule: straight down from where the trigger left the
TCP.

Streamed at camera rate (``LoopSettings(stream=True)``), a step is a velocity
(:func:`stream_velocity`), and the descent itself follows the target frame by frame
(:func:`track_down`): a prediction over the 1-2 s of a descent from the top misses a
target that turns or bounces meanwhile.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable

import numpy as np

from decograsp.errors import UnreachableError
from decograsp.geometry import wrap_half_turn
from decograsp.policy.action import MAX_STEP_XY, MAX_STEP_YAW, scale_action
from decograsp.robots.base import GRASP_Z, HOVER_Z, Robot
from decograsp.robots.safety import TcpVelocity
from decograsp.types import ObjectPose, RobotState

HOVER_TOLERANCE = 0.01  # m: closer to HOVER_Z than this, the arm does not move there first
FOLLOW_SPEED = 0.01  # m/s: slower tracked motion is taken for measurement noise
DESCENT_STEP = 0.02  # m per control step (descend variant)
DESCENT_FLOOR = GRASP_Z + 0.05  # m: the rest of the way is the grasp's own descent
# s: a streamed step closes the action's offset at this rate (1 / the loop's gain), slow
# enough against the camera-rate loop's period and the arm's lag to keep it stable.
STREAM_HORIZON = 0.15
DESCENT_SPEED = 0.03  # m/s while streaming (descend variant): about 2 cm a blocking step
Z_REACHED = 0.003  # m: a streamed descent this close to its height has arrived
MAX_DESCENT_FRAMES = 300  # a streamed descent gives up after this many frames

Velocity = tuple[float, float]
STILL: Velocity = (0.0, 0.0)


def followed(velocity: Velocity, aim: bool) -> Velocity:
    """The tracked motion the loop compensates: none unless aiming, none below noise."""
    return velocity if aim and math.hypot(*velocity) >= FOLLOW_SPEED else STILL


def moved(pose: ObjectPose, velocity: Velocity, seconds: float) -> ObjectPose:
    """``pose`` moved on by ``velocity`` for ``seconds``."""
    return ObjectPose(pose.x + velocity[0] * seconds, pose.y + velocity[1] * seconds, pose.theta)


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
    robot: Robot, where: Callable[[], tuple[ObjectPose, Velocity] | None], z: float
) -> TcpVelocity:
    """Stream the jaws down to TCP height ``z`` over a moving target, following it.

    Every frame, ``where`` says where the target is now and how it moves (None: not seen
    this frame, the last command is renewed); the TCP moves with it, closes the offset in
    ``STREAM_HORIZON`` and sinks at the robot's grasp speed. So the jaws arrive over the
    target where it is then, bounces included, rather than where a prediction made at the
    top said it would be. Returns the target's velocity at the bottom: the jaws close
    carried along at it (``Robot.grasp(carry=...)``).
    """
    h, command, carry = STREAM_HORIZON, TcpVelocity(), TcpVelocity()
    for _ in range(MAX_DESCENT_FRAMES):
        seen = where()
        state = robot.state()
        if state.z <= z + Z_REACHED:
            break
        if seen is not None:
            pose, (vx, vy) = seen
            carry = TcpVelocity(vx, vy)
            dyaw = wrap_half_turn(pose.theta - state.tcp.theta)
            vz = -min(robot.grasp_speed, (state.z - z) / h)
            dx, dy = pose.x - state.tcp.x, pose.y - state.tcp.y
            command = TcpVelocity(vx + dx / h, vy + dy / h, vz, dyaw / h)
        robot.stream(command)
    return carry


def aim_point(
    pose: ObjectPose, velocity: Velocity, age: float, state: RobotState, grasp_speed: float
) -> ObjectPose:
    """Where the jaws should close on a target that was at ``pose`` ``age`` seconds ago.

    The correction from the TCP to the pose is capped at one action step, so one bad frame
    cannot send the grasp far; the target's motion is then added over ``age`` plus the
    descent, whose duration depends on its own length (a fixed point).
    """
    tcp = state.tcp
    dx, dy = pose.x - tcp.x, pose.y - tcp.y
    scale = min(1.0, MAX_STEP_XY / max(math.hypot(dx, dy), 1e-9))
    dyaw = float(np.clip(wrap_half_turn(pose.theta - tcp.theta), -MAX_STEP_YAW, MAX_STEP_YAW))
    x, y = tcp.x + dx * scale, tcp.y + dy * scale
    vx, vy = velocity
    drop, lead = state.z - GRASP_Z, 0.0
    for _ in range(10):  # converges by |v| / grasp_speed (< 1) per pass
        ahead = math.hypot(x + vx * (age + lead) - tcp.x, y + vy * (age + lead) - tcp.y)
        lead = math.hypot(ahead, drop) / grasp_speed
    return ObjectPose(x + vx * (age + lead), y + vy * (age + lead), tcp.theta + dyaw)


def go_to_hover(robot: Robot) -> bool:
    """Lower the TCP to the hover height the policy was trained at; whether it moved.

    Home is higher, so the arm's silhouette in the overhead view is larger there, and the
    grasp's descent longer.
    """
    dz = HOVER_Z - robot.state().z
    if abs(dz) < HOVER_TOLERANCE:
        return False
    with contextlib.suppress(UnreachableError):
        robot.move_by(0.0, 0.0, 0.0, dz)
    return True
