"""Where the jaws close: the grasp height and a free landing for the fingers, from depth.

The paper closes the jaws at one height above the table (``GRASP_Z``), wherever the object
is. With the depth image of the look that chose the target (aligned to its colour image,
:attr:`~decograsp.types.Frame.depth`) the planner reads the heights around a grasp in the
table frame (:func:`~decograsp.perception.depth.table_points`) instead:

- ``top``: the target's top near the grasp line (its mask's pixels within the pads' width
  of the line the jaws close along), the 90th percentile of their heights;
- ``floor``: under each open finger's footprint, the highest thing that is not the target
  (the 90th percentile: a neighbour under a tenth of the footprint counts, flying pixels
  at depth edges and the sensor's noise do not);
- ``body``: under the gripper body's underside, the highest thing, the target included;
- ``base``: what the target stands on, the 25th percentile of the heights in a ring just
  outside its mask (the table, or the neighbour it lies on).

The jaws open only as wide as the target needs across them (its mask's extent between the
pads, plus ``OPENING_MARGIN`` a side), so that in a cluster the fingers land beside the
target rather than on its neighbours; the footprints are checked at that opening. The
pads' centre goes to the target's middle, ``(base + top) / 2``, raised until the pads
clear the floor and the body clears what is under it by ``CLEARANCE``, and never below
``GRASP_Z``. The landing is free when the pads then still reach ``MIN_GRIP`` below the
target's top and their centre is at most ``ABOVE_MIDDLE`` above its middle: jaws closing
above the widest part of a round object squeeze it out. So an object lying on a neighbour
or on its side is gripped where it is, a tall one at its middle, and no finger lands on a
neighbour.

Candidates (:data:`VARIANTS`): the aimed grasp first, then small yaw changes, shifts along
the target's main axis, other heights, and the other axis for a near-square target; the
first free one is taken, skipping the variants already tried on this object (the failure
memory, :mod:`decograsp.loop.memory`). A target with no free variant is taken last, and
then grasped at the highest height where the pads still grip it, pushing what is in the
way, as the paper's grasp would. Without depth evidence the aimed grasp is taken at
``GRASP_Z``, as in the paper. Points higher than the pads at hover height are the robot
itself (nothing on the table reaches them) and are ignored, as are depth holes.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from decograsp.cameras.model import PinholeCamera
from decograsp.geometry import dilate
from decograsp.perception.depth import MIN_VALID_PIXELS, image_pixels, table_points
from decograsp.robots.base import GRASP_Z, HOVER_Z, JawGeometry
from decograsp.types import Detection, ObjectPose

CLEARANCE = 0.003  # m between the pads (or the body) and what they pass over
CONTACT_MARGIN = 0.01  # m above the first touch possible where the descent turns gentle
MIN_GRIP = 0.010  # m of the target's side the pads must cover below its top
ABOVE_MIDDLE = 0.012  # m the pads' centre may be above the target's middle (3 mm of pad below it)
BASE_PERCENTILE = 25.0
RING = (3, 10)  # pixels: the ring around the mask whose heights give the base
MARGIN = 0.004  # m added to every side of a footprint: aim and calibration error
OPENING_MARGIN = 0.012  # m between each open pad and the target's side: aim and mask error
MIN_OPENING = 0.030  # m: the narrowest opening a grasp descends with
TOP_PERCENTILE = 90.0
FLOOR_PERCENTILE = 90.0
MIN_POINTS = 5  # fewer points under a footprint than this: nothing there (holes)
OWN_DILATION = 2  # pixels: the target's mask edge is blurred by the mask head's resize


@dataclass(frozen=True)
class Variant:
    """A change to the aimed grasp.

    Attributes:
        dyaw: Added to the jaw yaw, radians.
        shift: Along the target's main axis (the jaw faces' direction), metres.
        dz: Added to the planned height (kept within what the landing allows), metres.
        other_axis: Only for a near-square target (its axis is a coin toss).
    """

    dyaw: float = 0.0
    shift: float = 0.0
    dz: float = 0.0
    other_axis: bool = False


_DEG = math.pi / 180
VARIANTS: tuple[Variant, ...] = (
    Variant(),
    Variant(dyaw=10 * _DEG),
    Variant(shift=0.01),
    Variant(dz=-0.01),
    Variant(dyaw=-10 * _DEG),
    Variant(shift=-0.01),
    Variant(dz=0.01),
    Variant(dyaw=90 * _DEG, other_axis=True),
    Variant(dyaw=20 * _DEG),
    Variant(dyaw=-20 * _DEG),
    Variant(shift=0.02),
    Variant(shift=-0.02),
)


@dataclass(frozen=True)
class GraspPlan:
    """One grasp, ready for :meth:`~decograsp.robots.base.Robot.grasp`.

    Attributes:
        pose: Where the TCP closes the jaws: x, y and the jaw yaw (table frame).
        z: The TCP's height there, metres.
        variant: Index into :data:`VARIANTS`.
        opening: The gap between the pads for the descent; None: fully open.
        free: The landing check passed (True where nothing could be checked).
        top: The target's top height near the grasp line; None without depth evidence.
        floor: The highest obstacle under either finger; None without depth evidence.
        base: What the target stands on; None without depth evidence.
        contact: The TCP height below which a finger could first touch the target's top
            or what lies under the fingers, plus a margin: the descent is gentle from
            there (:func:`~decograsp.robots.base.grasp_legs`); None without depth evidence.
    """

    pose: ObjectPose
    z: float
    variant: int
    opening: float | None = None
    free: bool = True
    top: float | None = None
    floor: float | None = None
    base: float | None = None
    contact: float | None = None


@dataclass(frozen=True)
class _Scene:
    """The table-frame points around a grasp, and which of them are the target."""

    points: NDArray[np.float64]  # (n, 3), valid and below the robot only
    own: NDArray[np.bool_]  # (n,) the target's mask
    near_own: NDArray[np.bool_]  # (n,) the mask grown by OWN_DILATION pixels
    base: float  # what the target stands on, metres


def _percentile(heights: NDArray[np.float64], q: float, least: int) -> float | None:
    return float(np.percentile(heights, q)) if len(heights) >= least else None


@dataclass(frozen=True)
class LandingPlanner:
    """Plans grasps on the depth image of the look that chose the target.

    Attributes:
        camera: The colour camera's model; depth is aligned to its images.
        jaws: The open gripper's shape (:attr:`~decograsp.robots.base.Robot.jaws`).
        height: Choose the grasp height from depth; False: the paper's ``GRASP_Z``.
        landing: Check the fingers' landing and try the variants; False: the aimed grasp
            (or, on a retry, the next untried variant) whatever is under the fingers.
    """

    camera: PinholeCamera
    jaws: JawGeometry = field(default_factory=JawGeometry)
    height: bool = True
    landing: bool = True

    def plan(
        self,
        aim: ObjectPose,
        target: Detection,
        depth: NDArray[np.floating] | None,
        tried: Collection[int] = (),
    ) -> GraspPlan:
        """The first free, untried variant of the grasp at ``aim`` on ``target``.

        ``depth``: the image ``target`` was detected in (None: no check, ``GRASP_Z``).
        With every variant blocked, the least blocked one, marked not free.
        """
        order = [
            i
            for i, v in enumerate(VARIANTS)
            if i not in tried and (target.ambiguous or not v.other_axis)
        ] or [0]
        scene = None if depth is None or target.mask is None else self._scene(aim, target, depth)
        if scene is None or not (self.landing or self.height):
            return self._unchecked(aim, order)
        best: tuple[float, GraspPlan] | None = None
        for i in order if self.landing else order[:1]:
            plan, excess = self._check(scene, aim, i)
            if plan is None:  # no depth under the target
                return self._unchecked(aim, order)
            if excess <= 0 or not self.landing:
                return plan
            if best is None or excess < best[0]:
                best = (excess, plan)
        assert best is not None
        return best[1]

    def is_free(self, target: Detection, depth: NDArray[np.floating] | None) -> bool:
        """Whether some variant of a grasp at ``target``'s own pose lands free."""
        return not self.landing or self.plan(target.pose, target, depth).free

    # --------------------------------------------------------------------- internals
    def _unchecked(self, aim: ObjectPose, order: list[int]) -> GraspPlan:
        """The first variant of ``order`` that differs at ``GRASP_Z`` (none goes lower)."""
        index = next((i for i in order if VARIANTS[i].dz >= 0), order[0])
        v = VARIANTS[index]
        return GraspPlan(self._pose(aim, v), GRASP_Z + max(v.dz, 0.0), index)

    @staticmethod
    def _pose(aim: ObjectPose, v: Variant) -> ObjectPose:
        c, s = math.cos(aim.theta), math.sin(aim.theta)
        return ObjectPose(aim.x + v.shift * c, aim.y + v.shift * s, aim.theta + v.dyaw)

    def _scene(
        self, aim: ObjectPose, target: Detection, depth: NDArray[np.floating]
    ) -> _Scene | None:
        k = self.camera.intrinsics
        j = self.jaws
        reach = j.opening / 2 + j.finger_thickness + max(abs(v.shift) for v in VARIANTS)
        radius = 1.3 * (reach + MARGIN) / self.camera.metres_per_pixel(0.0)  # 1.3: parallax
        ((u, v),) = self.camera.project([[aim.x, aim.y, 0.0]])
        rows = slice(max(0, int(v - radius)), min(k.height, int(v + radius) + 1))
        cols = slice(max(0, int(u - radius)), min(k.width, int(u + radius) + 1))
        if rows.start >= rows.stop or cols.start >= cols.stop:
            return None
        assert target.mask is not None
        vs, us = image_pixels(target.mask, target.mask_scale, (k.height, k.width))
        own = np.zeros((k.height, k.width), dtype=bool)
        own[vs, us] = True
        own = own[rows, cols]
        points = table_points(depth, self.camera, (rows, cols))
        keep = np.isfinite(points[..., 2]) & (points[..., 2] < HOVER_Z - j.pad_half_height)
        ring = dilate(own, RING[1]) & ~dilate(own, RING[0]) & keep
        base = _percentile(points[..., 2][ring], BASE_PERCENTILE, MIN_POINTS) or 0.0
        return _Scene(points[keep], own[keep], dilate(own, OWN_DILATION)[keep], max(base, 0.0))

    def _check(self, scene: _Scene, aim: ObjectPose, index: int) -> tuple[GraspPlan | None, float]:
        """The plan of variant ``index`` and by how much it is blocked (<= 0: free)."""
        j, v = self.jaws, VARIANTS[index]
        pose = self._pose(aim, v)
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        rel = scene.points[:, :2] - (pose.x, pose.y)
        along = rel @ (c, s)  # the jaw faces' direction
        across = rel @ (-s, c)  # the closing direction
        z = scene.points[:, 2]
        band = np.abs(along) <= j.finger_width / 2 + MARGIN
        top = _percentile(z[scene.own & band], TOP_PERCENTILE, MIN_VALID_PIXELS)
        if top is None:
            top = _percentile(z[scene.own], TOP_PERCENTILE, MIN_VALID_PIXELS)
        if top is None:
            return None, 0.0
        half = self._half_opening(np.abs(across[scene.own & band]))
        inner, outer = half - MARGIN, half + j.finger_thickness + MARGIN
        floors = []
        for side in (1.0, -1.0):
            under = band & ~scene.near_own & (side * across >= inner) & (side * across <= outer)
            floors.append(_percentile(z[under], FLOOR_PERCENTILE, MIN_POINTS) or 0.0)
        floor = max(0.0, *floors)
        bx, by = j.body_half_size
        body = (np.abs(across) <= bx + MARGIN) & (np.abs(along) <= by + MARGIN)
        body_top = _percentile(z[body], FLOOR_PERCENTILE, MIN_POINTS) or 0.0
        low = max(
            GRASP_Z,
            floor + j.pad_half_height + CLEARANCE,
            body_top - j.body_height + CLEARANCE,
        )
        middle = (min(scene.base, top) + top) / 2
        # The paper's height is always allowed: the pads cannot go lower.
        high = max(GRASP_Z, min(top + j.pad_half_height - MIN_GRIP, middle + ABOVE_MIDDLE))
        # Blocked (low > high): at the highest that still grips, pushing what is in the way.
        z_grasp = min(max(low, middle + v.dz), high) if self.height else GRASP_Z + max(v.dz, 0.0)
        excess = max(low - high, low - z_grasp)
        opening = 2 * half if self.landing else None
        contact = max(top, floor) + j.pad_half_height + CONTACT_MARGIN
        plan = GraspPlan(
            pose, z_grasp, index, opening, excess <= 0, top, floor, scene.base, contact
        )
        return plan, excess

    def _half_opening(self, across: NDArray[np.float64]) -> float:
        """Half the opening that clears the target's pixels ``across`` the jaws by the margin.

        The 98th percentile ignores a few flying pixels at the mask's edge; without the
        landing check (or enough pixels) the jaws open fully, as the paper's.
        """
        full = self.jaws.opening / 2
        if not self.landing or len(across) < MIN_POINTS:
            return full
        return min(max(float(np.percentile(across, 98.0)) + OPENING_MARGIN, MIN_OPENING / 2), full)
