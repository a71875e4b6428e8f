"""Evaluation of a segmenter on a folder of labelled images: yours, or any dataset folder.

The folder is a decograsp dataset (:mod:`decograsp.perception.data.coco`), as ``data
generate`` and ``data import-labelme`` write it: a user who labels images of their own cell
with LabelMe and imports them scores the shipped model, or a fine-tuned one, on exactly
those. Each image is scored as a rendered scene is (:func:`~decograsp.perception.training.
scores.score_image`): mask AP, AP50, per-class AP50, class accuracy, inference time.

With the camera that took the images (``--calibration``) the images reach the network as the
loop's frames do, at the scale that gives objects their trained size
(:func:`~decograsp.perception.letterbox.matched_scale`); without, plainly letterboxed.
Pose errors need the true pose of each object and that camera:
annotations that carry a ``pose`` (``[x, y, theta]`` in the table frame, as ``data
generate`` writes) are scored against the calibrated camera given (``--calibration``); a
folder without either reports no pose errors, and says why.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from decograsp.cameras.model import PinholeCamera
from decograsp.errors import ConfigError
from decograsp.inputs import open_image, read_rgb
from decograsp.perception.data.coco import (
    CocoDataset,
    check_frame_size,
    check_images,
    decode_depth,
    decode_mask,
    load_dataset,
)
from decograsp.perception.letterbox import matched_scale
from decograsp.perception.segmenter import Segmenter
from decograsp.perception.training.scores import SceneScore, Truth, merge_scores, score_image
from decograsp.types import ObjectPose


def _check_fits(ds: CocoDataset, segmenter: Segmenter, camera: PinholeCamera | None) -> None:
    """Refuse, before any image is scored, a folder this model or camera cannot score."""
    unknown = sorted(set(ds.classes) - set(segmenter.config.classes))
    if unknown:
        raise ConfigError(
            f"{ds.root} has classes the model does not know: {', '.join(unknown)}"
            " (import with the model's class list, or fine-tune on them first)"
        )
    if segmenter.config.uses_depth and not ds.has_depth:
        raise ConfigError(
            f"this segmenter ({segmenter.config.name}) reads depth, and {ds.root} has no depth"
            " images"
        )
    if camera is not None:
        check_frame_size(ds, camera.intrinsics.width, camera.intrinsics.height)


def _truths(ds: CocoDataset, record: dict[str, Any], posed: bool) -> list[Truth]:
    out = []
    for ann in ds.annotations.get(record["id"], []):
        pose = ann.get("pose") if posed else None
        out.append(
            Truth(
                ds.classes[ann["category_id"] - 1],
                decode_mask(ann["segmentation"]),
                None if pose is None else ObjectPose(*(float(v) for v in pose)),
            )
        )
    return out


def _depth(ds: CocoDataset, record: dict[str, Any]) -> np.ndarray:
    path = ds.root / record["depth_file"]
    return decode_depth(np.array(open_image(path, what=f"depth {record['depth_file']!r}")))


def evaluate_folder(
    segmenter: Segmenter,
    root: str | Path,
    camera: PinholeCamera | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run ``segmenter`` on every image of the dataset folder ``root`` and score it.

    Args:
        segmenter: The model, with the score threshold it is deployed with.
        root: The dataset folder.
        camera: The calibrated camera of the images (for pose errors), or None.
        progress: Show a progress bar.

    Raises:
        ConfigError: not a dataset, a bad image (checked before any is scored), classes
            the model lacks, a depth model on a folder without depth, images of another
            size than the camera's.
    """
    ds = load_dataset(root)
    check_images(ds)
    _check_fits(ds, segmenter, camera)
    has_poses = any("pose" in a for anns in ds.annotations.values() for a in anns)
    classes = segmenter.config.classes
    scale = None if camera is None else matched_scale(camera, segmenter.config.image_size)
    scores: list[SceneScore] = []
    for k, record in enumerate(tqdm(ds.images, desc="eval folder", disable=not progress)):
        rgb = read_rgb(ds.image_path(record))
        depth = _depth(ds, record) if segmenter.config.uses_depth else None
        preds = segmenter.predict(rgb, depth=depth, scale=scale)
        h, w = rgb.shape[:2]
        image = {"id": k, "width": w, "height": h, "file_name": record["file_name"]}
        truths = _truths(ds, record, posed=camera is not None)
        scores.append(score_image(classes, image, truths, preds, segmenter.last_infer_ms, camera))
    if not has_poses:
        poses = "none: no pose in the annotations"
    else:
        poses = "measured" if camera is not None else "none: no camera calibration given"
    return merge_scores(scores, segmenter, {"data": str(root), "pose_errors": poses})
