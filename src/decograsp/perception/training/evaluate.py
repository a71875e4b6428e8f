"""Evaluation of a segmenter on fresh held-out scenes of the simulated cell.

Scenes are rendered under the *test* conditions (plain white, brown or green table, no
randomisation) from seeds the training data never used, and scored with pycocotools
(mask AP over IoU 0.50:0.95, AP50, per-class AP50). Beyond COCO metrics we measure what
the grasping loop needs: class accuracy of matched instances, and the error of the pose
(PCA centre mapped to the table, main-axis angle) against the simulator's ground truth.

Matching for those: each ground-truth instance takes the unused prediction with the
highest mask IoU, if at least 0.5 (class ignored, so that class accuracy is measured on
found objects). Angles are scored on elongated objects only: non-symmetric classes whose
ground-truth mask has an eigenvalue ratio above ``ELONGATED_RATIO``.
"""

from __future__ import annotations

import contextlib
import io
import math
import statistics
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval
from tqdm import tqdm

from decograsp.cameras.sim import SimCamera
from decograsp.errors import ConfigError, LayoutError
from decograsp.geometry import wrap_half_turn
from decograsp.jobs.executor import Backend, gather, worker_cache
from decograsp.objects.catalog import get_class
from decograsp.objects.mask_area import full_mask_area
from decograsp.perception.calibration import mid_height, table_pose
from decograsp.perception.data.coco import categories, encode_mask
from decograsp.perception.data.synthetic import MIN_VISIBLE_PIXELS_600, MIN_VISIBLE_RATIO
from decograsp.perception.pose import pca_pose
from decograsp.perception.segmenter import Segmenter
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim import layouts
from decograsp.sim.scene import REGION, SceneConfig
from decograsp.sim.world import SimWorld
from decograsp.splits import Split, job_seed
from decograsp.storage import atomic_write_json
from decograsp.types import Instance, ObjectPose

ELONGATED_RATIO = 2.0
MATCH_IOU = 0.5


def _sample_layout(world: SimWorld, kind: str, split: Split, seed: int, i: int) -> layouts.Layout:
    """Scene ``i``, seeded by its job seed on ``split`` (:mod:`decograsp.splits`).

    An unlucky draw that cannot be laid out (rare for 13 scattered objects) is redrawn
    from ``(job seed, attempt)``.
    """
    scene = job_seed(split, seed, i)
    try:
        return layouts.make_layout(kind, world, np.random.default_rng(scene))
    except LayoutError:
        for attempt in range(1, 10):
            try:
                return layouts.make_layout(kind, world, np.random.default_rng([scene, attempt]))
            except LayoutError:
                continue
        raise


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    inter = np.logical_and(a, b).sum()
    union = np.logical_or(a, b).sum()
    return float(inter / union) if union else 0.0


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
    matched: int = 0
    correct: int = 0


class Bench:
    """The world and camera a segmenter is scored in, on one table colour."""

    def __init__(self, classes: tuple[str, ...], background: str) -> None:
        self.world = SimWorld(SceneConfig(background=background, roster=classes))
        self.camera = SimCamera(self.world)
        w, h = self.world.config.width, self.world.config.height
        self.min_px = MIN_VISIBLE_PIXELS_600 * w * h / 600**2

    def close(self) -> None:
        """Free the renderer."""
        self.camera.close()


EMPTY_ARM_POSES = ("home", "hover", "clear view")  # the loop's three looks, in turn


def _pose_arm(world: SimWorld, i: int, rng: np.random.Generator) -> None:
    """Put the arm where the loop looks from, for scene ``i`` of an empty table.

    The scenes take :data:`EMPTY_ARM_POSES` in turn (hover: over a random point of the
    region), so that the arm and gripper are among the things that must not be detected.
    """
    robot = SimUR5(world)
    look = EMPTY_ARM_POSES[i % len(EMPTY_ARM_POSES)]
    if look == "hover":
        x, y = (float(v) for v in rng.uniform(-0.6 * REGION, 0.6 * REGION, size=2))
        robot.move_to_hover(ObjectPose(x, y, float(rng.uniform(-math.pi / 2, math.pi / 2))))
    elif look == "clear view":
        robot.clear_view()


