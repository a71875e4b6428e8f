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

from decograsp.geometry import down_rotation, matrix_to_rotvec, rotvec_to_matrix, wrap_half_turn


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

    def twist(self, vx: float, vy: float, vz: float, vyaw: float) -> list[float]:
        """ur_rtde tool speed ``[vx, vy, vz, wx, wy, wz]`` (base frame) of a table-frame one.

        ``vyaw`` turns the jaws about the table's z axis (the tool points down).
        """
        r = self._r()
        v, w = r @ np.array([vx, vy, vz]), r @ np.array([0.0, 0.0, vyaw])
        return [float(x) for x in (*v, *w)]

    def table_pose(self, pose: Sequence[float]) -> tuple[float, float, float, float]:
        """Table-frame ``(x, y, z, yaw)`` of a ur_rtde base-frame TCP pose (tool down)."""
        r = self._r()
        p = r.T @ (np.asarray(pose[:3], dtype=np.float64) - np.asarray(self.translation))
        tool = r.T @ rotvec_to_matrix(pose[3:6])
        jaw_face = tool[:, 1]  # the tool's y axis in the table frame
        yaw = wrap_half_turn(math.atan2(jaw_face[1], jaw_face[0]))
        return float(p[0]), float(p[1]), float(p[2]), yaw
