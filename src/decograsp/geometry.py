"""Planar angles and rotations: the maths every frame transform of decograsp shares.

Angles of objects and of the parallel jaws are symmetric under a half turn
(:func:`wrap_half_turn`); tool orientations are "pointing straight down, jaw faces at a
yaw" (:func:`down_rotation`, the simulator's and the UR5 adapter's convention); the UR
controller speaks axis-angle (:func:`rotvec_to_matrix`, :func:`matrix_to_rotvec`); planar
convex hulls (:func:`convex_hull`) serve a mask's rectangle and an object's silhouette, and
a mask's dilation on the pixel grid (:func:`dilate`) the depth holes and the fingers'
landing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray


def wrap_half_turn(theta: float) -> float:
    """Wrap an angle to [-pi/2, pi/2): orientations of lines and parallel jaws."""
    return (theta + math.pi / 2) % math.pi - math.pi / 2


def wrap_full_turn(theta: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (theta + math.pi) % (2 * math.pi) - math.pi


def rotvec_to_matrix(rv: Sequence[float]) -> NDArray[np.float64]:
    """Rotation matrix of an axis-angle vector (Rodrigues' formula)."""
    v = np.asarray(rv, dtype=np.float64)
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.eye(3)
    k = v / angle
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


def matrix_to_rotvec(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """Axis-angle vector of a rotation matrix (angle in [0, pi])."""
    r = np.asarray(r, dtype=np.float64)
    cos = max(-1.0, min(1.0, (np.trace(r) - 1) / 2))
    angle = math.acos(cos)
    if angle < 1e-9:
        return np.zeros(3)
    if math.pi - angle < 1e-6:  # near a half turn: take the axis from the symmetric part
        axis = np.sqrt(np.maximum((np.diag(r) + 1) / 2, 0.0))
        # Signs: fix the largest component positive, the others from the off-diagonals.
        i = int(np.argmax(axis))
        for j in range(3):
            if j != i:
                axis[j] = math.copysign(axis[j], r[i, j] + r[j, i])
        return axis / np.linalg.norm(axis) * angle
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return w / (2 * math.sin(angle)) * angle


def down_rotation(yaw: float) -> NDArray[np.float64]:
    """Tool orientation pointing straight down with its jaw faces at ``yaw`` (table frame).

    Columns: x = y cross z (the closing direction), y along the jaw faces at ``yaw``
    (theta_r), z along the approach (table -z). The simulator uses the same convention.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    return np.column_stack([(-s, c, 0.0), (c, s, 0.0), (0.0, 0.0, -1.0)])


def tool_yaw(xmat: NDArray[np.float64]) -> float:
    """Yaw of the jaw faces (the tool y axis) in the table plane, radians in [-pi, pi)."""
    rot = np.asarray(xmat).reshape(3, 3)
    return math.atan2(rot[1, 1], rot[0, 1])


def convex_hull(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """The convex hull of planar points (N, 2), counter-clockwise for y up (monotone chain)."""
    pts = np.unique(np.asarray(points, dtype=np.float64), axis=0)  # sorted, unique
    if len(pts) < 3:
        return pts

    def cross(o: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    lower: list[NDArray[np.float64]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[NDArray[np.float64]] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def dilate(mask: NDArray[np.bool_], pixels: int) -> NDArray[np.bool_]:
    """``mask`` grown by ``pixels`` steps of its 4-neighbours (a diamond), as a new array."""
    out = np.asarray(mask, dtype=bool).copy()
    for _ in range(pixels):
        grown = out.copy()
        grown[1:] |= out[:-1]
        grown[:-1] |= out[1:]
        grown[:, 1:] |= out[:, :-1]
        grown[:, :-1] |= out[:, 1:]
        out = grown
    return out
