"""How an image is scored and image scores add up to a report: COCO mask AP and the loop's figures.

Each image (a rendered scene or a dataset folder's image) contributes its ground truth and
detections in COCO form, the pose errors of its matched instances and its inference time
(:class:`SceneScore`, from :func:`score_image`); :func:`merge_scores` turns a list of them
into the JSON report of ``decograsp perception eval``. The same scoring and merge serve
simulated scenes, serial or parallel, and folders of labelled images, so their figures mean
the same.

Matching: each ground-truth instance takes the unused prediction with the highest mask IoU,
if at least :data:`MATCH_IOU` (class ignored, so that class accuracy is measured on found
objects). Angles are scored on elongated objects only: non-symmetric catalog classes whose
ground-truth mask has an eigenvalue ratio above :data:`ELONGATED_RATIO`, and again on those
of them that lie toppled.
"""

from __future__ import annotations

import contextlib
import io
import math
import statistics
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval

from decograsp.errors import ConfigError
from decograsp.geometry import wrap_half_turn
from decograsp.objects.catalog import CATALOG
from decograsp.perception.calibration import PixelToTable, mid_height, table_pose
from decograsp.perception.data.coco import categories, encode_mask
from decograsp.perception.pose import pca_pose
from decograsp.perception.segmenter import Segmenter
from decograsp.types import Instance, ObjectPose

ELONGATED_RATIO = 2.0  # ground-truth mask eigenvalue ratio above which an angle is scored
MATCH_IOU = 0.5


def _coco_metrics(
    classes: tuple[str, ...],
    gts: list[dict[str, Any]],
    dts: list[dict[str, Any]],
    images: list[dict[str, Any]],
) -> tuple[float, float, dict[str, float]]:
    gt = COCO()
    gt.dataset = {"images": images, "annotations": gts, "categories": categories(classes)}
    with contextlib.redirect_stdout(io.StringIO()):
        gt.createIndex()
        if not dts:
            return 0.0, 0.0, {c: 0.0 for c in classes}
        dt = gt.loadRes(dts)
        ev = COCOeval(gt, dt, iouType="segm")
        ev.evaluate()
        ev.accumulate()
        ev.summarize()
    precision = ev.eval["precision"]  # [iou, recall, class, area, maxdets]
    per_class = {}
    present = {a["category_id"] for a in gts}
    for k, name in enumerate(classes):
        if k + 1 not in present:
            continue
        p = precision[0, :, k, 0, -1]
        p = p[p > -1]
        per_class[name] = float(p.mean()) if p.size else 0.0
    return float(ev.stats[0]), float(ev.stats[1]), per_class


@dataclass
class SceneScore:
    """What one scene adds to an evaluation (ground-truth ids are given when merged)."""

    image: dict[str, Any]
    gts: list[dict[str, Any]] = field(default_factory=list)
    dts: list[dict[str, Any]] = field(default_factory=list)
    infer_ms: float = 0.0
    centre_mm: list[float] = field(default_factory=list)
    centre_gt_mm: list[float] = field(default_factory=list)
    angle_deg: list[float] = field(default_factory=list)
    angle_toppled_deg: list[float] = field(default_factory=list)
    matched: int = 0
    correct: int = 0


@dataclass(frozen=True)
class Truth:
    """One ground-truth instance of an image.

    Attributes:
        class_name: Its class.
        mask: Its visible mask, at the image's resolution.
        pose: Its true table-frame pose as the camera sees it, where known (pose errors
            are measured only then).
        toppled: It lies on its side (its angle error is also reported apart).
    """

    class_name: str
    mask: NDArray[np.bool_]
    pose: ObjectPose | None = None
    toppled: bool = False


def _iou(a: NDArray[np.bool_], b: NDArray[np.bool_]) -> float:
    inter = np.logical_and(a, b).sum()
    union = np.logical_or(a, b).sum()
    return float(inter / union) if union else 0.0


