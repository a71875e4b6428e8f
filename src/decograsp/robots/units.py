"""Unit and frame conversions at the hardware edges, each in one named function.

Inside decograsp everything is SI in the table frame (see :mod:`decograsp.types`). The
vendors speak otherwise: the OnRobot Compute Box takes RG2 widths in 0.1 mm and forces in
0.1 N; ur_rtde takes and returns TCP poses in the robot *base* frame as
``[x, y, z, rx, ry, rz]`` (metres, axis-angle rotation vector in radians). These functions
are the only places where those units appear.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from decograsp.types import wrap_half_turn


def metres_to_rg2(width: float) -> int:
    """RG2 width register value (0.1 mm) of a width in metres, rounded."""
    return round(width * 10_000)


def rg2_to_metres(value: int) -> float:
    """Width in metres of an RG2 width register value (0.1 mm)."""
    return value / 10_000


def newtons_to_rg2(force: float) -> int:
    """RG2 force register value (0.1 N) of a force in newtons, rounded."""
    return round(force * 10)


def rg2_to_newtons(value: int) -> float:
    """Force in newtons of an RG2 force register value (0.1 N)."""
    return value / 10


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


@dataclass(frozen=True)
class BaseFromTable:
    """The rigid transform from the table frame to the robot base frame.

    ``T_base_table``: a point p in the table frame is ``R @ p + t`` in the base frame.
    The tool points down (its z axis along -z of the table), so a planar TCP pose
    ``(x, y, z, yaw)`` of the table frame is a full 6-D base-frame pose.

    Attributes:
        rotation: 3 x 3 rotation of the table frame in the base frame.
        translation: Table origin in the base frame, metres.
    """

    rotation: tuple[tuple[float, ...], ...]
    translation: tuple[float, float, float]

    @classmethod
    def planar(cls, x: float, y: float, z: float, yaw: float) -> BaseFromTable:
        """A table frame turned by ``yaw`` about z and shifted by (x, y, z) in the base."""
        c, s = math.cos(yaw), math.sin(yaw)
        return cls(((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)), (x, y, z))

    def _r(self) -> NDArray[np.float64]:
        return np.array(self.rotation, dtype=np.float64)

    def tcp_pose(self, x: float, y: float, z: float, yaw: float) -> list[float]:
        """ur_rtde pose ``[x, y, z, rx, ry, rz]`` (base frame) of a table-frame TCP target."""
        r = self._r()
        p = r @ np.array([x, y, z]) + np.asarray(self.translation)
        rv = matrix_to_rotvec(r @ down_rotation(yaw))
        return [float(v) for v in (*p, *rv)]

    def table_pose(self, pose: Sequence[float]) -> tuple[float, float, float, float]:
        """Table-frame ``(x, y, z, yaw)`` of a ur_rtde base-frame TCP pose (tool down)."""
        r = self._r()
        p = r.T @ (np.asarray(pose[:3], dtype=np.float64) - np.asarray(self.translation))
        tool = r.T @ rotvec_to_matrix(pose[3:6])
        jaw_face = tool[:, 1]  # the tool's y axis in the table frame
        yaw = wrap_half_turn(math.atan2(jaw_face[1], jaw_face[0]))
        return float(p[0]), float(p[1]), float(p[2]), yaw
