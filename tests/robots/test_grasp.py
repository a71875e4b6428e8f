import math

import numpy as np
import pytest

from decograsp.experiments.grasp_trials import aligned_grasp
from decograsp.objects.catalog import CATALOG
from decograsp.robots.base import GRASP_Z, grasp_descent
from decograsp.robots.motion import PENDANT, RATED, SpeedProfile
from decograsp.robots.safety import CartesianTarget, SafetyLimits
from decograsp.robots.sim_ur5 import CLOSED_WIDTH, SimUR5
from decograsp.sim.layouts import footprint_half_extents
from decograsp.sim.world import Placement, SimWorld
from decograsp.types import ObjectPose

YAWS_PER_CLASS = 4


@pytest.mark.slow
@pytest.mark.parametrize("profile", [PENDANT, RATED], ids=lambda p: p.name)
def test_aligned_grasps_succeed_on_every_class(world: SimWorld, profile: SpeedProfile) -> None:
    robot = SimUR5(world, profile=profile)  # rated: the RG2's own speed, a blended lift
    rng = np.random.default_rng(77)
    outcomes: dict[str, list[bool]] = {}
    for name in CATALOG:
        for yaw in rng.uniform(-math.pi, math.pi, YAWS_PER_CLASS):
            result = aligned_grasp(robot, name, float(yaw))
            ok = result.success and result.object_name == name
            if ok:
                assert result.finger_width > CLOSED_WIDTH
                assert result.lifted_height > 0.1
            outcomes.setdefault(name, []).append(ok)
    rate = np.mean([o for v in outcomes.values() for o in v])
    failed = {k: v.count(False) for k, v in outcomes.items() if not all(v)}
    assert rate >= 0.95, f"success {rate:.1%}; failures per class: {failed}"
    assert len(outcomes) >= 28


@pytest.mark.slow
def test_grasps_beside_the_object_fail(world: SimWorld) -> None:
    robot = SimUR5(world)
    for name, cls in CATALOG.items():
        _, hy = footprint_half_extents(cls)
        yaw = 0.4
        # Beside the object, across its minor axis: the open fingers clear it.
        d = hy + 0.075
        offset = (-math.sin(yaw) * d, math.cos(yaw) * d)
        result = aligned_grasp(robot, name, yaw, offset)
        assert not result.success, name
        assert result.fully_closed, name
        assert result.object_name is None


def test_closing_on_nothing_reports_fully_closed(robot: SimUR5) -> None:
    robot.move_to_hover(ObjectPose(0.1, 0.1, 0.0))
    result = robot.grasp()
    assert not result.success and result.fully_closed
    assert result.finger_width < CLOSED_WIDTH


def test_placing_outside_clears_the_object_from_the_table(robot: SimUR5) -> None:
    result = aligned_grasp(robot, "corn", 0.3)
    assert result.success
    robot.place_outside()
    assert robot.world.objects_on_table() == []
    assert robot.state().gripper_width == pytest.approx(0.110, abs=1e-3)


def test_a_grasp_aimed_at_the_object_descends_to_it_the_short_way(robot: SimUR5) -> None:
    world = robot.world
    world.place([Placement("corn", 0.05, 0.02, 0.3)])
    world.settle(0.5)
    pose = world.object_state("corn").pose
    # Hover 3 cm off, with the jaws 25 deg off; aim with the angle a half turn away.
    robot.move_to_hover(ObjectPose(pose.x + 0.03, pose.y, pose.theta + math.radians(25)))
    wrist_before = robot.current_target().yaw
    result = robot.grasp(at=ObjectPose(pose.x, pose.y, pose.theta + math.pi))
    assert result.success and result.object_name == "corn"
    here = robot.current_target()
    assert math.hypot(here.x - pose.x, here.y - pose.y) < 0.004
    assert abs(here.yaw - wrist_before) == pytest.approx(math.radians(25), abs=0.02)


def test_the_jaws_descend_at_the_opening_asked_for_and_still_grasp(robot: SimUR5) -> None:
    world = robot.world
    world.place([Placement("corn", 0.05, 0.02, 0.3)])  # 4.6 cm across
    world.settle(0.5)
    pose = world.object_state("corn").pose
    robot.move_to_hover(pose)
    widths: list[float] = []
    move_to = robot.move_to

    def recording(target, speed=None):
        widths.append(world.gripper_width())
        return move_to(target, speed)

    robot.move_to = recording  # type: ignore[method-assign]
    result = robot.grasp(at=pose, opening=0.07)
    assert result.success and result.object_name == "corn"
    assert widths[0] == pytest.approx(0.07, abs=0.002)  # during the descent


def test_aimed_descents_stay_inside_the_workspace() -> None:
    limits = SafetyLimits()
    start = CartesianTarget(0.2, 0.0, 0.18, 0.0)
    low = grasp_descent(start, ObjectPose(0.9, -0.9, 0.1), limits)
    assert (low.x, low.y, low.z) == (limits.workspace_x[1], limits.workspace_y[0], GRASP_Z)
    assert grasp_descent(start, None, limits) == CartesianTarget(0.2, 0.0, GRASP_Z, 0.0)
