"""How a moving object slides: the motion paths of the moving layout.

A path gives the object's planar velocity at each moment (:class:`~decograsp.sim.world.MotionPath`);
the world drives the object along it. Paths bounce off the edges of the layout region, so a
sliding object stays in view and in reach.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from decograsp.sim.scene import REGION


class PathKind(StrEnum):
    """Paths of a moving object."""

    straight = "straight"
    circular = "circular"
    random = "random"


EDGE = REGION - 0.06  # m: where a sliding object bounces back toward the middle


@dataclass
class StraightPath:
    """Constant speed along a heading, bouncing off the region's edges.

    Mutable: the path remembers the walls it bounced off (one path per trial).
    """

    speed: float
    heading: float
    mirror: list[float] = field(default_factory=lambda: [1.0, 1.0], repr=False)

    def velocity(self, t: float, xy: NDArray[np.float64]) -> tuple[float, float]:
        """See :class:`~decograsp.sim.world.MotionPath`."""
        vx, vy = self.speed * math.cos(self.heading), self.speed * math.sin(self.heading)
        return _bounce(self.mirror, xy, vx, vy)


@dataclass(frozen=True)
class CircularPath:
    """Constant speed around a circle (counter-clockwise for positive speed)."""

    speed: float
    centre: tuple[float, float]
    radius: float

    def velocity(self, t: float, xy: NDArray[np.float64]) -> tuple[float, float]:
        """Tangential velocity with a radial correction that holds the object on the circle."""
        dx, dy = xy[0] - self.centre[0], xy[1] - self.centre[1]
        r = math.hypot(dx, dy) or 1e-9
        tx, ty = -dy / r, dx / r
        radial = (self.radius - r) * 2.0  # pull back onto the circle (1/s)
        return self.speed * tx + radial * dx / r, self.speed * ty + radial * dy / r


@dataclass
class RandomPath:
    """Piecewise-straight wandering: a new seeded heading every ``segment`` seconds.

    Bounces off the region's edges like :class:`StraightPath` (and is mutable like it).
    """

    speed: float
    headings: tuple[float, ...]
    segment: float = 1.0
    mirror: list[float] = field(default_factory=lambda: [1.0, 1.0], repr=False)

    def velocity(self, t: float, xy: NDArray[np.float64]) -> tuple[float, float]:
        """See :class:`~decograsp.sim.world.MotionPath`."""
        h = self.headings[min(int(t / self.segment), len(self.headings) - 1)]
        return _bounce(self.mirror, xy, self.speed * math.cos(h), self.speed * math.sin(h))


def _bounce(
    mirror: list[float], xy: NDArray[np.float64], vx: float, vy: float
) -> tuple[float, float]:
    """``(vx, vy)`` mirrored at every wall hit so far; ``mirror`` is updated in place.

    A wall flips its axis's sign for good - a real bounce. (Flipping the velocity only
    while the object is beyond the wall would pin it there, jittering: an object that
    reached the edge would stand still, which makes fast objects easy to grasp.)
    """
    vx, vy = mirror[0] * vx, mirror[1] * vy
    if (xy[0] > EDGE and vx > 0) or (xy[0] < -EDGE and vx < 0):
        mirror[0], vx = -mirror[0], -vx
    if (xy[1] > EDGE and vy > 0) or (xy[1] < -EDGE and vy < 0):
        mirror[1], vy = -mirror[1], -vy
    return vx, vy
