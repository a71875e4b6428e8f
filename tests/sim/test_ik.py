import math

import mujoco
import numpy as np
import pytest

from decograsp.errors import UnreachableError
from decograsp.geometry import tool_yaw, wrap_half_turn
from decograsp.robots.base import GRASP_Z
from decograsp.robots.safety import CartesianTarget
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim.scene import CAMERA_NAME
from decograsp.sim.ur5 import DH_A, DH_ALPHA, DH_D
from decograsp.sim.world import HOME_Q, VIEW_Q, SimWorld


def dh_flange(q: np.ndarray) -> np.ndarray:
    """Textbook DH forward kinematics of the UR5, independent of the MuJoCo model."""
    T = np.eye(4)
    for th, d, a, al in zip(q, DH_D, DH_A, DH_ALPHA, strict=True):
        ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
        T = T @ np.array(
            [
                [ct, -st * ca, st * sa, a * ct],
                [st, ct * ca, -ct * sa, a * st],
                [0, sa, ca, d],
                [0, 0, 0, 1],
            ]
        )
    return T


def test_mujoco_arm_matches_published_dh_model(world: SimWorld) -> None:
    rng = np.random.default_rng(7)
    m = world.model
    d = mujoco.MjData(m)
    base = world.model.body("base_link").id
    flange = world.model.body("flange").id
    for _ in range(20):
        q = rng.uniform(-math.pi, math.pi, 6)
        d.qpos[world.arm_qpos] = q
        mujoco.mj_kinematics(m, d)
        T_wb = np.eye(4)
        T_wb[:3, :3] = d.xmat[base].reshape(3, 3)
        T_wb[:3, 3] = d.xpos[base]
        T = T_wb @ dh_flange(q)
        np.testing.assert_allclose(d.xpos[flange], T[:3, 3], atol=1e-9)
        np.testing.assert_allclose(d.xmat[flange].reshape(3, 3), T[:3, :3], atol=1e-9)


def test_ik_reaches_100_random_reachable_targets(robot: SimUR5) -> None:
    rng = np.random.default_rng(2024)
    lim = robot.limits
    pos_errs, yaw_errs = [], []
    for _ in range(100):
        target = CartesianTarget(
            float(rng.uniform(*lim.workspace_x)),
            float(rng.uniform(*lim.workspace_y)),
            float(rng.uniform(GRASP_Z, 0.30)),
            float(rng.uniform(-math.pi / 2, math.pi / 2)),
        )
        q = robot.solve(target, HOME_Q)
        assert np.all(q >= robot.ik.lower) and np.all(q <= robot.ik.upper)
        pos, _ = robot.ik.site_pose(q)
        rot = robot.ik.data.site_xmat[robot.ik.site_id].reshape(3, 3)
        pos_errs.append(np.linalg.norm(pos - [target.x, target.y, target.z]))
        yaw_errs.append(abs(wrap_half_turn(tool_yaw(rot) - target.yaw)))
        # Pointing straight down: the tool z axis is the world -z axis.
        assert rot[2, 2] == pytest.approx(-1.0, abs=1e-5)
    assert max(pos_errs) < 0.002
    assert math.degrees(max(yaw_errs)) < 1.0


def test_unreachable_targets_are_reported(robot: SimUR5) -> None:
    for target in (CartesianTarget(0.0, 0.95, 0.1, 0.0), CartesianTarget(0.0, 0.0, 1.2, 0.0)):
        with pytest.raises(UnreachableError, match="out of reach"):
            robot.solve(target)


def test_home_configuration_is_the_documented_pose(clean_world: SimWorld) -> None:
    pos = clean_world.tcp_position()
    np.testing.assert_allclose(pos, [0.0, -0.22, 0.30], atol=1e-3)


def test_the_clear_view_configuration_leaves_the_camera_a_clear_table(world: SimWorld) -> None:
    m = world.model
    base = m.body("base_link").id

    def on_arm(body: int) -> bool:
        while body not in (0, base):
            body = int(m.body_parentid[body])
        return body == base

    arm_geom = np.array([on_arm(int(m.geom_bodyid[g])) for g in range(m.ngeom)])
    renderer = mujoco.Renderer(m, 200, 200)
    renderer.enable_segmentation_rendering()

    def arm_pixels(q: np.ndarray) -> int:
        world.reset(q)
        renderer.update_scene(world.data, camera=CAMERA_NAME)
        ids, kinds = np.moveaxis(renderer.render(), -1, 0)
        geom = (kinds == int(mujoco.mjtObj.mjOBJ_GEOM)) & (ids >= 0)
        return int(arm_geom[ids[geom]].sum())

    try:
        # At home the gripper covers part of the table (around (0, -0.23)); at VIEW_Q
        # nothing of the arm is in view.
        assert arm_pixels(HOME_Q) > 100
        assert arm_pixels(VIEW_Q) == 0
        np.testing.assert_allclose(world.tcp_position(), [0.0, -0.30, 0.40], atol=1e-3)
    finally:
        renderer.close()
        world.reset()


def test_move_to_tracks_under_physics(robot: SimUR5) -> None:
    target = CartesianTarget(0.15, 0.1, 0.18, 0.7)
    report = robot.move_to(target)
    assert report.pos_error < 0.002
    assert math.degrees(report.yaw_error) < 1.0
    state = robot.state()
    assert state.tcp.x == pytest.approx(0.15, abs=2e-3)
    assert state.tcp.theta == pytest.approx(0.7, abs=math.radians(1))
