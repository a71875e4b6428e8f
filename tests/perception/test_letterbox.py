"""Frames of any size and aspect reach the segmenter letterboxed, and masks come back."""

import math

import numpy as np
import pytest
import torch
from torch import nn

from builders import SHIPPED_PERCEPTION
from decograsp.cameras.model import PinholeCamera
from decograsp.cameras.sim import SimCamera
from decograsp.perception.checkpoint import load_segmenter
from decograsp.perception.letterbox import (
    CHANNEL_MEAN,
    TRAINED_FIELD_M,
    fitted_shape,
    frame_scale,
    letterbox,
    matched_scale,
)
from decograsp.perception.pose import pca_pose
from decograsp.sim.scene import CAMERA_FOVY_DEG, CAMERA_HEIGHT, SceneConfig
from decograsp.sim.world import Placement, SimWorld

MODEL = SHIPPED_PERCEPTION
SIZES = ((600, 600), (640, 480), (1280, 720))


@pytest.mark.parametrize(
    ("h", "w", "shape"),
    [
        (600, 600, (320, 320)),
        (480, 640, (240, 320)),
        (720, 1280, (180, 320)),
        (1280, 720, (320, 180)),
    ],
)
def test_the_longer_side_fills_the_input_and_the_aspect_is_kept(h, w, shape) -> None:
    assert fitted_shape(h, w, 320) == shape
    sx, sy = frame_scale(h, w, 320)
    assert sx == pytest.approx(sy, rel=0.01)  # one scale for both axes: nothing squashed


def test_a_wide_frame_is_padded_with_the_colour_the_normalisation_zeroes() -> None:
    x = torch.rand(3, 480, 640)
    out = letterbox(x, 320)
    assert out.shape == (3, 320, 320)
    scaled = nn.functional.interpolate(
        x[None], size=(240, 320), mode="bilinear", antialias=True, align_corners=False
    )[0]
    assert torch.equal(out[:, :240], scaled)
    pad = torch.tensor(CHANNEL_MEAN[:3])[:, None, None].expand(3, 80, 320)
    assert torch.equal(out[:, 240:], pad)


def test_a_wider_field_makes_a_wider_input_up_to_its_cap() -> None:
    x = torch.rand(3, 720, 1280)
    out = letterbox(x, 320, scale=0.444)
    assert out.shape == (3, 320, 568)
    assert letterbox(torch.rand(3, 100, 60), 320, scale=1.0).shape == (3, 320, 320)  # padded


def test_a_square_frame_is_plainly_resized() -> None:
    x = torch.rand(4, 600, 600)
    plain = nn.functional.interpolate(
        x[None], size=(320, 320), mode="bilinear", antialias=True, align_corners=False
    )[0]
    assert torch.equal(letterbox(x, 320), plain)


YAWS = (0.3, 1.2, 2.0, 2.8, 0.7)
SPOTS = ((-0.1, -0.08), (0.1, -0.08), (-0.1, 0.08), (0.1, 0.08), (0.0, 0.0))
OBJECTS = ("juice_box", "sponge", "corn", "glasses_case", "apple")


def _frames_of_one_scene(same_field: bool) -> list:
    """One table seen by three cameras: with ``same_field`` their longer side spans the field
    the segmenter was trained on (the 600 x 600 camera's), so that plain letterboxing gives
    objects their trained size; else they have the 600 x 600 camera's lens."""
    seg = load_segmenter(MODEL)
    world = SimWorld(SceneConfig(width=1280, height=720, roster=seg.config.classes))
    world.reset()
    world.place(
        [Placement(n, x, y, yaw) for n, (x, y), yaw in zip(OBJECTS, SPOTS, YAWS, strict=True)]
    )
    world.settle(0.3)
    frames = []
    for w, h in SIZES:
        with SimCamera(world, w, h) as cam:
            half = math.tan(math.radians(CAMERA_FOVY_DEG) / 2) * h / max(w, h)
            if same_field:
                world.model.cam_fovy[cam.cam_id] = math.degrees(2 * math.atan(half))
            frames.append((cam.read(), world, cam.model))
            world.model.cam_fovy[cam.cam_id] = CAMERA_FOVY_DEG
    return [seg, *frames]


def test_the_trained_field_is_the_simulated_cameras() -> None:
    field = 2 * CAMERA_HEIGHT * math.tan(math.radians(CAMERA_FOVY_DEG) / 2)
    assert field == pytest.approx(TRAINED_FIELD_M, abs=1e-4)
    seg = load_segmenter(MODEL)
    world = SimWorld(SceneConfig(roster=("corn",)))
    with SimCamera(world) as cam:  # the training camera: exactly the plain letterbox
        assert fitted_shape(600, 600, 320, matched_scale(cam.model, 320)) == (320, 320)
        far = cam.model.T_table_camera.copy()
        far[2, 3] = 5.0  # objects a fifth of their size: upsampled, but at most to 2 squares
        high = PinholeCamera(cam.model.intrinsics, far)
        assert fitted_shape(600, 600, 320, matched_scale(high, 320)) == (640, 640)
    assert seg.config.image_size == 320


@pytest.mark.slow
@pytest.mark.parametrize("same_field", [True, False], ids=["plain, same field", "matched"])
def test_one_scene_at_three_frame_sizes_gives_the_same_detections(same_field: bool) -> None:
    seg, *frames = _frames_of_one_scene(same_field)
    for frame, world, camera in frames:
        h, w = frame.rgb.shape[:2]
        scale = None if same_field else matched_scale(camera, seg.config.image_size)
        full = seg.predict(frame.rgb, scale=scale)
        small = seg.predict(frame.rgb, full_masks=False, scale=scale)
        ids = frame.instance_ids
        found = {}
        for k in np.unique(ids[ids >= 0]):
            truth = ids == k
            iou, j = max(
                ((truth & p.mask).sum() / (truth | p.mask).sum(), j) for j, p in enumerate(full)
            )
            found[world.class_of(frame.instance_names[k])] = (float(iou), full[j].class_name)
            # The working-resolution mask gives the full mask's pose, in frame pixels.
            a, b = pca_pose(full[j].mask), pca_pose(small[j].mask, small[j].scale)
            assert a is not None and b is not None
            assert math.hypot(a.u - b.u, a.v - b.v) < 1.0, (w, h)
        assert all(m.mask.shape == (h, w) for m in full)
        assert sorted(found) == sorted(OBJECTS), (w, h)
        for name, (iou, predicted) in found.items():
            assert iou >= 0.9 and predicted == name, (w, h, name, iou, predicted)
