"""Depth-based phantom rejection against MuJoCo's depth render of real scenes."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from decograsp.cameras.model import PinholeCamera
from decograsp.cameras.sim import SimCamera
from decograsp.errors import PerceptionError
from decograsp.objects.catalog import CATALOG
from decograsp.perception.depth import MIN_HEIGHT, DepthFilter, mask_height, mask_heights
from decograsp.perception.detect import OracleDetector
from decograsp.sim.world import Placement, SimWorld
from decograsp.types import Frame

# Low, curved, round and tall objects; none where the arm at home hides the table.
OBJECTS = {
    "remote_control": (-0.25, 0.2),  # the catalog's lowest (2.35 cm)
    "screwdriver": (0.0, 0.22),
    "round_can": (0.22, 0.2),  # the tallest
    "yogurt_cup": (-0.25, 0.0),
    "banana": (0.0, 0.02),
    "orange": (0.22, 0.0),
    "soap_bar": (0.22, -0.12),
}
EMPTY_SPOT = (-0.1, -0.12)  # bare table, nothing within 10 cm
PHANTOM = "phantom"


@dataclasses.dataclass(frozen=True)
class Scene:
    frame: Frame
    model: PinholeCamera
    tops: dict[str, float]  # instance -> height of its top above the table (ground truth)
    class_of: dict[str, str]


@pytest.fixture(scope="module")
def scene(world: SimWorld) -> Scene:
    world.reset()
    world.place([Placement(n, x, y, 0.4) for n, (x, y) in OBJECTS.items()])  # dropped
    world.settle(1.0)
    cam = SimCamera(world, depth=True)
    frame = cam.read()
    model = cam.model
    cam.close()
    tops = {n: world.object_state(n).z + CATALOG[world.class_of(n)].bounds()[2] for n in OBJECTS}
    return Scene(frame, model, tops, {n: world.class_of(n) for n in world.object_names})


def disc(model: PinholeCamera, x: float, y: float, radius_px: float = 30.0) -> np.ndarray:
    """A round mask on the image of table point (x, y)."""
    u, v = model.project([[x, y, 0.0]])[0]
    k = model.intrinsics
    vv, uu = np.mgrid[0 : k.height, 0 : k.width]
    return (uu - u) ** 2 + (vv - v) ** 2 <= radius_px**2


def with_phantom(scene: Scene, depth: np.ndarray | None) -> tuple[Frame, OracleDetector]:
    """The scene's frame plus a ground-truth 'yogurt cup' painted on the bare table."""
    f = scene.frame
    ids = f.instance_ids.copy()
    ids[disc(scene.model, *EMPTY_SPOT)] = len(f.instance_names)
    frame = dataclasses.replace(
        f, instance_ids=ids, instance_names=(*f.instance_names, PHANTOM), depth=depth
    )
    classes = {**scene.class_of, PHANTOM: "yogurt_cup"}
    return frame, OracleDetector(classes.__getitem__, scene.model, DepthFilter(scene.model))


def instance_mask(scene: Scene, name: str) -> np.ndarray:
    return scene.frame.instance_ids == scene.frame.instance_names.index(name)


def test_sim_depth_is_planar_metres_aligned_to_the_image(scene: Scene, world: SimWorld) -> None:
    """Bare-table pixels, corners included, back-project onto z = 0 (not ray lengths)."""
    d = scene.frame.depth
    assert d is not None and d.dtype == np.float32 and d.shape == scene.frame.rgb.shape[:2]
    table = scene.frame.instance_ids < 0
    k = scene.model.intrinsics
    corners = np.zeros_like(table)
    corners[:40, -40:] = corners[-40:, -40:] = True  # right corners: table, no arm
    heights = mask_heights(table & corners, d, scene.model)
    assert len(heights) > 2000 and np.abs(heights).max() < 5e-4
    # A ray-length depth would put those corners this far below the table:
    off_axis = math.hypot(k.width / 2, k.height / 2) / k.fx
    assert scene.model.T_table_camera[2, 3] * (math.hypot(1, off_axis) - 1) > 0.1
    assert SimCamera(world).read().depth is None  # off by default


@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_real_objects_measure_their_catalog_height(scene: Scene, name: str) -> None:
    mask = instance_mask(scene, name)
    heights = mask_heights(mask, scene.frame.depth, scene.model)
    top = scene.tops[name]
    assert heights.max() == pytest.approx(top, abs=1e-3)
    robust = mask_height(mask, scene.frame.depth, scene.model)
    assert robust is not None and top - 3e-3 < robust <= top + 1e-3  # curved tops: a bit less
    assert robust > 2 * MIN_HEIGHT


