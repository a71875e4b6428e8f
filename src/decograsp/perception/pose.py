"""Object pose from a mask by PCA, exactly as the paper (section III-A-2).

The centre is the mean of the mask's pixels; the covariance of the residuals is
eigen-decomposed; the eigenvector of the largest eigenvalue is the main axis and gives
theta. (The paper projects the residuals onto that eigenvector, ``M = Res a1 a1^T + c``,
and takes the angle of the line through two points of ``M``: that line *is* the
eigenvector's direction, so we read the angle from the eigenvector directly.)

Angle convention: theta is measured in the image against the horizontal u axis,
counter-clockwise as seen on screen (i.e. with the image's v axis pointing down, a
line rising to the right has positive theta), wrapped to [-pi/2, pi/2). With the overhead
camera this is the same sense as the table frame's yaw.

Flags instead of NaN:

- ``ambiguous``: the two eigenvalues are close (ratio above ``AMBIGUOUS_RATIO``: round or
  square objects). Fallback: theta is the orientation of the mask's minimum-area
  rectangle, which aligns the jaws with a square's faces (and is harmless for a disc).
- ``thin``: the mask is less than about a pixel wide (a line): centre and angle are
  defined, but it is probably not a real object.
- ``on_border``: the mask touches the image border: the object may be cut off, its
  centre biased.

Masks with fewer than ``MIN_PIXELS`` pixels give no pose at all (``None``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from decograsp.geometry import convex_hull, wrap_half_turn

MIN_PIXELS = 20
AMBIGUOUS_RATIO = 0.8  # lambda2 / lambda1 above this: orientation ambiguous
THIN_EIGENVALUE = 0.25  # px^2; a 1-px-wide line has lambda2 = 1/12


@dataclass(frozen=True)
class PixelPose:
    """Pose of a mask in the image.

    Attributes:
        u: Centre column, pixels.
        v: Centre row, pixels.
        theta: Main-axis angle (see the module docstring), radians in [-pi/2, pi/2).
        eigenvalues: ``(lambda1, lambda2)`` of the pixel covariance, lambda1 >= lambda2, px^2.
        n_pixels: Mask area m, image pixels.
        ambiguous: Orientation ambiguous (round or square); theta is the fallback.
        thin: Mask about one pixel wide.
        on_border: Mask touches the image border.
    """

    u: float
    v: float
    theta: float
    eigenvalues: tuple[float, float]
    n_pixels: int
    ambiguous: bool
    thin: bool
    on_border: bool

    @property
    def elongation(self) -> float:
        """``lambda1 / lambda2`` (inf for a line): how well theta is defined."""
        l1, l2 = self.eigenvalues
        return math.inf if l2 <= 0 else l1 / l2


def _min_area_rect_angle(us: NDArray[np.float64], vs: NDArray[np.float64]) -> float:
    """Angle (same convention as theta) of an edge of the minimum-area bounding rectangle."""
    pts = np.unique(np.stack([us, -vs], axis=1), axis=0)
    hull = convex_hull(pts)
    best, best_angle = math.inf, 0.0
    for i in range(len(hull)):
        edge = hull[(i + 1) % len(hull)] - hull[i]
        angle = math.atan2(edge[1], edge[0])
        c, s = math.cos(angle), math.sin(angle)
        rot = hull @ np.array([[c, -s], [s, c]])
        area = float(np.ptp(rot[:, 0]) * np.ptp(rot[:, 1]))
        if area < best - 1e-9:
            best, best_angle = area, angle
    return wrap_half_turn(best_angle)


def pca_pose(mask: NDArray[np.bool_], scale: tuple[float, float] = (1.0, 1.0)) -> PixelPose | None:
    """PCA pose of a boolean (H, W) mask, or ``None`` if it has too few pixels.

    Args:
        mask: The instance mask.
        scale: Image pixels per mask pixel along (u, v), for a mask kept at a lower
            resolution than the image (the segmenter's working resolution). Pixel centres
            are mapped as the bilinear resize does (``(i + 0.5) * s - 0.5``) before the
            statistics, so the pose, eigenvalues and area are in image pixels and exact
            for anisotropic scales too.
    """
    mask = np.asarray(mask, dtype=bool)
    rows, cols = np.nonzero(mask)
    sx, sy = scale
    area = len(cols) * sx * sy
    if area < MIN_PIXELS:
        return None
    n = len(cols)
    us = (cols + 0.5) * sx - 0.5 if sx != 1.0 else cols.astype(np.float64)
    vs = (rows + 0.5) * sy - 0.5 if sy != 1.0 else rows.astype(np.float64)
    # y-up coordinates, so that angles read counter-clockwise on screen.
    pts = np.stack([us, -vs], axis=1)
    c = pts.mean(axis=0)
    res = pts - c
    cov = res.T @ res / n
    evals, evecs = np.linalg.eigh(cov)  # ascending
    l1, l2 = float(evals[1]), float(max(evals[0], 0.0))
    a1 = evecs[:, 1]
    theta = wrap_half_turn(math.atan2(a1[1], a1[0]))
    ambiguous = l1 <= 0 or l2 / l1 > AMBIGUOUS_RATIO
    if ambiguous and l1 > 0:
        theta = _min_area_rect_angle(us, vs)
    h, w = mask.shape
    on_border = bool(
        cols.min() == 0 or rows.min() == 0 or cols.max() == w - 1 or rows.max() == h - 1
    )
    return PixelPose(
        u=float(c[0]),
        v=float(-c[1]),
        theta=theta,
        eigenvalues=(l1, l2),
        n_pixels=round(area),
        ambiguous=bool(ambiguous),
        thin=l2 < THIN_EIGENVALUE,
        on_border=on_border,
    )
