import numpy as np
import pytest

from decograsp.cameras.sim import SimCamera
from decograsp.errors import ConfigError
from decograsp.sim.world import Placement, SimWorld


def test_world_pixel_world_round_trip(world: SimWorld) -> None:
    model = SimCamera(world).model
    xs = np.linspace(-0.3, 0.3, 25)
    pts = np.array([[x, y, z] for x in xs for y in xs for z in (0.0, 0.05)])
    uv = model.project(pts)
    for z in (0.0, 0.05):
        sel = pts[:, 2] == z
        back = model.pixel_to_table(uv[sel], z=z)
        assert np.abs(back - pts[sel, :2]).max() < 1e-3
        again = model.project(np.column_stack([back, np.full(len(back), z)]))
        assert np.abs(again - uv[sel]).max() < 0.5


def test_image_axes_follow_the_table_frame(world: SimWorld) -> None:
    """u grows with table x, v shrinks with table y; principal point at the centre."""
    model = SimCamera(world).model
    uv = model.project([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]])
    assert uv[0] == pytest.approx([299.5, 299.5])
    assert uv[1, 0] > uv[0, 0] and uv[1, 1] == pytest.approx(uv[0, 1])
    assert uv[2, 1] < uv[0, 1] and uv[2, 0] == pytest.approx(uv[0, 0])


def test_projection_matches_the_segmentation_render(clean_world: SimWorld) -> None:
    """A sphere's silhouette centroid sits where the model projects its centre."""
    cam = SimCamera(clean_world, width=320, height=320)
    k = clean_world.object_names.index("orange")
    radius = 0.034
    for x, y in [(0.0, 0.1), (0.2, 0.2), (-0.22, -0.05), (0.1, -0.2)]:
        clean_world.reset()
        clean_world.place([Placement("orange", x, y, 0.0)])
        frame = cam.read()
        vs, us = np.nonzero(frame.instance_ids == k)
        s = clean_world.object_state("orange")
        expected = cam.model.project([[s.pose.x, s.pose.y, s.z + radius]])[0]
        assert abs(us.mean() - expected[0]) < 1.0
        assert abs(vs.mean() - expected[1]) < 1.0
    cam.close()


def test_rays_that_miss_the_table_are_refused(world: SimWorld) -> None:
    model = SimCamera(world).model
    with pytest.raises(ConfigError):
        model.pixel_to_table([[300.0, 300.0]], z=2.0)
    with pytest.raises(ConfigError):
        model.project([[0.0, 0.0, 1.5]])


def test_a_sim_camera_with_depth_noise_degrades_each_frame_as_seeded(clean_world) -> None:
    from decograsp.cameras.depth_noise import D435

    clean_world.place([Placement("apple", 0.0, 0.0, 0.0)])
    clean_world.settle(0.3)
    with SimCamera(clean_world, depth=True) as exact:
        truth = exact.read().depth
    frames = []
    for _ in range(2):
        with SimCamera(clean_world, depth=True, depth_noise=D435, noise_seed=[7, 1]) as cam:
            frames.append((cam.read().depth, cam.read().depth))
    (a1, a2), (b1, b2) = frames
    assert np.array_equal(a1, b1) and np.array_equal(a2, b2)  # the same seed, the same noise
    assert not np.array_equal(a1, a2)  # a new draw every frame
    valid = a1 > 0
    assert 0.005 < 1 - valid.mean() < 0.1  # holes: edges and 1 % scattered
    err = (a1 - truth)[valid]
    assert 0.002 < err.std() < 0.006 and abs(np.median(err)) < 0.002  # ~3.8 mm at 1 m
