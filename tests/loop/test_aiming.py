"""Where the loop aims a grasp (loop/aiming.py): capped corrections, moving targets."""

import math

import numpy as np
import pytest

from decograsp.loop.aiming import aim_point
from decograsp.policy.action import MAX_STEP_XY, MAX_STEP_YAW, track_down
from decograsp.robots.base import GRASP_Z
from decograsp.robots.motion import PENDANT, RATED, SpeedProfile
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim.world import SimWorld
from decograsp.types import ObjectPose, RobotState


class _ArmAt:
    """Just enough robot to aim a grasp: a TCP pose and a grasp speed."""

    grasp_speed = 0.1

    def __init__(self, x: float, y: float, theta: float, z: float) -> None:
        self._state = RobotState(ObjectPose(x, y, theta), z, (0.0,) * 6, 0.11)

    def state(self) -> RobotState:
        return self._state


def _aim(robot: _ArmAt, pose: ObjectPose, velocity=(0.0, 0.0), age: float = 0.0) -> ObjectPose:
    return aim_point(pose, velocity, age, robot.state(), robot.grasp_speed)


def test_the_grasp_is_aimed_at_the_target_within_one_action_step() -> None:
    # Near: the jaws go straight to the target's pose.
    at = _aim(_ArmAt(0.10, 0.0, 0.0, 0.18), ObjectPose(0.11, -0.005, math.radians(8)))
    assert (at.x, at.y, at.theta) == pytest.approx((0.11, -0.005, math.radians(8)))
    # Far (a bad frame): at most one action step towards it, in xy and in yaw.
    at = _aim(_ArmAt(0.10, 0.0, 0.0, 0.18), ObjectPose(0.20, 0.0, math.radians(60)))
    assert (at.x, at.y, at.theta) == pytest.approx((0.10 + MAX_STEP_XY, 0.0, MAX_STEP_YAW))
    # Across the +-pi/2 seam the short way round: -88 deg is 4 deg from +88 deg.
    at = _aim(_ArmAt(0.0, 0.0, math.radians(88), 0.18), ObjectPose(0.0, 0.0, math.radians(-88)))
    assert at.theta == pytest.approx(math.radians(92))


def test_a_moving_target_is_led_by_its_motion_over_the_descent() -> None:
    # Straight below: a 0.16 m descent at 0.1 m/s takes 1.6 s, plus 0.2 s since the frame.
    robot = _ArmAt(0.0, 0.0, 0.0, GRASP_Z + 0.16)
    at = _aim(robot, ObjectPose(0.0, 0.0, 0.0), velocity=(0.0, 0.05), age=0.2)
    lead = at.y / 0.05
    # The descent is longer than the drop, since it also runs along with the target.
    assert at.x == 0.0 and lead > 0.2 + 1.6
    assert lead - 0.2 == pytest.approx(math.hypot(0.16, at.y) / 0.1, abs=0.01)


def test_a_streamed_descent_follows_the_target_through_a_bounce(robot: SimUR5) -> None:
    world = robot.world
    robot.move_to_hover(ObjectPose(0.0, 0.0, 0.0))
    t0 = world.time

    def target_at(t: float) -> tuple[ObjectPose, tuple[float, float]]:
        # 6 cm/s along x, bouncing back off a wall 3 cm away after 0.5 s
        if t < 0.5:
            return ObjectPose(0.06 * t, 0.0, 0.0), (0.06, 0.0)
        return ObjectPose(0.03 - 0.06 * (t - 0.5), 0.0, 0.0), (-0.06, 0.0)

    def where() -> tuple[ObjectPose, tuple[float, float]]:
        world.settle(0.08)  # a frame's compute
        return target_at(world.time - t0)

    carry = track_down(robot, where, GRASP_Z)
    state = robot.state()
    target, velocity = target_at(world.time - t0)
    assert state.z == pytest.approx(GRASP_Z, abs=0.004)
    assert abs(state.tcp.x - target.x) < 0.006 and abs(state.tcp.y) < 0.003
    assert (carry.vx, carry.vy) == velocity  # the jaws close carried along with it
    # A prediction made at the top would have the jaws 8 cm on, past the wall.
    assert world.time - t0 > 1.3


@pytest.mark.parametrize("profile", [PENDANT, RATED], ids=lambda p: p.name)
def test_a_streamed_descent_is_gentle_only_where_a_finger_could_touch(
    clean_world: SimWorld, profile: SpeedProfile
) -> None:
    robot = SimUR5(clean_world, profile=profile)
    robot.move_to_hover(ObjectPose(0.0, 0.0, 0.0))
    contact = GRASP_Z + 0.05  # from depth: above the profile's 3 cm
    heights: list[tuple[float, float]] = []

    def where() -> tuple[ObjectPose, tuple[float, float]]:
        clean_world.settle(0.02)  # a frame's compute
        heights.append((clean_world.time, robot.state().z))
        return ObjectPose(0.0, 0.0, 0.0), (0.0, 0.0)

    track_down(robot, where, GRASP_Z, contact)
    t, z = np.array(heights).T
    sink = -np.diff(z) / np.diff(t)
    below = z[1:] < contact - 0.005
    assert sink[below].max() < profile.contact_speed + 0.02  # gentle where it may touch
    fast = profile.contact_height is not None
    assert (sink[~below].max() > 3 * profile.contact_speed) == fast  # pendant: gentle throughout
