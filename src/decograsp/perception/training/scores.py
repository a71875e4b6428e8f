"""How scene scores add up to an evaluation report: COCO mask AP and the loop's figures.

Each scene contributes its ground truth and detections in COCO form, the pose errors of
its matched instances and its inference time (:class:`SceneScore`); :func:`merge_scores`
turns a list of them into the JSON report of ``decograsp perception eval``. The same
merge serves the serial and the parallel evaluation, so both give the same report.
"""

from __future__ import annotations

import contextlib
import io
import statistics
from dataclasses import dataclass, field
from typing import Any

from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval

from decograsp.errors import ConfigError
from decograsp.perception.data.coco import categories
from decograsp.perception.segmenter import Segmenter
from decograsp.splits import Split, job_seed

ELONGATED_RATIO = 2.0  # ground-truth mask eigenvalue ratio above which an angle is scored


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


def merge_scores(
    scores: list[SceneScore],
    segmenter: Segmenter,
    background: str,
    layout: str,
    split: Split,
    seed: int,
    depth: bool = False,
    arm: bool = False,
) -> dict[str, Any]:
    """The evaluation report over the scenes' scores, in scene order.

    Raises:
        ConfigError: no scenes (an AP over nothing would read as a model scoring 0).
    """
    if not scores:
        raise ConfigError("no scenes to score: evaluate at least 1 scene")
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
        "depth_filter": depth,
        "arm_filter": arm,
        "background": background,
        "layout": layout,
        "split": split,
        "seed": seed,
        "scene_seeds": [job_seed(split, seed, 0), job_seed(split, seed, len(scores) - 1)],
    }
