"""Depth evidence for detections: a mask with nothing standing above the table is a phantom.

A colour-only segmenter can fire on a patch of bare table (a shadow, a stain, a
reflection). A depth image aligned to the colour image
settles it: back-project each of the mask's pixels with its depth (the camera's intrinsics),
move the point to the table frame (``T_table_camera``) and read its height ``z``. A real
object has pixels at its top's height; a phantom's pixels lie on the table plane.

Robust height: the ``HEIGHT_PERCENTILE``-th percentile of the heights of the mask's valid
pixels, not the maximum (one flying pixel at a depth edge would make any phantom tall) nor
the median (a mask that spills onto the table around a low object, or an object seen partly
from the side, has many pixels at the table's height).

Threshold ``MIN_HEIGHT`` = 1 cm, because:

- the lowest object of the catalog stands 2.35 cm (remote_control); lying on its side the
  thinnest is 1.55 cm (screwdriver): 1 cm is well below every real object's top;
- the simulated depth is exact (planar depth from MuJoCo, < 0.2 mm off the catalog); a
  RealSense D4xx at the cell's ~1 m has an RMS depth noise of about 2-3 mm (subpixel 0.08,
  848x480) plus a few mm of plane error from the calibration, so a bare table's 90th
  percentile stays near 4-5 mm: 1 cm is about twice that.

No evidence, no verdict: holes (0 or NaN, what a RealSense gives on black, shiny or
too-near surfaces) are ignored, and a mask with fewer than ``MIN_VALID_PIXELS`` valid
pixels is kept as it is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from decograsp.cameras.model import PinholeCamera
from decograsp.errors import PerceptionError
from decograsp.types import Detection

MIN_HEIGHT = 0.010  # m; see the module docstring
HEIGHT_PERCENTILE = 90.0
MIN_VALID_PIXELS = 20  # image pixels with depth; pose.MIN_PIXELS is the same for a pose


def image_pixels(
    mask: NDArray[np.bool_], scale: tuple[float, float], shape: tuple[int, int]
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """``(rows, cols)`` of the image pixels (``shape`` = (H, W)) at the mask pixels' centres.

    ``scale``: image pixels per mask pixel along (u, v), as for
    :func:`~decograsp.perception.pose.pca_pose`; each mask pixel maps to the nearest image
    pixel of its centre, as the bilinear resize of the masks places it.
    """
    rows, cols = np.nonzero(np.asarray(mask, dtype=bool))
    sx, sy = scale
    us = np.clip(np.rint((cols + 0.5) * sx - 0.5), 0, shape[1] - 1).astype(np.intp)
    vs = np.clip(np.rint((rows + 0.5) * sy - 0.5), 0, shape[0] - 1).astype(np.intp)
    return vs, us


def mask_heights(
    mask: NDArray[np.bool_],
    depth: NDArray[np.floating],
    camera: PinholeCamera,
    scale: tuple[float, float] = (1.0, 1.0),
) -> NDArray[np.float64]:
    """Heights above the table plane (metres) of the mask's pixels that have depth.

    Args:
        mask: Boolean mask, at the depth image's resolution or ``scale`` coarser.
        depth: (H, W) metres along the optical axis, aligned to the colour image; 0 or
            NaN is a hole.
        camera: Intrinsics (of the colour image) and ``T_table_camera``.
        scale: Image pixels per mask pixel along (u, v), as for
            :func:`~decograsp.perception.pose.pca_pose`; each mask pixel reads the depth
            at its centre (nearest image pixel).

    Raises:
        PerceptionError: the depth image is not the camera's image size.
    """
    k = camera.intrinsics
    depth = _checked(depth, camera)
    vs, us = image_pixels(mask, scale, (k.height, k.width))
    z = depth[vs, us].astype(np.float64)
    valid = np.isfinite(z) & (z > 0)
    return _back_project(us[valid], vs[valid], z[valid], camera)[:, 2]


def _checked(depth: NDArray[np.floating], camera: PinholeCamera) -> NDArray[np.floating]:
    k = camera.intrinsics
    depth = np.asarray(depth)
    if depth.shape != (k.height, k.width):
        raise PerceptionError(
            f"depth image {depth.shape} is not the camera's {(k.height, k.width)}"
        )
    return depth


def _back_project(
    us: NDArray[np.integer], vs: NDArray[np.integer], z: NDArray[np.float64], camera: PinholeCamera
) -> NDArray[np.float64]:
    """Table-frame points ``(..., 3)`` of pixels ``(us, vs)`` at depths ``z``."""
    k = camera.intrinsics
    pc = np.stack([(us - k.cx) / k.fx * z, (vs - k.cy) / k.fy * z, z], axis=-1)
    R, t = camera.T_table_camera[:3, :3], camera.T_table_camera[:3, 3]
    return pc @ R.T + t


def table_points(
    depth: NDArray[np.floating],
    camera: PinholeCamera,
    window: tuple[slice, slice] = (slice(None), slice(None)),
) -> NDArray[np.float64]:
    """Table-frame points ``(h, w, 3)`` of the depth image's pixels in ``window``.

    ``window``: (rows, cols) slices of the image; holes (0 or NaN) are NaN points.

    Raises:
        PerceptionError: the depth image is not the camera's image size.
    """
    k = camera.intrinsics
    z = _checked(depth, camera)[window].astype(np.float64)
    z[~(np.isfinite(z) & (z > 0))] = np.nan
    vs, us = np.meshgrid(
        np.arange(k.height)[window[0]], np.arange(k.width)[window[1]], indexing="ij"
    )
    return _back_project(us, vs, z, camera)


def mask_height(
    mask: NDArray[np.bool_],
    depth: NDArray[np.floating],
    camera: PinholeCamera,
    scale: tuple[float, float] = (1.0, 1.0),
    min_valid: int = MIN_VALID_PIXELS,
) -> float | None:
    """Robust height of what the mask covers (see the module docstring), or None.

    None when fewer than ``min_valid`` of the mask's pixels have depth: no evidence.
    """
    h = mask_heights(mask, depth, camera, scale)
    if len(h) < min_valid:
        return None
    return float(np.percentile(h, HEIGHT_PERCENTILE))


@dataclass(frozen=True)
class DepthFilter:
    """Rejects detections whose mask has no height above the table (phantoms).

    Attributes:
        camera: The colour camera's model; the depth must be aligned to its images.
        min_height: A robust height below this is the table itself, metres.
        min_valid: Fewer pixels with depth than this: keep the detection (no evidence).
    """

    camera: PinholeCamera
    min_height: float = MIN_HEIGHT
    min_valid: int = MIN_VALID_PIXELS

    def is_phantom(
        self,
        mask: NDArray[np.bool_],
        depth: NDArray[np.floating],
        scale: tuple[float, float] = (1.0, 1.0),
    ) -> bool:
        """True when the mask has enough depth and none of it stands above the table."""
        h = mask_height(mask, depth, self.camera, scale, self.min_valid)
        return h is not None and h < self.min_height

    def split(
        self, detections: list[Detection], depth: NDArray[np.floating]
    ) -> tuple[list[Detection], list[Detection]]:
        """``(kept, phantoms)``; a detection without a mask or a verdict is kept."""
        kept, phantoms = [], []
        for d in detections:
            phantom = d.mask is not None and self.is_phantom(d.mask, depth, d.mask_scale)
            (phantoms if phantom else kept).append(d)
        return kept, phantoms

    def __call__(self, detections: list[Detection], depth: NDArray[np.floating]) -> list[Detection]:
        """The detections that are not phantoms, in their order."""
        return self.split(detections, depth)[0]
