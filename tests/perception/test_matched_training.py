"""Fine-tuning on a camera's own frames (`perception train --calibration`): the images are
fitted at the scale the loop gives that camera's frames, so objects are learnt at the size
inference shows them."""

import io
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest
import torch
from PIL import Image
from typer.testing import CliRunner

from decograsp.cameras.sim import SimCamera
from decograsp.cli import app
from decograsp.perception.calibration import (
    CalibrationReport,
    load_calibration,
    save_calibration,
)
from decograsp.perception.data.coco import annotation, load_dataset, write_dataset
from decograsp.perception.data.dataset import SegmentationDataset
from decograsp.perception.letterbox import input_shape, letterbox, matched_scale
from decograsp.perception.training import train as train_module
from decograsp.sim.scene import SceneConfig
from decograsp.sim.world import Placement, SimWorld

CLASSES = ("juice_box", "sponge")
SIZE = 320
REPORT = CalibrationReport(20, (0.1, 0.1), 10.0, 0.1, 0.1, 0.2, 0.1, 1.0)
runner = CliRunner()


def _dataset(root: Path, width: int, height: int) -> tuple[Path, Path]:
    """One frame of a ``width`` x ``height`` camera with the simulated camera's lens, as a
    dataset folder, and that camera's calibration file."""
    world = SimWorld(SceneConfig(width=width, height=height, roster=CLASSES))
    world.reset()
    world.place([Placement("juice_box", -0.1, 0.0, 0.4), Placement("sponge", 0.1, 0.05, 1.1)])
    world.settle(0.3)
    with SimCamera(world, width, height) as cam:
        frame, camera = cam.read(), cam.model
    (root / "images").mkdir(parents=True)
    buf = io.BytesIO()
    Image.fromarray(frame.rgb).save(buf, format="PNG")
    (root / "images" / "0.png").write_bytes(buf.getvalue())
    ids = frame.instance_ids
    anns = [
        annotation(k + 1, 0, CLASSES.index(world.class_of(frame.instance_names[i])) + 1, ids == i)
        for k, i in enumerate(np.unique(ids[ids >= 0]))
    ]
    image = {"id": 0, "file_name": "images/0.png", "width": width, "height": height}
    write_dataset(root, CLASSES, [image], anns)
    return root, save_calibration(root.parent / f"cam{width}.json", camera, REPORT, {})


@pytest.fixture(scope="module")
def wide(tmp_path_factory) -> tuple[Path, Path]:
    return _dataset(tmp_path_factory.mktemp("wide") / "data", 1280, 720)


def test_a_wide_frame_is_fitted_as_the_loop_fits_it(wide) -> None:
    data, calibration = wide
    coco = load_dataset(data)
    scale = matched_scale(load_calibration(calibration), SIZE)
    assert 0.4 < scale < 0.5  # 1280 px see 1.15 m of table: objects at 0.44x, not 0.25x
    matched = SegmentationDataset(coco, SIZE, augment=False, scale=scale)
    image, target = matched[0]
    frame = torch.zeros(3, 720, 1280)
    assert tuple(image.shape[1:]) == input_shape(720, 1280, SIZE, scale) == (320, 569)
    assert image.shape == letterbox(frame, SIZE, scale).shape  # the inference input's
    truth = np.stack([a["area"] for a in coco.annotations[0]]) * scale**2
    np.testing.assert_allclose(target["masks"].sum((1, 2)).numpy(), truth, rtol=0.05)
    plain_image, plain = SegmentationDataset(coco, SIZE, augment=False)[0]
    assert tuple(plain_image.shape[1:]) == (SIZE, SIZE)
    assert plain["masks"].sum() < 0.4 * target["masks"].sum()  # (320/1280)^2 / scale^2


@pytest.mark.slow
def test_training_on_a_calibrated_camera_feeds_the_network_its_inputs_unresized(
    wide, tmp_path, monkeypatch
) -> None:
    data, calibration = wide
    seen: list[tuple[int, int]] = []
    build = train_module.build_model

    def spied(config):  # the real model, with a look at what reaches its backbone
        model = build(config)
        model.backbone.register_forward_pre_hook(lambda _, x: seen.append(x[0].shape[-2:]))
        return model

    monkeypatch.setattr(train_module, "build_model", spied)
    run = tmp_path / "run"
    args = ["perception", "train", "--data", str(data), "--out", str(run), "--threads", "1"]
    args += ["--iterations", "1", "--batch-size", "1", "--warmup", "0"]
    r = runner.invoke(app, [*args, "--calibration", str(calibration)])
    assert r.exit_code == 0, r.output
    assert (run / "model" / "weights.safetensors").exists()
    # 320 x 569, padded by the network to a multiple of 32; not shrunk to 180 x 320.
    assert seen and all(tuple(s) == (320, 576) for s in seen)


def test_a_calibration_of_another_frame_size_is_refused_before_any_run(wide, tmp_path) -> None:
    data, _ = wide
    _, square = _dataset(tmp_path / "square", 600, 600)
    run = tmp_path / "run"
    r = runner.invoke(
        app,
        [
            *("perception", "train", "--data", str(data), "--out", str(run)),
            *("--iterations", "1", "--calibration", str(square)),
        ],
    )
    assert r.exit_code != 0 and "the calibration's camera 600x600" in r.output
    assert not run.exists() or not any(run.iterdir())  # no run started
