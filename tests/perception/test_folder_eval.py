"""`perception eval --data`: a folder of labelled images scored as rendered scenes are; and
the fine-tuning recipe of docs/perception.md run end to end on LabelMe files."""

import base64
import hashlib
import io
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from builders import SHIPPED_PERCEPTION
from decograsp.cli import app
from decograsp.perception.calibration import CalibrationReport, save_calibration
from decograsp.perception.checkpoint import WEIGHTS, load_segmenter
from decograsp.perception.data.coco import annotation, write_dataset
from decograsp.perception.training.evaluate import Bench, evaluate
from decograsp.perception.training.folder import evaluate_folder

MODEL = SHIPPED_PERCEPTION
SCENES, SEED, SPLIT = 3, 4, "test"
runner = CliRunner()


def _png(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(array).save(buf, format="PNG")
    return buf.getvalue()


def _mask_shape(label: str, mask: np.ndarray) -> dict:
    """A LabelMe ``mask`` shape: the mask's bounding box and its patch as a base64 PNG."""
    rows, cols = np.nonzero(mask)
    y0, y1, x0, x1 = rows.min(), rows.max(), cols.min(), cols.max()
    patch = (mask[y0 : y1 + 1, x0 : x1 + 1] * 255).astype(np.uint8)
    return {
        "label": label,
        "points": [[float(x0), float(y0)], [float(x1), float(y1)]],
        "shape_type": "mask",
        "mask": base64.b64encode(_png(patch)).decode(),
        "group_id": None,
        "flags": {},
        "description": "",
    }


def _export(labelme: Path, coco: Path | None = None):
    """The evaluation's scenes written as a LabelMe folder (and, with poses, as COCO)."""
    seg = load_segmenter(MODEL)
    bench = Bench(seg.config.classes, "white")
    images, anns = [], []
    try:
        for i in range(SCENES):
            frame = bench.render("scattered", SPLIT, SEED, i)
            truths = bench.truths(frame)
            h, w = frame.rgb.shape[:2]
            doc = {
                "version": "5.5.0",
                "flags": {},
                "shapes": [_mask_shape(t.class_name, t.mask) for t in truths],
                "imagePath": f"scene{i}.png",
                "imageData": None,
                "imageHeight": h,
                "imageWidth": w,
            }
            labelme.mkdir(parents=True, exist_ok=True)
            (labelme / f"scene{i}.png").write_bytes(_png(frame.rgb))
            (labelme / f"scene{i}.json").write_text(json.dumps(doc))
            if coco is not None:
                (coco / "images").mkdir(parents=True, exist_ok=True)
                (coco / "images" / f"{i}.png").write_bytes(_png(frame.rgb))
                images.append({"id": i, "file_name": f"images/{i}.png", "width": w, "height": h})
                for t in truths:
                    cat = seg.config.classes.index(t.class_name) + 1
                    pose = [t.pose.x, t.pose.y, t.pose.theta]
                    anns.append(annotation(len(anns) + 1, i, cat, t.mask, pose=pose))
        camera = bench.camera.model
    finally:
        bench.close()
    if coco is not None:
        write_dataset(coco, seg.config.classes, images, anns)
    (labelme.parent / "classes.txt").write_text("\n".join(seg.config.classes) + "\n")
    return seg, camera


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    root = tmp_path_factory.mktemp("folder")
    seg, camera = _export(root / "labelme", root / "coco")
    rendered = evaluate(seg, SCENES, SEED, split=SPLIT, progress=False)
    return root, seg, camera, rendered


@pytest.mark.slow
def test_a_folder_of_the_same_scenes_scores_as_the_rendered_evaluation(exported) -> None:
    root, seg, camera, rendered = exported
    report = evaluate_folder(seg, root / "coco", camera, progress=False)
    for key in ("mask_ap", "mask_ap50", "class_accuracy", "n_instances", "n_predictions"):
        assert report[key] == rendered[key], key
    assert report["per_class_ap50"] == rendered["per_class_ap50"]
    assert report["center_err_mm_median"] == rendered["center_err_mm_median"]
    assert report["angle_err_deg_median"] == rendered["angle_err_deg_median"]
    assert report["pose_errors"] == "measured"
    blind = evaluate_folder(seg, root / "coco", None, progress=False)
    assert blind["center_err_mm_median"] is None and "calibration" in blind["pose_errors"]
    assert blind["mask_ap50"] == rendered["mask_ap50"]


@pytest.mark.slow
def test_the_fine_tuning_recipe_end_to_end_on_labelme_files(exported, tmp_path) -> None:
    root, _, _, rendered = exported
    shipped = hashlib.sha256((MODEL / WEIGHTS).read_bytes()).hexdigest()
    data = tmp_path / "data"
    r = runner.invoke(
        app,
        [
            *("data", "import-labelme", str(root / "labelme")),
            *("--classes", str(root / "classes.txt"), "--out", str(data)),
        ],
    )
    assert r.exit_code == 0, r.output
    before = tmp_path / "shipped.json"
    r = runner.invoke(app, ["perception", "eval", "--data", str(data), "--json", str(before)])
    assert r.exit_code == 0, r.output
    imported = json.loads(before.read_text())
    assert abs(imported["mask_ap50"] - rendered["mask_ap50"]) <= 0.03
    assert imported["pose_errors"].startswith("none")  # LabelMe files carry no poses
    run = tmp_path / "run"
    r = runner.invoke(
        app,
        [
            *("perception", "train", "--data", str(data), "--out", str(run)),
            *("--iterations", "2", "--batch-size", "1", "--lr", "1e-5", "--warmup", "0"),
            *("--threads", "1", "--init-weights", str(MODEL / WEIGHTS)),
        ],
    )
    assert r.exit_code == 0, r.output
    after = tmp_path / "tuned.json"
    r = runner.invoke(
        app,
        [
            *("perception", "eval", "--model", str(run / "model")),
            *("--data", str(data), "--json", str(after)),
        ],
    )
    assert r.exit_code == 0, r.output
    tuned = json.loads(after.read_text())
    assert tuned["model"] == str(run / "model") and tuned["n_images"] == SCENES
    # Two small steps from the shipped weights keep most of what they know.
    assert tuned["mask_ap50"] >= imported["mask_ap50"] - 0.2
    assert hashlib.sha256((MODEL / WEIGHTS).read_bytes()).hexdigest() == shipped


def test_scene_options_and_a_lone_calibration_are_refused(tmp_path) -> None:
    r = runner.invoke(app, ["perception", "eval", "--data", str(tmp_path), "--scenes", "3"])
    assert r.exit_code != 0 and "--scenes" in r.output and "not of --data" in r.output
    r = runner.invoke(app, ["perception", "eval", "--data", str(tmp_path), "--arm-filter"])
    assert r.exit_code != 0 and "--arm-filter" in r.output
    r = runner.invoke(app, ["perception", "eval", "--calibration", str(tmp_path / "c.json")])
    assert r.exit_code != 0 and "goes with --data" in r.output
    r = runner.invoke(app, ["perception", "eval", "--data", str(tmp_path / "none")])
    assert r.exit_code != 0 and "not a dataset" in r.output


@pytest.mark.slow
def test_a_calibration_of_another_camera_size_is_refused(exported, tmp_path) -> None:
    root, _, camera, _ = exported
    small = type(camera.intrinsics)(320, 240, 300.0, 300.0, 159.5, 119.5)
    report = CalibrationReport(20, (0.1, 0.1), 10.0, 0.1, 0.1, 0.2, 0.1, 1.0)
    path = save_calibration(
        tmp_path / "c.json", type(camera)(small, camera.T_table_camera), report, {}
    )
    r = runner.invoke(
        app, ["perception", "eval", "--data", str(root / "coco"), "--calibration", str(path)]
    )
    assert r.exit_code != 0 and "600x600" in r.output and "320x240" in r.output
