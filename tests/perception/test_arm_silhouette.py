"""The arm's kinematic twin renders exactly the pixels where the simulated cell shows the arm."""

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from decograsp.cameras.model import PinholeCamera
from decograsp.cameras.sim import SimCamera
from decograsp.errors import ConfigError
from decograsp.perception.arm_silhouette import ArmSilhouette
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim.world import SimWorld
from decograsp.types import ObjectPose


def _arm_pixels(world: SimWorld, camera: SimCamera) -> np.ndarray:
    """The world's own segmentation render, restricted to the arm's geoms."""
    m = world.model
    on_arm = m.body_rootid[m.geom_bodyid] == m.body("base_link").id
    renderer = mujoco.Renderer(m, camera.height, camera.width)
    renderer.enable_segmentation_rendering()
    renderer.update_scene(world.data, camera.camera)
    seg = renderer.render()
    renderer.close()
    geom = (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)) & (seg[..., 0] >= 0)
    out = np.zeros(seg.shape[:2], dtype=bool)
    out[geom] = on_arm[seg[..., 0][geom]]
    return out


def test_the_twin_matches_the_arm_the_camera_sees(clean_world: SimWorld) -> None:
    robot = SimUR5(clean_world)
    with SimCamera(clean_world) as camera:
        twin = ArmSilhouette(camera.model)
        looks = {
            "home": robot.home,
            "hover": lambda: robot.move_to_hover(ObjectPose(0.1, 0.05, 0.3)),
            "hover, other side": lambda: robot.move_to_hover(ObjectPose(-0.2, 0.15, -1.0)),
        }
        for look, move in looks.items():
            move()
            truth = _arm_pixels(clean_world, camera)
            mine = twin.mask(clean_world.arm_joints(), clean_world.gripper_width())
            assert truth.sum() > 1000, look
            iou = (truth & mine).sum() / (truth | mine).sum()
            assert iou > 0.999, (look, iou)
        robot.clear_view()
        assert not twin.mask(clean_world.arm_joints(), clean_world.gripper_width()).any()
        twin.close()


def test_the_principal_point_moves_the_silhouette_by_as_many_pixels(clean_world: SimWorld) -> None:
    SimUR5(clean_world).move_to_hover(ObjectPose(0.1, 0.05, 0.3))
    with SimCamera(clean_world) as camera:
        k = camera.model.intrinsics
        shifted = PinholeCamera(replace(k, cx=k.cx + 20, cy=k.cy - 10), camera.model.T_table_camera)
        q, width = clean_world.arm_joints(), clean_world.gripper_width()
        centred = ArmSilhouette(camera.model).mask(q, width)
        moved = ArmSilhouette(shifted).mask(q, width)
    expected = np.zeros_like(centred)
    expected[:-10, 20:] = centred[10:, :-20]  # 20 px right, 10 px up
    wrong_way = np.zeros_like(centred)
    wrong_way[10:, :-20] = centred[:-10, 20:]
    inner = (slice(30, -30), slice(30, -30))

    def iou(a: np.ndarray, b: np.ndarray) -> float:
        return float((a[inner] & b[inner]).sum() / (a[inner] | b[inner]).sum())

    assert iou(moved, expected) > 0.995  # the rest is the rasteriser's edge pixels
    assert iou(moved, wrong_way) < 0.9


def test_a_bad_arm_state_is_refused(clean_world: SimWorld) -> None:
    with SimCamera(clean_world) as camera:
        twin = ArmSilhouette(camera.model)
    for q, width in ((np.zeros(5), 0.1), (np.full(6, np.nan), 0.1), (np.zeros(6), float("inf"))):
        with pytest.raises(ConfigError, match="6 finite joint angles"):
            twin.mask(q, width)
