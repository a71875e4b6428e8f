"""Evaluation of a segmenter on fresh held-out scenes of the simulated cell.

Scenes are rendered under the *test* conditions (plain white, brown or green table, no
randomisation) from seeds the training data never used, and scored with pycocotools
(mask AP over IoU 0.50:0.95, AP50, per-class AP50). Beyond COCO metrics we measure what
the grasping loop needs: class accuracy of matched instances, and the error of the pose
(PCA centre mapped to the table, main-axis angle) against the simulator's ground truth
as the camera sees it (:mod:`decograsp.sim.truth`: right for toppled objects too), matched
and scored as :mod:`~decograsp.perception.training.scores` says. A folder of labelled
images is scored the same way by :mod:`~decograsp.perception.training.folder`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from decograsp.cameras.depth_noise import D435
from decograsp.cameras.sim import SimCamera
from decograsp.errors import ConfigError, LayoutError
from decograsp.jobs.base import Backend
from decograsp.jobs.executor import gather, worker_cache
from decograsp.perception.arm_filter import MAX_ARM_FRACTION, arm_fraction
from decograsp.perception.arm_silhouette import ArmSilhouette
from decograsp.perception.data.synthetic import labelled
from decograsp.perception.depth import DepthFilter
from decograsp.perception.segmenter import Segmenter
from decograsp.perception.training.scores import SceneScore, Truth, merge_scores, score_image
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim import layouts
from decograsp.sim.scene import REGION, SceneConfig
from decograsp.sim.truth import top_view
from decograsp.sim.world import SimWorld
from decograsp.splits import Split, job_seed
from decograsp.storage import atomic_write_json
from decograsp.types import Frame, Instance, ObjectPose

GRASPED = "grasped"  # a cluster after 1-3 loop grasps at random targets (made by the loop)
HOVERED = "hovered"  # a cluster with the gripper at hover height over one of its objects
LAYOUTS = (*layouts.LayoutKind, GRASPED, HOVERED)  # what a segmenter can be scored on
# Lays out a table as the loop leaves it: decograsp.loop.grasped_tables.after_grasps, handed in
# by the caller (the loop sits above perception), a module-level function so jobs pickle it.
TableMaker = Callable[[SimWorld, np.random.Generator], layouts.Layout]


def _check_maker(layout: str, after_grasps: TableMaker | None) -> None:
    if layout == GRASPED and after_grasps is None:
        raise ConfigError(
            "the grasped tables are made by running the loop: pass after_grasps "
            "(decograsp.loop.grasped_tables.after_grasps)"
        )


def _sample_layout(
    world: SimWorld, kind: str, split: Split, seed: int, i: int, after_grasps: TableMaker | None
) -> layouts.Layout:
    """Scene ``i``, seeded by its job seed on ``split`` (:mod:`decograsp.splits`).

    ``kind`` is one of :data:`LAYOUTS`; :data:`GRASPED` runs ``after_grasps`` (the grasping
    loop on a cluster) to make the table. An unlucky draw that cannot be laid out (rare for 13
    scattered objects) is redrawn from ``(job seed, attempt)``.
    """
    scene = job_seed(split, seed, i)

    def make(rng: np.random.Generator) -> layouts.Layout:
        if kind == GRASPED and after_grasps is not None:
            return after_grasps(world, rng)
        return layouts.make_layout("cluster" if kind == HOVERED else kind, world, rng)

    try:
        return make(np.random.default_rng(scene))
    except LayoutError:
        for attempt in range(1, 10):
            try:
                return make(np.random.default_rng([scene, attempt]))
            except LayoutError:
                continue
        raise


class Bench:
    """The world and camera a segmenter is scored in, on one table colour.

    With ``depth`` the detections pass the loop's phantom filter
    (:class:`~decograsp.perception.depth.DepthFilter`) before they are scored; with
    ``model_depth`` the segmenter reads depth itself (an RGB-D model). Either way the camera
    renders depth, degraded as a RealSense shows it (:data:`~decograsp.cameras.depth_noise.
    D435`, seeded by the scene), and that is the depth both see. With ``arm`` detections on
    the robot's silhouette (:class:`~decograsp.perception.arm_silhouette.ArmSilhouette` at the arm's
    joint angles) are dropped, as the loop's arm filter does. ``after_grasps`` makes the
    :data:`GRASPED` tables.
    """

    def __init__(
        self,
        classes: tuple[str, ...],
        background: str,
        depth: bool = False,
        model_depth: bool = False,
        arm: bool = False,
        after_grasps: TableMaker | None = None,
    ) -> None:
        self.after_grasps = after_grasps
        self.world = SimWorld(SceneConfig(background=background, roster=classes))
        self.camera = SimCamera(self.world, depth=depth or model_depth)
        self.depth_filter = DepthFilter(self.camera.model) if depth else None
        self.silhouette = ArmSilhouette(self.camera.model) if arm else None

    def render(self, layout: str, split: Split, seed: int, i: int) -> Frame:
        """Lay out scene ``i`` of ``layout`` on ``split`` and take its frame."""
        world = self.world
        _check_maker(layout, self.after_grasps)
        layouts.apply(world, _sample_layout(world, layout, split, seed, i, self.after_grasps))
        if layout == layouts.LayoutKind.empty:
            _pose_arm(world, i, np.random.default_rng(job_seed(split, seed, i)))
        elif layout == HOVERED:
            _hover_over_an_object(world, np.random.default_rng([job_seed(split, seed, i), 2]))
        return self.camera.read()

    def truths(self, frame: Frame) -> list[Truth]:
        """The frame's objects that are scored: those training data would label (``labelled``)."""
        out = []
        for name, cls, mask, _ in labelled(frame, self.world.class_of):
            view = top_view(self.world, name)
            out.append(Truth(cls, mask, view.pose, view.toppled))
        return out

    def close(self) -> None:
        """Free the renderers."""
        self.camera.close()
        if self.silhouette is not None:
            self.silhouette.close()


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


