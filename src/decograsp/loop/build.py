"""Building the loop's parts from its :class:`~decograsp.loop.config.LoopConfig`.

One place for the simulated cell, the real one and the demo: the segmenter and the
controller from their folders, the detector with its filters, the detection passes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from decograsp.loop.config import LoopConfig, PerceptionKind
from decograsp.objects.catalog import ObjectSet, class_names
from decograsp.perception.tracking.base import TrackerKind

if TYPE_CHECKING:
    from decograsp.cameras.sim import SimCamera
    from decograsp.loop.passes import DetectionPasses
    from decograsp.perception.detect import Detector
    from decograsp.perception.segmenter import Segmenter
    from decograsp.sim.world import SimWorld


def load_perception(kind: PerceptionKind, folder: str) -> Segmenter | None:
    """The segmenter a ``maskrcnn`` loop needs (None for ``oracle``), loaded once per run."""
    if kind == PerceptionKind.oracle:
        return None
    from decograsp.perception.checkpoint import load_segmenter

    return load_segmenter(folder, classes=class_names(ObjectSet.world))


def needs_depth(segmenter: Segmenter | None, config: LoopConfig) -> bool:
    """Whether the camera must give depth: the phantom filter, the grasp planner or RGB-D."""
    return (
        config.depth_filter
        or config.grasp_height
        or config.landing
        or (segmenter is not None and segmenter.config.uses_depth)
    )


def simulated_passes(kind: TrackerKind, detector: Detector) -> DetectionPasses | None:
    """A simulated cell's detection passes for ``kind`` (None: a pass on every frame)."""
    from decograsp.loop.passes import SimulatedPasses

    return SimulatedPasses(detector) if kind == TrackerKind.template else None


def make_detector(
    segmenter: Segmenter | None, world: SimWorld, camera: SimCamera, config: LoopConfig
) -> Detector:
    """Mask R-CNN detections with ``segmenter``, or ground-truth masks when it is None.

    With ``config.depth_filter`` detections with no height above the table are dropped
    (:class:`~decograsp.perception.depth.DepthFilter`; the camera must render depth); with
    ``config.arm_filter`` those on the arm's silhouette
    (:class:`~decograsp.perception.arm_filter.ArmFilter`, the cell's arm seen by ``camera``).
    """
    from decograsp.perception.arm_filter import ArmFilter
    from decograsp.perception.arm_silhouette import ArmSilhouette
    from decograsp.perception.depth import DepthFilter
    from decograsp.perception.detect import OracleDetector, SegmenterDetector

    phantoms = DepthFilter(camera.model) if config.depth_filter else None
    on_arm = ArmFilter(ArmSilhouette(camera.model)) if config.arm_filter else None
    if segmenter is None:
        return OracleDetector(world.class_of, camera.model, phantoms, on_arm)
    return SegmenterDetector(segmenter, camera.model, phantoms, on_arm)
