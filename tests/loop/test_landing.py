"""The grasp planner (landing.py) on depth images of boxes seen by the cell's camera."""

import math

import numpy as np
import pytest

from decograsp.cameras.model import PinholeCamera
from decograsp.loop.landing import (
    ABOVE_MIDDLE,
    CLEARANCE,
    CONTACT_MARGIN,
    OPENING_MARGIN,
    VARIANTS,
    LandingPlanner,
)
from decograsp.robots.base import GRASP_Z, JawGeometry
from decograsp.types import CameraIntrinsics, Detection, ObjectPose

F = 300 / math.tan(math.radians(18))  # the simulated camera: 600 px, fovy 36 deg, 1 m up
CAMERA = PinholeCamera(
    CameraIntrinsics(600, 600, F, F, 299.5, 299.5),
    np.array([[1.0, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 1.0], [0, 0, 0, 1]]),
)
Box = tuple[float, float, float, float, float, float]  # x, y, half x, half y, yaw, top


def _tops(boxes: list[Box]) -> tuple[np.ndarray, list[np.ndarray]]:
    """Heights seen in every pixel (the boxes' top faces) and each box's visible pixels."""
    u, v = np.meshgrid(np.arange(600), np.arange(600))
    uv = np.stack([u.ravel(), v.ravel()], axis=1)
    height = np.zeros(len(uv))
    owner = np.full(len(uv), -1)
    for i, (x, y, hx, hy, yaw, top) in enumerate(boxes):
        rel = CAMERA.pixel_to_table(uv, top) - (x, y)
        c, s = math.cos(yaw), math.sin(yaw)
        inside = (np.abs(rel @ (c, s)) <= hx) & (np.abs(rel @ (-s, c)) <= hy) & (top > height)
        height[inside], owner[inside] = top, i
    masks = [(owner == i).reshape(600, 600) for i in range(len(boxes))]
    return height.reshape(600, 600), masks


def scene(boxes: list[Box]) -> tuple[np.ndarray, list[Detection]]:
    """Planar depth (metres along the axis) of ``boxes`` on the table, and a detection each."""
    height, masks = _tops(boxes)
    detections = [
        Detection("box", 0.99, ObjectPose(x, y, yaw), 1.0, False, int(m.sum()), False, m)
        for (x, y, _, _, yaw, _), m in zip(boxes, masks, strict=True)
    ]
    return (1.0 - height).astype(np.float32), detections


CARROT = (0.0, 0.0, 0.06, 0.0125, 0.0, 0.025)  # 12 x 2.5 cm, 2.5 cm high, along x


def test_on_the_table_a_low_object_is_gripped_at_the_papers_height() -> None:
    depth, (carrot,) = scene([CARROT])
    plan = LandingPlanner(CAMERA).plan(carrot.pose, carrot, depth)
    assert plan.free and plan.variant == 0
    assert plan.top == pytest.approx(0.025, abs=1e-3) and plan.floor == pytest.approx(0.0)
    assert plan.z == pytest.approx(GRASP_Z)
    assert (plan.pose.x, plan.pose.y, plan.pose.theta) == (0.0, 0.0, 0.0)


def test_the_grasp_height_follows_an_object_raised_on_a_block() -> None:
    block = (0.0, 0.0, 0.15, 0.15, 0.0, 0.030)  # both fingers land on it
    raised = (*CARROT[:5], 0.030 + 0.025)
    depth, (_, carrot) = scene([block, raised])
    plan = LandingPlanner(CAMERA).plan(carrot.pose, carrot, depth)
    jaws = JawGeometry()
    assert plan.free and plan.floor == pytest.approx(0.030, abs=1e-3)
    assert plan.base == pytest.approx(0.030, abs=1e-3)  # it lies on the block
    # The pads clear the block and grip the carrot's side, not the table's 2 cm.
    assert plan.z - jaws.pad_half_height == pytest.approx(0.030 + CLEARANCE, abs=1e-3)
    assert plan.z - jaws.pad_half_height < plan.top
    # The descent turns gentle before a pad could reach the carrot's top.
    assert plan.contact == pytest.approx(plan.top + jaws.pad_half_height + CONTACT_MARGIN)
    # The paper's rule (height=False) would put the pads into the block: not free.
    assert not LandingPlanner(CAMERA, height=False).plan(carrot.pose, carrot, depth).free


def test_a_tall_object_is_gripped_near_its_middle_with_the_body_clear_of_its_top() -> None:
    can = (0.0, 0.0, 0.033, 0.033, 0.0, 0.10)  # the catalog's tallest (round_can)
    depth, (target,) = scene([can])
    plan = LandingPlanner(CAMERA).plan(target.pose, target, depth)
    jaws = JawGeometry()
    assert plan.free and plan.z == pytest.approx(0.05, abs=1e-3)  # at half its height
    assert plan.z + jaws.body_height >= 0.10 + CLEARANCE  # the body stays above its top
    # A 16 cm tower's middle is more than the body's 7 cm below its top: no free landing.
    tower = (0.0, 0.0, 0.033, 0.033, 0.0, 0.16)
    depth, (target,) = scene([tower])
    assert not LandingPlanner(CAMERA).plan(target.pose, target, depth).free


