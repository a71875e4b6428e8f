"""Where to move and where to grasp, given a tracked target and its motion.

The trigger tolerates ``|a| < EPSILON``, so a policy leaves the TCP off the object's
centre even with perfect poses (a median 5.4 mm for the shipped one), and a moving object
slides on during the 1-2 s of the descent. The aimed grasp (``LoopSettings(aim=True)``)
therefore descends, in one straight line, to where the target will be when the jaws
arrive (:func:`aim_point`); while tracking, each step carries the TCP along with the
target's motion (:func:`~decograsp.policy.action.step_motion`), so that it keeps up and
the trigger, trained on still objects, can fire. ``aim=False`` is the paper's rule:
straight down from where the trigger left the TCP.

Streamed at camera rate (``LoopSettings(stream=True)``), a step is a velocity
(:func:`~decograsp.policy.action.stream_velocity`), and the descent itself follows the
target frame by frame (:func:`~decograsp.policy.action.track_down`): a prediction over the
1-2 s of a descent from the top misses a target that turns or bounces meanwhile.
"""

from __future__ import annotations

import contextlib
import math

import numpy as np

from decograsp.errors import UnreachableError
from decograsp.geometry import wrap_half_turn
from decograsp.policy.action import MAX_STEP_XY, MAX_STEP_YAW, Velocity
from decograsp.robots.base import GRASP_Z, HOVER_Z, Robot, grasp_descent
from decograsp.types import ObjectPose, RobotState

HOVER_TOLERANCE = 0.01  # m: closer to HOVER_Z than this, the arm does not move there first
FOLLOW_SPEED = 0.01  # m/s: slower tracked motion is taken for measurement noise
STILL: Velocity = (0.0, 0.0)


def followed(velocity: Velocity, aim: bool) -> Velocity:
    """The tracked motion the loop compensates: none unless aiming, none below noise."""
    return velocity if aim and math.hypot(*velocity) >= FOLLOW_SPEED else STILL


def moved(pose: ObjectPose, velocity: Velocity, seconds: float) -> ObjectPose:
    """``pose`` moved on by ``velocity`` for ``seconds``."""
    return ObjectPose(pose.x + velocity[0] * seconds, pose.y + velocity[1] * seconds, pose.theta)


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


def go_to_hover(robot: Robot, over: ObjectPose | None = None) -> bool:
    """Put the TCP at the hover height the policy was trained at; whether it moved.

    Home is higher, so the arm's silhouette in the overhead view is larger there, and the
    grasp's descent longer. ``over``: straight to the hover point above this pose, the
    jaws at its angle (kept inside the workspace), in one move from wherever the arm is;
    None: straight down from where the TCP is.
    """
    if over is not None:
        here = robot.current_target()
        with contextlib.suppress(UnreachableError):
            robot.move_to(grasp_descent(here, over, robot.limits, HOVER_Z))
        return True
    dz = HOVER_Z - robot.state().z
    if abs(dz) < HOVER_TOLERANCE:
        return False
    with contextlib.suppress(UnreachableError):
        robot.move_by(0.0, 0.0, 0.0, dz)
    return True