def score_scene(
    segmenter: Segmenter,
    bench: Bench,
    layout: str,
    split: Split,
    seed: int,
    i: int,
    on_scene: Callable[[int, np.ndarray, list[Instance]], None] | None = None,
) -> SceneScore:
    """Render scene ``i``, run ``segmenter`` on it and score its detections."""
    classes, world, model = segmenter.config.classes, bench.world, bench.camera.model
    layouts.apply(world, _sample_layout(world, layout, split, seed, i))
    if layout == layouts.LayoutKind.empty:
        _pose_arm(world, i, np.random.default_rng(job_seed(split, seed, i)))
    frame = bench.camera.read()
    assert frame.instance_ids is not None
    h, w = frame.rgb.shape[:2]
    preds = segmenter.predict(frame.rgb)
    score = SceneScore({"id": i, "width": w, "height": h, "file_name": f"{i}.png"})
    score.infer_ms = segmenter.last_infer_ms
    if on_scene is not None:
        on_scene(i, frame.rgb, preds)
    for p in preds:
        score.dts.append(
            {
                "image_id": i,
                "category_id": classes.index(p.class_name) + 1,
                "segmentation": encode_mask(p.mask),
                "score": p.score,
            }
        )
    used: set[int] = set()
    for k, name in enumerate(frame.instance_names):
        mask = frame.instance_ids == k
        m = int(mask.sum())
        cls = world.class_of(name)
        if m < bench.min_px or m / full_mask_area(cls, w, h) < MIN_VISIBLE_RATIO:
            continue
        score.gts.append(
            {
                "image_id": i,
                "category_id": classes.index(cls) + 1,
                "segmentation": encode_mask(mask),
                "area": m,
                "iscrowd": 0,
                "bbox": [0, 0, 0, 0],
            }
        )
        truth = world.object_state(name).pose
        gt_pose = pca_pose(mask)
        if gt_pose is not None:
            gt_table = table_pose(gt_pose, model, mid_height(cls))
            score.centre_gt_mm.append(1000 * math.hypot(gt_table.x - truth.x, gt_table.y - truth.y))
        ious = [(_iou(mask, p.mask), j) for j, p in enumerate(preds) if j not in used]
        best = max(ious, default=(0.0, -1))
        if best[0] < MATCH_IOU:
            continue
        used.add(best[1])
        pred = preds[best[1]]
        score.matched += 1
        score.correct += pred.class_name == cls
        pose = pca_pose(pred.mask)
        if pose is None:
            continue
        est = table_pose(pose, model, mid_height(pred.class_name))
        score.centre_mm.append(1000 * math.hypot(est.x - truth.x, est.y - truth.y))
        elongated = (
            not get_class(cls).symmetric
            and gt_pose is not None
            and gt_pose.elongation > ELONGATED_RATIO
        )
        if elongated:
            score.angle_deg.append(math.degrees(abs(wrap_half_turn(est.theta - truth.theta))))
    return score


def evaluate(
    segmenter: Segmenter,
    scenes: int,
    seed: int,
    background: str = "white",
    layout: str = "scattered",
    progress: bool = True,
    on_scene: Callable[[int, np.ndarray, list[Instance]], None] | None = None,
    split: Split = "dev",
) -> dict[str, Any]:
    """Render ``scenes`` held-out scenes, run ``segmenter`` and score it (JSON-ready dict).

    The scenes are ``split``'s (dev to choose between models, test for a model card).

    The segmenter runs exactly as deployed (its own score threshold), so AP, accuracy and
    timing describe what the grasping loop gets.
    """
    bench = Bench(segmenter.config.classes, background)
    try:
        scores = [
            score_scene(segmenter, bench, layout, split, seed, i, on_scene)
            for i in tqdm(range(scenes), desc=f"eval {background}", disable=not progress)
        ]
    finally:
        bench.close()
    return merge_scores(scores, segmenter, background, layout, split, seed)


def merge_scores(
    scores: list[SceneScore],
    segmenter: Segmenter,
    background: str,
    layout: str,
    split: Split,
    seed: int,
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
        "infer_ms_median": median([s.infer_ms for s in scores]),
        "n_images": len(scores),
        "n_instances": len(gts),
        "n_predictions": len(dts),
        "false_positives": len(dts) - matched,  # above the threshold, matching no object
        "score_threshold": segmenter.score_threshold,
        "background": background,
        "layout": layout,
        "split": split,
        "seed": seed,
        "scene_seeds": [job_seed(split, seed, 0), job_seed(split, seed, len(scores) - 1)],
    }


def evaluate_on(
    backend: Backend,
    segmenter: Segmenter,
    model: str,
    scenes: int,
    seed: int,
    background: str = "white",
    layout: str = "scattered",
    split: Split = "dev",
    progress: bool = True,
) -> dict[str, Any]:
    """:func:`evaluate` with the scenes as jobs on ``backend``; ``segmenter`` is ``model``'s.

    Each worker loads the model once (with ``segmenter``'s score threshold).

    Raises:
        JobsFailed: scenes failed on their workers.
    """
    jobs = [
        SceneJob(model, segmenter.score_threshold, background, layout, split, seed, i)
        for i in range(scenes)
    ]
    scores = gather(score_scene_job, jobs, backend, "scenes", progress)
    return merge_scores(scores, segmenter, background, layout, split, seed)


@dataclass(frozen=True)
class SceneJob:
    """One evaluation scene: the model to load and how, the scene's table, layout and seed."""

    model: str
    score_threshold: float
    background: str
    layout: str
    split: Split
    seed: int
    scene: int


def score_scene_job(job: SceneJob) -> SceneScore:
    """Score one scene with this worker's segmenter and bench (made at its first job)."""
    from decograsp.perception.checkpoint import load_segmenter

    def make() -> tuple[Segmenter, Bench]:
        segmenter = load_segmenter(job.model)
        segmenter.score_threshold = job.score_threshold
        return segmenter, Bench(segmenter.config.classes, job.background)

    key = repr((job.model, job.score_threshold, job.background))
    segmenter, bench = worker_cache("perception-eval", key, make)
    return score_scene(segmenter, bench, job.layout, job.split, job.seed, job.scene)


def write_report(path: str | Path, report: dict[str, Any]) -> Path:
    """Write an evaluation report atomically."""
    return atomic_write_json(path, report)
