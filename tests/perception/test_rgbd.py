"""The RGB-D configuration: depth written with the data, degraded like a RealSense, read as
a fourth channel by training and inference, and refused clearly where it is missing."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest
import torch

from decograsp.cameras.depth_noise import D435, StereoDepthNoise
from decograsp.errors import ConfigError
from decograsp.perception.data.coco import (
    decode_depth,
    encode_depth,
    load_dataset,
)
from decograsp.perception.data.dataset import SegmentationDataset
from decograsp.perception.data.generator_settings import SETTINGS
from decograsp.perception.data.synthetic import generate
from decograsp.perception.segmenter import DEPTH_SCALE, Segmenter, build_model, depth_channel
from decograsp.perception.segmenter_config import SegmenterConfig, preset
from decograsp.perception.training.train import TrainConfig, train

CLASSES = ("a", "b")


def _sha(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_noise_grows_with_the_square_of_the_distance_and_is_quantised() -> None:
    rng = np.random.default_rng(0)
    near = D435.apply(np.full((200, 200), 1.0), rng)
    far = D435.apply(np.full((200, 200), 2.0), rng)
    sd_near, sd_far = (float(np.std(d[d > 0])) for d in (near, far))
    assert sd_near == pytest.approx(D435.rms_at_1m, rel=0.2)
    assert sd_far / sd_near == pytest.approx(4.0, rel=0.2)
    assert np.allclose(near[near > 0] / D435.unit, np.round(near[near > 0] / D435.unit), atol=1e-3)
    # a flat plane has only the scattered holes
    assert (near == 0).mean() == pytest.approx(D435.hole_fraction, abs=0.005)


def test_depth_edges_get_a_band_of_holes_and_holes_stay_holes() -> None:
    depth = np.full((40, 40), 1.0)
    depth[10:30, 10:30] = 0.9  # a 10 cm block
    depth[0, 0] = 0.0
    out = StereoDepthNoise(hole_fraction=0.0).apply(depth, np.random.default_rng(1))
    assert out[0, 0] == 0
    assert (out[20, 8:13] == 0).all() and (out[20, 27:32] == 0).all()  # both sides of each edge
    assert (out[20, 14:26] > 0).all() and (out[20, :6] > 0).all()  # inside and far off: depth
    again = StereoDepthNoise(hole_fraction=0.0).apply(depth, np.random.default_rng(1))
    assert np.array_equal(out, again)


def test_depth_channel_is_height_above_the_table_in_its_units() -> None:
    depth = np.full((50, 50), 1.0, dtype=np.float32)
    depth[:10, :10] = 1.0 - 2 * DEPTH_SCALE
    depth[20, 20] = 0.0  # a hole reads as table
    ch = depth_channel(depth)
    assert ch[0, 0] == pytest.approx(2.0) and ch[40, 40] == 0.0 and ch[20, 20] == 0.0
    assert np.array_equal(depth_channel(np.zeros((4, 4))), np.zeros((4, 4)))


def test_depth_png_counts_round_trip_to_a_tenth_of_a_millimetre() -> None:
    z = np.array([[0.0, 0.97234, np.nan, 1.5]])
    back = decode_depth(encode_depth(z))
    assert np.allclose(back, [[0.0, 0.9723, 0.0, 1.5]], atol=1e-4)


def test_a_saved_rgb_config_without_in_channels_still_loads_as_rgb() -> None:
    data = preset("lite", CLASSES).as_json()
    del data["in_channels"]
    assert SegmenterConfig.from_json(data).in_channels == 3
    with pytest.raises(ConfigError, match="in_channels"):
        SegmenterConfig.from_json({**data, "in_channels": 2})


def test_an_rgbd_model_predicts_from_colour_and_depth_and_asks_for_depth() -> None:
    torch.manual_seed(0)
    config = preset("lite-rgbd", CLASSES)
    model = build_model(config)
    assert model.backbone.body.conv1.in_channels == 4
    seg = Segmenter(config, model)
    rgb = np.zeros((64, 80, 3), dtype=np.uint8)
    seg.predict(rgb, depth=np.ones((64, 80), dtype=np.float32))  # runs; untrained: any output
    with pytest.raises(ConfigError, match="needs a depth image"):
        seg.predict(rgb)
    with pytest.raises(ConfigError, match="needs a depth image"):
        seg.predict(rgb, depth=np.ones((32, 40)))
    rgb_model = Segmenter(preset("lite", CLASSES), build_model(preset("lite", CLASSES)))
    rgb_model.predict(rgb, depth=np.ones((5, 5)))  # an RGB model ignores depth


def test_depth_is_written_beside_the_same_colour_bytes(tmp_path) -> None:
    plain, with_depth = tmp_path / "plain", tmp_path / "depth"
    generate(plain, 2, 7, 64, 64, progress=False, version=4)
    generate(with_depth, 2, 7, 64, 64, progress=False, version=4, depth=True)
    for i in range(2):
        name = f"images/{i:06d}.png"
        assert _sha(plain / name) == _sha(with_depth / name)
    ds = load_dataset(with_depth)
    assert ds.has_depth and not load_dataset(plain).has_depth
    from PIL import Image

    z = decode_depth(np.array(Image.open(with_depth / ds.images[0]["depth_file"])))
    assert z.shape == (64, 64) and 0.8 < float(np.median(z)) < 1.2  # the table, about 1 m
    with pytest.raises(ConfigError, match="depth differ"):
        generate(plain, 2, 7, 64, 64, progress=False, version=4, depth=True)


def test_a_colour_only_folder_is_written_and_resumed_as_before_the_depth_setting(tmp_path) -> None:
    generate(tmp_path, 1, 7, 64, 64, progress=False, version=4)
    assert "depth" not in json.loads((tmp_path / SETTINGS).read_text())  # as before it existed
    generate(tmp_path, 2, 7, 64, 64, progress=False, version=4)  # no "other settings" refusal
    assert len(load_dataset(tmp_path).images) == 2


def test_the_rgbd_dataset_moves_colour_and_depth_together(tmp_path) -> None:
    generate(tmp_path, 1, 7, 64, 64, progress=False, version=4, depth=True)
    ds = load_dataset(tmp_path)
    exact = SegmentationDataset(ds, 64, augment=False, depth=True, depth_noise=None)
    image, _ = exact[0]
    assert image.shape == (4, 64, 64) and image.dtype == torch.float32
    assert float(image[:3].max()) <= 1.0
    from PIL import Image

    z = decode_depth(np.array(Image.open(tmp_path / ds.images[0]["depth_file"])))
    assert torch.allclose(image[3], torch.from_numpy(depth_channel(z)), atol=1e-5)
    torch.manual_seed(3)
    noisy, _ = SegmentationDataset(ds, 64, augment=True, depth=True)[0]
    assert noisy.shape == (4, 64, 64) and not torch.equal(noisy[3], image[3])


def test_an_rgbd_model_on_data_without_depth_is_refused_before_a_run_exists(tmp_path) -> None:
    data = tmp_path / "data"
    generate(data, 1, 7, 64, 64, progress=False, version=4)
    with pytest.raises(ConfigError, match="data generate --depth"):
        train(TrainConfig(data=str(data), config="lite-rgbd", iterations=1), tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_a_damaged_depth_file_is_refused_before_training(tmp_path) -> None:
    from decograsp.perception.data.coco import check_images

    generate(tmp_path, 2, 7, 64, 64, progress=False, version=4, depth=True)
    check_images(load_dataset(tmp_path))
    depth = tmp_path / "depth" / "000001.png"
    depth.write_bytes(depth.read_bytes()[:40])  # truncated
    with pytest.raises(ConfigError, match=r"1 of 2 images.*depth image 'depth/000001\.png'"):
        check_images(load_dataset(tmp_path))
