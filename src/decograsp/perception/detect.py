"""From a camera frame to table-frame detections: segment, PCA, calibrate (section III-A).

Two detectors share everything after the masks:

- :class:`SegmenterDetector`: masks from the trained Mask R-CNN (the paper's perception);
- :class:`OracleDetector`: the simulator's ground-truth instance masks (the same PCA and
  calibration), which separates perception errors from control errors in experiments.

Either takes two optional filters of what is not an object: a
:class:`~decograsp.perception.depth.DepthFilter` drops, on a frame with depth, detections
with no height above the table (phantoms); an :class:`~decograsp.perception.arm_filter.
ArmFilter` drops, on a frame stamped with the arm's state, detections on the robot itself.
Without a filter, or on a frame without its evidence, the detections are exactly what they
were without one.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from decograsp.cameras.model import PinholeCamera
from decograsp.errors import PerceptionError
from decograsp.perception.arm_filter import ArmFilter
from decograsp.perception.calibration import mid_height, table_pose
from decograsp.perception.depth import DepthFilter
from decograsp.perception.letterbox import matched_scale
from decograsp.perception.mask_areas import FullMaskAreas, areas_for
from decograsp.perception.pose import pca_pose
from decograsp.perception.segmenter import Segmenter
from decograsp.types import Detection, Frame


class Detector(Protocol):
    """Anything that turns a frame into detections."""

    def detect(self, frame: Frame) -> list[Detection]:
        """The objects visible in ``frame``, with table-frame poses."""
        ...


def detections_from_masks(
    masks: Iterable[tuple[str, float, NDArray[np.bool_]]],
    mapping: PinholeCamera,
    scale: tuple[float, float] = (1.0, 1.0),
    areas: FullMaskAreas | None = None,
) -> list[Detection]:
    """PCA pose, calibration and mask ratio of ``(class, score, mask)`` triples.

    ``scale`` is the image pixels per mask pixel of every mask (see
    :func:`~decograsp.perception.pose.pca_pose`). The mask ratio is the mask's area in
    frame pixels over the class's full-mask area for this camera (``areas``; None: from
    the catalog's geometry and ``mapping``, :mod:`~decograsp.perception.mask_areas`). Masks too
    small for a pose are dropped (never a NaN pose).
    """
    areas = areas_for(mapping) if areas is None else areas
    out = []
    for class_name, score, mask in masks:
        pixel = pca_pose(mask, scale)
        if pixel is None:
            continue
        out.append(
            Detection(
                class_name=class_name,
                score=score,
                pose=table_pose(pixel, mapping, z=mid_height(class_name)),
                mask_ratio=pixel.n_pixels / areas.of(class_name),
                ambiguous=pixel.ambiguous,
                n_pixels=pixel.n_pixels,
                on_border=pixel.on_border,
                mask=mask,
                mask_scale=scale,
            )
        )
    return out


def _evidence_stage(
    detections: list[Detection],
    frame: Frame,
    depth_filter: DepthFilter | None,
    arm_filter: ArmFilter | None,
) -> list[Detection]:
    if depth_filter is not None and frame.depth is not None and detections:
        detections = depth_filter(detections, frame.depth)
    if arm_filter is not None and frame.arm is not None and detections:
        detections = arm_filter(detections, frame.arm)
    return detections


class SegmenterDetector:
    """The paper's perception: Mask R-CNN masks -> PCA -> calibration.

    Args:
        segmenter: A loaded segmenter (:func:`~decograsp.perception.checkpoint.load_segmenter`).
        mapping: The camera (its pinhole model, exact or fitted by calibration).
        depth_filter: Phantom rejection on frames with depth (None: off).
        arm_filter: Rejection of detections on the robot, on frames with the arm's state
            (None: off).
        areas: The full-mask areas of the mask ratio for this camera (None: from the
            catalog's geometry).
    """

    def __init__(
        self,
        segmenter: Segmenter,
        mapping: PinholeCamera,
        depth_filter: DepthFilter | None = None,
        arm_filter: ArmFilter | None = None,
        areas: FullMaskAreas | None = None,
    ) -> None:
        self.segmenter = segmenter
        self.mapping = mapping
        self.depth_filter = depth_filter
        self.arm_filter = arm_filter
        self.areas = areas_for(mapping) if areas is None else areas
        self.scale = matched_scale(mapping, segmenter.config.image_size)

    def detect(self, frame: Frame) -> list[Detection]:
        """Segment the frame and turn each instance into a table-frame detection.

        The frame reaches the network at the scale that gives objects their trained size
        for this camera (:func:`~decograsp.perception.letterbox.matched_scale`). Poses come
        from masks at the network's working resolution (no resize to the frame):
        ``benchmarks/loop_latency.py`` measures what that costs in accuracy.
        """
        instances = self.segmenter.predict(
            frame.rgb, full_masks=False, depth=frame.depth, scale=self.scale
        )
        if not instances:
            return []
        detections = detections_from_masks(
            ((i.class_name, i.score, i.mask) for i in instances),
            self.mapping,
            scale=instances[0].scale,
            areas=self.areas,
        )
        return _evidence_stage(detections, frame, self.depth_filter, self.arm_filter)


class OracleDetector:
    """Ground-truth instance masks from the simulated camera, then the same pose pipeline.

    Args:
        class_of: Instance name -> class name (``SimWorld.class_of``).
        mapping: The camera.
        depth_filter: Phantom rejection on frames with depth (None: off; true masks have
            no phantoms, but the stage is the same for both detectors).
        arm_filter: Rejection of detections on the robot (None: off; the same remark).
    """

    def __init__(
        self,
        class_of: Callable[[str], str],
        mapping: PinholeCamera,
        depth_filter: DepthFilter | None = None,
        arm_filter: ArmFilter | None = None,
    ) -> None:
        self.class_of = class_of
        self.mapping = mapping
        self.depth_filter = depth_filter
        self.arm_filter = arm_filter
        self.areas = areas_for(mapping)

    def detect(self, frame: Frame) -> list[Detection]:
        """Detections of every instance visible in the frame's ground-truth id image."""
        if frame.instance_ids is None:
            raise PerceptionError("oracle perception needs a camera that renders instance ids")
        ids = frame.instance_ids
        present = np.unique(ids[ids >= 0])
        detections = detections_from_masks(
            ((self.class_of(frame.instance_names[k]), 1.0, ids == k) for k in present),
            self.mapping,
            areas=self.areas,
        )
        return _evidence_stage(detections, frame, self.depth_filter, self.arm_filter)
