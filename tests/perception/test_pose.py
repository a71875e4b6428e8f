import math

import numpy as np
import pytest

from decograsp.cameras.sim import SimCamera
from decograsp.geometry import wrap_half_turn
from decograsp.perception.calibration import mid_height, table_pose
from decograsp.perception.pose import MIN_PIXELS, pca_pose
from decograsp.sim.world import Placement, SimWorld


def raster(
    shape: str, u0: float, v0: float, theta: float, a: float, b: float, size: int = 240
) -> np.ndarray:
    """A rectangle or ellipse with half axes (a, b), main axis at theta (ccw on screen)."""
    vv, uu = np.mgrid[0:size, 0:size].astype(float)
    du, dv = uu - u0, -(vv - v0)  # y-up
    x = du * math.cos(theta) + dv * math.sin(theta)
    y = -du * math.sin(theta) + dv * math.cos(theta)
    if shape == "rect":
        return (np.abs(x) <= a) & (np.abs(y) <= b)
    return (x / a) ** 2 + (y / b) ** 2 <= 1.0


@pytest.mark.parametrize("shape", ["rect", "ellipse"])
def test_pca_recovers_centre_and_angle_of_elongated_shapes(shape: str) -> None:
    rng = np.random.default_rng(0)
    for _ in range(40):
        u0, v0 = rng.uniform(70, 170, 2)
        theta = rng.uniform(-math.pi, math.pi)
        b = rng.uniform(6, 20)
        a = b * rng.uniform(1.6, 4.0)
        pose = pca_pose(raster(shape, u0, v0, theta, a, b))
        assert pose is not None and not pose.ambiguous
        assert math.hypot(pose.u - u0, pose.v - v0) < 1.0
        assert math.degrees(abs(wrap_half_turn(pose.theta - theta))) < 1.0
        assert -math.pi / 2 <= pose.theta < math.pi / 2


def test_discs_and_squares_are_flagged_ambiguous_with_a_defined_fallback() -> None:
    disc = pca_pose(raster("ellipse", 120, 120, 0.0, 30, 30))
    assert disc is not None and disc.ambiguous and math.isfinite(disc.theta)
    for theta in (0.0, 0.3, -0.7):
        square = pca_pose(raster("rect", 120.2, 119.6, theta, 25, 25))
        assert square is not None and square.ambiguous
        # Fallback: aligned with the square's faces (modulo a quarter turn).
        err = (square.theta - theta) % (math.pi / 2)
        assert min(err, math.pi / 2 - err) < math.radians(3)


def test_degenerate_masks_give_no_pose_or_flags_never_nan() -> None:
    empty = np.zeros((50, 50), bool)
    assert pca_pose(empty) is None
    one = empty.copy()
    one[10, 10] = True
    assert pca_pose(one) is None
    few = empty.copy()
    few[5, 5 : 5 + MIN_PIXELS - 1] = True
    assert pca_pose(few) is None
    line = empty.copy()
    line[20, 3:45] = True
    pose = pca_pose(line)
    assert pose is not None and pose.thin and pose.theta == pytest.approx(0.0, abs=1e-9)
    border = empty.copy()
    border[0:10, 20:40] = True
    pose = pca_pose(border)
    assert pose is not None and pose.on_border
    for p in (pca_pose(line), pose):
        assert all(math.isfinite(v) for v in (p.u, p.v, p.theta, *p.eigenvalues))


def test_paper_projection_construction_gives_the_same_angle() -> None:
    """The paper's M = Res a1 a1^T + c lies on one line with the eigenvector's angle."""
    mask = raster("ellipse", 100, 110, 0.6, 50, 15)
    vs, us = np.nonzero(mask)
    pts = np.stack([us, -vs], 1).astype(float)
    c = pts.mean(0)
    res = pts - c
    _, vecs = np.linalg.eigh(res.T @ res / len(pts))
    a1 = vecs[:, 1]
    M = res @ np.outer(a1, a1) + c
    p, q = M[np.argmin(M[:, 0])], M[np.argmax(M[:, 0])]
    paper_theta = wrap_half_turn(math.atan2(q[1] - p[1], q[0] - p[0]))
    assert pca_pose(mask).theta == pytest.approx(paper_theta, abs=1e-9)


def test_table_pose_from_the_rendered_mask_matches_ground_truth(clean_world: SimWorld) -> None:
    """Calibration round trip on real renders: mask -> PCA -> table pose vs simulator."""
    cam = SimCamera(clean_world)
    k = clean_world.object_names.index("corn")
    for x, y, yaw in [(0.0, 0.0, 0.3), (0.2, 0.15, -1.0), (-0.18, -0.2, 1.2)]:
        clean_world.reset()
        clean_world.place([Placement("corn", x, y, yaw)])
        clean_world.settle(0.3)
        frame = cam.read()
        pose = pca_pose(frame.instance_ids == k)
        est = table_pose(pose, cam.model, mid_height("corn"))
        truth = clean_world.object_state("corn").pose
        assert math.hypot(est.x - truth.x, est.y - truth.y) < 0.003
        assert math.degrees(abs(wrap_half_turn(est.theta - truth.theta))) < 2.0
    cam.close()


@pytest.mark.parametrize("scale", [(1.875, 1.875), (2.0, 1.5)])
def test_pca_on_a_low_resolution_mask_gives_the_pose_in_image_pixels(
    scale: tuple[float, float],
) -> None:
    # The loop keeps masks at the segmenter's working resolution (600 px frames, 320 px
    # masks): sample the shape at the low-resolution pixel centres, as the resize does.
    sx, sy = scale
    rows, cols = np.mgrid[0:160, 0:160].astype(float)
    uu, vv = (cols + 0.5) * sx - 0.5, (rows + 0.5) * sy - 0.5
    rng = np.random.default_rng(1)
    for _ in range(40):
        u0, v0 = rng.uniform(100, 140, 2)  # the shape stays inside the 240 px high image
        theta = rng.uniform(-math.pi, math.pi)
        b = rng.uniform(8, 15)
        a = b * rng.uniform(1.6, 4.0)
        du, dv = uu - u0, -(vv - v0)
        x = du * math.cos(theta) + dv * math.sin(theta)
        y = -du * math.sin(theta) + dv * math.cos(theta)
        mask = (x / a) ** 2 + (y / b) ** 2 <= 1.0
        pose = pca_pose(mask, scale)
        assert pose is not None and not pose.ambiguous
        assert math.hypot(pose.u - u0, pose.v - v0) < 1.0
        assert math.degrees(abs(wrap_half_turn(pose.theta - theta))) < 1.0
        assert pose.n_pixels == pytest.approx(math.pi * a * b, rel=0.05)
