"""The building blocks of a catalog class: MuJoCo primitives in the object's resting pose.

Conventions (object frame) are those of :mod:`decograsp.objects.catalog`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Literal

import numpy as np
from numpy.typing import NDArray

Shape = Literal["box", "cylinder", "capsule", "ellipsoid", "sphere"]


class ObjectSet(StrEnum):
    """The two disjoint sets of classes."""

    train = "train"  # the paper's 7 policy-training classes (YCB)
    world = "world"  # the 21 classes perception learns and the policy never sees


HALF_PI = math.pi / 2


@dataclass(frozen=True)
class Part:
    """One primitive of an object.

    Attributes:
        shape: MuJoCo primitive type.
        size: MuJoCo half-sizes (see the module docstring), metres.
        pos: Centre of the primitive in the object frame, metres.
        euler: Orientation of the primitive in the object frame, radians, applied as
            intrinsic x-y-z rotations (MuJoCo's default ``eulerseq="xyz"``).
        rgba: Colour of this part; ``None`` uses the class colour.

    """

    shape: Shape
    size: tuple[float, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    euler: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rgba: tuple[float, float, float, float] | None = None

    def volume(self) -> float:
        """Volume of the primitive in cubic metres (used to spread the class mass)."""
        s = self.size
        if self.shape == "box":
            return 8.0 * s[0] * s[1] * s[2]
        if self.shape == "cylinder":
            return math.pi * s[0] ** 2 * 2.0 * s[1]
        if self.shape == "capsule":
            return math.pi * s[0] ** 2 * 2.0 * s[1] + 4.0 / 3.0 * math.pi * s[0] ** 3
        if self.shape == "ellipsoid":
            return 4.0 / 3.0 * math.pi * s[0] * s[1] * s[2]
        return 4.0 / 3.0 * math.pi * s[0] ** 3

    def rotation(self) -> NDArray[np.float64]:
        """The primitive's orientation in the object frame (MuJoCo's intrinsic x-y-z Euler)."""
        c = [math.cos(a) for a in self.euler]
        s = [math.sin(a) for a in self.euler]
        return (
            np.array([[1, 0, 0], [0, c[0], -s[0]], [0, s[0], c[0]]])
            @ np.array([[c[1], 0, s[1]], [0, 1, 0], [-s[1], 0, c[1]]])
            @ np.array([[c[2], -s[2], 0], [s[2], c[2], 0], [0, 0, 1]])
        )

    def hull_points(self, n: int = 48) -> NDArray[np.float64]:
        """Points of the primitive's surface, object frame (N, 3), whose convex hull is it.

        Exact for a box (its corners); curved surfaces are sampled with ``n`` points
        around (a cylinder's rims; a sphere's, ellipsoid's or capsule's caps on a
        latitude-longitude grid), so that any projection's silhouette is the hull of
        theirs to within a fraction of a percent.
        """
        s = self.size
        around = np.linspace(0, 2 * math.pi, n, endpoint=False)
        if self.shape == "box":
            signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
            local = signs * np.array(s[:3])
        elif self.shape == "cylinder":
            rim = np.stack([s[0] * np.cos(around), s[0] * np.sin(around)], axis=1)
            local = np.vstack([np.c_[rim, np.full(n, z)] for z in (-s[1], s[1])])
        else:
            lat = np.linspace(-math.pi / 2, math.pi / 2, n // 2 + 1)
            la, lo = np.meshgrid(lat, around)
            unit = np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], -1)
            unit = unit.reshape(-1, 3)
            if self.shape == "ellipsoid":
                local = unit * np.array(s[:3])
            elif self.shape == "capsule":
                local = np.vstack([unit * s[0] + [0, 0, z] for z in (-s[1], s[1])])
            else:
                local = unit * s[0]
        return local @ self.rotation().T + np.array(self.pos)

    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Axis-aligned bounds (lower, upper corners) of the primitive in the object frame."""
        R = self.rotation()
        size = self.size
        if self.shape == "box":
            half = np.abs(R) @ np.array(size[:3])
        elif self.shape in ("cylinder", "capsule"):
            r, h = size[0], size[1] + (size[0] if self.shape == "capsule" else 0.0)
            axis = np.abs(R[:, 2])
            half = axis * h + r * np.sqrt(np.clip(1 - axis**2, 0, 1))
        elif self.shape == "ellipsoid":
            half = np.sqrt((R**2) @ np.array(size[:3]) ** 2)
        else:
            half = np.full(3, size[0])
        centre = np.array(self.pos)
        return centre - half, centre + half


@dataclass(frozen=True)
class ObjectClass:
    """A class of objects in the catalog.

    Attributes:
        name: Class name, snake_case; also the Mask R-CNN label.
        set: ``"train"`` (the paper's 7 policy-training YCB classes) or ``"world"``.
        parts: The primitives, in the resting pose (see the module docstring).
        mass: Total mass in kg, spread over the parts by volume.
        rgba: Default colour.
        source: What the model imitates and where the dimensions come from.
        symmetric: True when the top view is round or square, so that its orientation is
            ambiguous for PCA (and irrelevant for the grasp).

    """

    name: str
    set: ObjectSet
    parts: tuple[Part, ...]
    mass: float
    rgba: tuple[float, float, float, float]
    source: str
    symmetric: bool = False

    def bounds(self) -> tuple[float, float, float]:
        """``(hx, hy, top)``: top-view half extents about the origin and the height, metres.

        Exact for the primitives' bounding boxes: layouts use them to keep footprints
        apart and to stack objects without initial penetration.
        """
        lows, highs = zip(*(p.bounds() for p in self.parts), strict=True)
        lo, hi = np.min(lows, axis=0), np.max(highs, axis=0)
        return (float(max(-lo[0], hi[0])), float(max(-lo[1], hi[1])), float(hi[2]))


def rgb(r: int, g: int, b: int) -> tuple[float, float, float, float]:
    """An opaque RGBA colour from 0-255 channels."""
    return (r / 255.0, g / 255.0, b / 255.0, 1.0)


# Lying cylinders have their axis along the object's x: rotate the part's z onto x.
ALONG_X = (0.0, HALF_PI, 0.0)


def lying(deg: float) -> tuple[float, float, float]:
    """Euler angles of a lying cylinder or capsule whose axis is ``deg`` degrees from x."""
    t = math.radians(deg)
    return (-HALF_PI, HALF_PI - t, 0.0)


def turned(deg: float) -> tuple[float, float, float]:
    """Euler angles of a part turned ``deg`` degrees about the vertical."""
    return (0.0, 0.0, math.radians(deg))