def _hover_over_an_object(world: SimWorld, rng: np.random.Generator) -> None:
    """Move the gripper to hover height over a random object, as an approach leaves it."""
    objects = world.objects_on_table()
    target = objects[int(rng.integers(len(objects)))].pose
    SimUR5(world).move_to_hover(target)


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
    frame = bench.render(layout, split, seed, i)
    world = bench.world
    h, w = frame.rgb.shape[:2]
    depth = None
    if frame.depth is not None:
        depth = D435.apply(frame.depth, np.random.default_rng([job_seed(split, seed, i), 1]))
    preds = segmenter.predict(frame.rgb, depth=depth)
    if bench.depth_filter is not None and depth is not None:
        preds = [p for p in preds if not bench.depth_filter.is_phantom(p.mask, depth, p.scale)]
    if bench.silhouette is not None and preds:
        robot = bench.silhouette.mask(world.arm_joints(), world.gripper_width())
        preds = [p for p in preds if arm_fraction(p.mask, robot, p.scale) <= MAX_ARM_FRACTION]
    if on_scene is not None:
        on_scene(i, frame.rgb, preds)
    truths = bench.truths(frame)
    image = {"id": i, "width": w, "height": h, "file_name": f"{i}.png"}
    classes, model = segmenter.config.classes, bench.camera.model
    return score_image(classes, image, truths, preds, segmenter.last_infer_ms, model)


def evaluate(
    segmenter: Segmenter,
    scenes: int,
    seed: int,
    background: str = "white",
    layout: str = "scattered",
    progress: bool = True,
    on_scene: Callable[[int, np.ndarray, list[Instance]], None] | None = None,
    split: Split = "dev",
    depth: bool = False,
    arm: bool = False,
    after_grasps: TableMaker | None = None,
) -> dict[str, Any]:
    """Render ``scenes`` held-out scenes, run ``segmenter`` and score it (JSON-ready dict).

    The scenes are ``split``'s (dev to choose between models, test for a model card);
    ``depth``, ``arm``: with the depth and arm filters as the loop runs them;
    ``after_grasps``: what makes the :data:`GRASPED` tables (:class:`Bench`).

    The segmenter runs exactly as deployed (its own score threshold), so AP, accuracy and
    timing describe what the grasping loop gets.
    """
    _check_maker(layout, after_grasps)
    config = segmenter.config
    bench = Bench(config.classes, background, depth, config.uses_depth, arm, after_grasps)
    try:
        scores = [
            score_scene(segmenter, bench, layout, split, seed, i, on_scene)
            for i in tqdm(range(scenes), desc=f"eval {background}", disable=not progress)
        ]
    finally:
        bench.close()
    return merge_scores(
        scores, segmenter, _about(background, layout, split, seed, scenes, depth, arm)
    )


def _about(
    background: str, layout: str, split: Split, seed: int, scenes: int, depth: bool, arm: bool
) -> dict[str, Any]:
    """What a report of simulated scenes scored."""
    return {
        "depth_filter": depth,
        "arm_filter": arm,
        "background": background,
        "layout": layout,
        "split": split,
        "seed": seed,
        "scene_seeds": [job_seed(split, seed, 0), job_seed(split, seed, scenes - 1)],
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
    depth: bool = False,
    arm: bool = False,
    after_grasps: TableMaker | None = None,
) -> dict[str, Any]:
    """:func:`evaluate` with the scenes as jobs on ``backend``; ``segmenter`` is ``model``'s.

    Each worker loads the model once (with ``segmenter``'s score threshold and overlap).

    Raises:
        JobsFailed: scenes failed on their workers.
    """
    _check_maker(layout, after_grasps)
    jobs = [
        SceneJob(
            model,
            segmenter.score_threshold,
            segmenter.max_overlap,
            background,
            layout,
            split,
            seed,
            i,
            depth,
            arm,
            after_grasps,
        )
        for i in range(scenes)
    ]
    scores = gather(score_scene_job, jobs, backend, "scenes", progress)
    return merge_scores(
        scores, segmenter, _about(background, layout, split, seed, scenes, depth, arm)
    )


@dataclass(frozen=True)
class SceneJob:
    """One evaluation scene: the model to load and how, the scene's table, layout and seed."""

    model: str
    score_threshold: float
    max_overlap: float
    background: str
    layout: str
    split: Split
    seed: int
    scene: int
    depth: bool = False
    arm: bool = False
    after_grasps: TableMaker | None = None


def score_scene_job(job: SceneJob) -> SceneScore:
    """Score one scene with this worker's segmenter and bench (made at its first job)."""
    from decograsp.perception.checkpoint import load_segmenter

    def make() -> tuple[Segmenter, Bench]:
        segmenter = load_segmenter(job.model)
        segmenter.score_threshold = job.score_threshold
        segmenter.max_overlap = job.max_overlap
        config = segmenter.config
        bench = Bench(
            config.classes,
            job.background,
            job.depth,
            config.uses_depth,
            job.arm,
            job.after_grasps,
        )
        return segmenter, bench

    key = repr(
        (job.model, job.score_threshold, job.max_overlap, job.background, job.depth, job.arm)
    )  # after_grasps is the same function in every job
    segmenter, bench = worker_cache("perception-eval", key, make)
    return score_scene(segmenter, bench, job.layout, job.split, job.seed, job.scene)


def write_report(path: str | Path, report: dict[str, Any]) -> Path:
    """Write an evaluation report atomically."""
    return atomic_write_json(path, report)