def score_image(
    classes: tuple[str, ...],
    image: dict[str, Any],
    truths: list[Truth],
    preds: list[Instance],
    infer_ms: float,
    mapping: PixelToTable | None,
) -> SceneScore:
    """Score the predictions (full-resolution masks) of one image against its truths.

    ``image`` is its COCO image record (``id``, ``width``, ``height``, ``file_name``);
    ``mapping`` the camera's pixel -> table mapping, needed for pose errors.
    """
    score = SceneScore(image)
    score.infer_ms = infer_ms
    for p in preds:
        score.dts.append(
            {
                "image_id": image["id"],
                "category_id": classes.index(p.class_name) + 1,
                "segmentation": encode_mask(p.mask),
                "score": p.score,
            }
        )
    used: set[int] = set()
    for truth in truths:
        mask, cls = truth.mask, truth.class_name
        score.gts.append(
            {
                "image_id": image["id"],
                "category_id": classes.index(cls) + 1,
                "segmentation": encode_mask(mask),
                "area": int(mask.sum()),
                "iscrowd": 0,
                "bbox": [0, 0, 0, 0],
            }
        )
        gt_pose = pca_pose(mask)
        true = truth.pose if mapping is not None else None
        if true is not None and gt_pose is not None:
            gt_table = table_pose(gt_pose, mapping, mid_height(cls))  # type: ignore[arg-type]
            score.centre_gt_mm.append(1000 * math.hypot(gt_table.x - true.x, gt_table.y - true.y))
        ious = [(_iou(mask, p.mask), j) for j, p in enumerate(preds) if j not in used]
        best = max(ious, default=(0.0, -1))
        if best[0] < MATCH_IOU:
            continue
        used.add(best[1])
        pred = preds[best[1]]
        score.matched += 1
        score.correct += pred.class_name == cls
        pose = pca_pose(pred.mask)
        if true is None or pose is None:
            continue
        est = table_pose(pose, mapping, mid_height(pred.class_name))  # type: ignore[arg-type]
        score.centre_mm.append(1000 * math.hypot(est.x - true.x, est.y - true.y))
        known = CATALOG.get(cls)
        elongated = (
            known is not None
            and not known.symmetric
            and gt_pose is not None
            and gt_pose.elongation > ELONGATED_RATIO
        )
        if elongated:
            error = math.degrees(abs(wrap_half_turn(est.theta - true.theta)))
            score.angle_deg.append(error)
            if truth.toppled:
                score.angle_toppled_deg.append(error)
    return score


def merge_scores(
    scores: list[SceneScore], segmenter: Segmenter, about: dict[str, Any]
) -> dict[str, Any]:
    """The evaluation report over the images' scores, in image order.

    ``about`` says what was scored (the scenes' table, layout, split and seeds, or the
    folder) and ends the report.

    Raises:
        ConfigError: no scenes (an AP over nothing would read as a model scoring 0).
    """
    if not scores:
        raise ConfigError("no images to score: evaluate at least 1 scene or image")
    classes = segmenter.config.classes
    gts = [{**g, "id": k + 1} for k, g in enumerate(g for s in scores for g in s.gts)]
    dts = [d for s in scores for d in s.dts]
    if gts:
        ap, ap50, per_class = _coco_metrics(classes, gts, dts, [s.image for s in scores])
    else:  # an empty table: no AP to speak of, only detections that should not be there
        ap, ap50, per_class = None, None, {}
    matched = sum(s.matched for s in scores)
    correct = sum(s.correct for s in scores)
    centre_mm = [e for s in scores for e in s.centre_mm]
    angle_deg = [e for s in scores for e in s.angle_deg]
    toppled_deg = [e for s in scores for e in s.angle_toppled_deg]

    def median(xs: list[float]) -> float | None:
        return round(statistics.median(xs), 3) if xs else None

    return {
        "mask_ap": None if ap is None else round(ap, 4),
        "mask_ap50": None if ap50 is None else round(ap50, 4),
        "per_class_ap50": {k: round(v, 4) for k, v in sorted(per_class.items())},
        "class_accuracy": round(correct / matched, 4) if matched else None,
        "recall_iou50": round(matched / len(gts), 4) if gts else None,
        "center_err_mm_median": median(centre_mm),
        "center_err_mm_median_gt_masks": median([e for s in scores for e in s.centre_gt_mm]),
        "angle_err_deg_median": median(angle_deg),
        "angle_elongation_threshold": ELONGATED_RATIO,
        "n_angle_instances": len(angle_deg),
        "angle_err_deg_median_toppled": median(toppled_deg),
        "n_angle_instances_toppled": len(toppled_deg),
        "infer_ms_median": median([s.infer_ms for s in scores]),
        "n_images": len(scores),
        "n_instances": len(gts),
        "n_predictions": len(dts),
        "false_positives": len(dts) - matched,  # above the threshold, matching no object
        "score_threshold": segmenter.score_threshold,
        "max_overlap": segmenter.max_overlap,
        **about,
    }