def test_a_phantom_on_bare_table_is_rejected_and_real_objects_kept(scene: Scene) -> None:
    frame, detector = with_phantom(scene, scene.frame.depth)
    without = OracleDetector(detector.class_of, scene.model).detect(frame)
    assert len(without) == len(OBJECTS) + 1  # the phantom gets a pose like any object
    kept = detector.detect(frame)
    assert len(kept) == len(OBJECTS)
    far = [d for d in without if math.dist((d.pose.x, d.pose.y), EMPTY_SPOT) > 0.02]
    assert far == kept  # exactly the phantom is gone, the rest untouched and in order
    assert sorted(d.class_name for d in kept) == sorted(scene.class_of[n] for n in OBJECTS)


def test_frames_without_depth_are_detected_as_before(scene: Scene) -> None:
    frame, detector = with_phantom(scene, None)
    plain = OracleDetector(detector.class_of, scene.model).detect(frame)
    assert detector.detect(frame) == plain and len(plain) == len(OBJECTS) + 1


def test_holes_are_ignored_and_no_depth_is_no_verdict(scene: Scene) -> None:
    rng = np.random.default_rng(0)
    depth = scene.frame.depth.copy()
    phantom = disc(scene.model, *EMPTY_SPOT)
    holes = rng.random(depth.shape)
    depth[holes < 0.25] = 0.0  # a RealSense's holes
    depth[(holes >= 0.25) & (holes < 0.5)] = np.nan
    for name in OBJECTS:  # half the pixels gone: still the same height
        mask = instance_mask(scene, name)
        h = mask_height(mask, depth, scene.model)
        assert h == pytest.approx(mask_height(mask, scene.frame.depth, scene.model), abs=2e-3)
    assert mask_height(phantom, depth, scene.model) == pytest.approx(0.0, abs=5e-4)
    frame, detector = with_phantom(scene, depth)
    assert len(detector.detect(frame)) == len(OBJECTS)  # still rejected through holes

    depth[phantom] = 0.0  # a black or shiny patch: no depth at all
    depth[phantom & (rng.random(depth.shape) < 0.5)] = np.nan
    depth[np.nonzero(phantom)[0][:5], np.nonzero(phantom)[1][:5]] = 1.0  # a few stray pixels
    assert mask_height(phantom, depth, scene.model) is None
    frame, detector = with_phantom(scene, depth)
    assert len(detector.detect(frame)) == len(OBJECTS) + 1  # kept: no evidence


def test_coarse_masks_read_the_depth_at_their_pixel_centres(scene: Scene) -> None:
    """A mask at the segmenter's working resolution measures what the full mask does."""
    for name in ("remote_control", "round_can"):
        full = instance_mask(scene, name)
        coarse = full[1::2, 1::2]  # the pixel whose centre lands on (i + 0.5) * 2 - 0.5
        h_full = mask_height(full, scene.frame.depth, scene.model)
        h_coarse = mask_height(coarse, scene.frame.depth, scene.model, scale=(2.0, 2.0))
        assert h_coarse == pytest.approx(h_full, abs=1e-3)
    coarse_phantom = disc(scene.model, *EMPTY_SPOT)[1::2, 1::2]
    assert mask_height(coarse_phantom, scene.frame.depth, scene.model, scale=(2.0, 2.0)) < 1e-3


def test_a_mask_that_spills_onto_the_table_keeps_its_object(scene: Scene) -> None:
    """The robust height is not the median: a low object's loose mask is still an object."""
    mask = instance_mask(scene, "remote_control")
    loose = mask.copy()
    vs, us = np.nonzero(mask)
    loose[max(vs.min() - 25, 0) : vs.max() + 25, max(us.min() - 25, 0) : us.max() + 25] = True
    assert loose.sum() > 2 * mask.sum()
    assert np.median(mask_heights(loose, scene.frame.depth, scene.model)) < MIN_HEIGHT
    assert mask_height(loose, scene.frame.depth, scene.model) > 2 * MIN_HEIGHT


def test_depth_of_another_size_is_refused(scene: Scene) -> None:
    with pytest.raises(PerceptionError, match="depth image"):
        mask_heights(instance_mask(scene, "orange"), scene.frame.depth[:-1], scene.model)