def test_the_jaws_open_only_as_wide_as_the_target_needs() -> None:
    depth, (carrot,) = scene([CARROT])
    plan = LandingPlanner(CAMERA).plan(carrot.pose, carrot, depth)
    assert plan.opening == pytest.approx(2 * (0.0125 + OPENING_MARGIN), abs=0.002)
    # A neighbour where the fully open fingers would land (y 55..69 mm) is no obstacle.
    neighbour = (-0.016, 0.064, 0.008, 0.008, 0.0, 0.06)
    depth, (carrot, _) = scene([CARROT, neighbour])
    plan = LandingPlanner(CAMERA).plan(carrot.pose, carrot, depth)
    assert plan.free and plan.variant == 0
    # The paper's jaws (no landing check) open fully; so do they on a wide target.
    assert LandingPlanner(CAMERA, landing=False).plan(carrot.pose, carrot, depth).opening is None
    wide = (0.0, 0.0, 0.02, 0.05, 0.0, 0.03)  # 10 cm across the jaws
    depth, (target,) = scene([wide])
    assert LandingPlanner(CAMERA).plan(target.pose, target, depth).opening == JawGeometry().opening


def test_a_yaw_whose_finger_lands_on_a_neighbour_is_refused_and_the_free_one_found() -> None:
    # Closing along y: the +y finger spans y 20..43 mm, x -15..15 mm (margins included).
    neighbour = (-0.016, 0.034, 0.008, 0.008, 0.0, 0.06)
    depth, (carrot, _) = scene([CARROT, neighbour])
    planner = LandingPlanner(CAMERA)
    blocked, _ = planner._check(planner._scene(carrot.pose, carrot, depth), carrot.pose, 0)
    assert blocked is not None and not blocked.free and blocked.floor > 0.05
    plan = planner.plan(carrot.pose, carrot, depth)
    assert plan.free and VARIANTS[plan.variant].shift == pytest.approx(0.01)
    assert plan.pose.x == pytest.approx(0.01) and plan.z == pytest.approx(GRASP_Z)
    assert planner.is_free(carrot, depth)
    # Without the check the aimed grasp is taken as it is.
    unchecked = LandingPlanner(CAMERA, landing=False).plan(carrot.pose, carrot, depth)
    assert unchecked.variant == 0


def test_a_target_boxed_in_everywhere_is_not_free() -> None:
    walls = [(0.0, 0.035, 0.09, 0.01, 0.0, 0.08), (0.0, -0.035, 0.09, 0.01, 0.0, 0.08)]
    depth, (carrot, *_) = scene([CARROT, *walls])
    planner = LandingPlanner(CAMERA)
    plan = planner.plan(carrot.pose, carrot, depth)
    assert not plan.free and not planner.is_free(carrot, depth)
    # Taken anyway (nothing else left), it is grasped where it grips: near its middle.
    assert plan.z == pytest.approx(0.025 / 2 + ABOVE_MIDDLE, abs=1e-3) and plan.base == 0.0


def test_tried_variants_are_skipped_and_the_robot_above_the_scene_is_no_obstacle() -> None:
    arm = (0.0, 0.03, 0.05, 0.015, 0.0, 0.40)  # the gripper at home, over a finger
    depth, (carrot, _) = scene([CARROT, arm])
    planner = LandingPlanner(CAMERA)
    assert planner.plan(carrot.pose, carrot, depth).variant == 0
    retry = planner.plan(carrot.pose, carrot, depth, tried={0})
    assert retry.variant == 1 and retry.free
    assert retry.pose.theta == pytest.approx(VARIANTS[1].dyaw)


def test_without_depth_the_aimed_grasp_at_the_papers_height() -> None:
    _, (carrot,) = scene([CARROT])
    plan = LandingPlanner(CAMERA).plan(carrot.pose, carrot, None)
    assert (plan.variant, plan.z, plan.free, plan.top, plan.contact) == (
        0,
        GRASP_Z,
        True,
        None,
        None,
    )
    # A retry still changes the grasp, but never goes below the paper's height.
    retry = LandingPlanner(CAMERA).plan(carrot.pose, carrot, None, tried={0, 1, 2})
    assert VARIANTS[retry.variant].dz >= 0 and retry.variant not in {0, 1, 2}


def test_the_default_jaws_are_the_simulated_gripper() -> None:
    from decograsp.sim import gripper

    jaws = JawGeometry()
    assert jaws.opening == gripper.STROKE and jaws.pad_half_height == gripper.PAD_HALF_HEIGHT


def test_with_a_realsense_noise_the_plans_hold_within_a_few_millimetres() -> None:
    from decograsp.cameras.depth_noise import D435

    block = (0.0, 0.0, 0.15, 0.15, 0.0, 0.030)
    raised = (*CARROT[:5], 0.030 + 0.025)
    for boxes, z_exact in (([CARROT], GRASP_Z), ([block, raised], 0.030 + 0.015 + CLEARANCE)):
        depth, detections = scene(boxes)
        target = detections[-1]
        for seed in range(5):
            noisy = D435.apply(depth, np.random.default_rng(seed))
            plan = LandingPlanner(CAMERA).plan(target.pose, target, noisy)
            assert plan.free and plan.variant == 0
            assert z_exact - 1e-9 <= plan.z <= z_exact + 0.008


def test_a_round_object_beside_a_neighbour_is_not_gripped_above_its_middle() -> None:
    """A finger over a 4 cm neighbour would lift the pads above a 6 cm potato's widest part."""
    potato = (0.0, 0.0, 0.04, 0.03, 0.0, 0.06)
    neighbour = (0.0, 0.075, 0.05, 0.03, 0.0, 0.04)  # under the +y finger, every variant
    depth, (target, _) = scene([potato, neighbour])
    plan = LandingPlanner(CAMERA).plan(target.pose, target, depth)
    assert plan.base == pytest.approx(0.0) and plan.floor == pytest.approx(0.04, abs=1e-3)
    assert not plan.free
    assert plan.z == pytest.approx(0.03 + ABOVE_MIDDLE, abs=1e-3)  # as high as still holds
