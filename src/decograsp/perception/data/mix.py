"""Generator version 4's scene mix: the tables that clearing leaves behind, too.

Besides single objects, scattered tables and dense clusters (version 3's scenes, with the
arm at home, at the clear view or anywhere 15-40 cm up), the loop meets toppled and
stacked objects, bare and nearly bare tables, two objects touching, and the arm at hover
height partly over objects. Version 4 draws, from the image's own random stream:

=========== ===== ================================================================
mix         share what
=========== ===== ================================================================
aftermath   25 %  4-10 objects dropped by physics (:func:`decograsp.sim.layouts.aftermath`)
empty        5 %  a bare table: an image without annotations (a negative)
near_empty   5 %  1-2 scattered objects
touching    15 %  3-10 scattered objects, 1 or more pairs slid until they touch
single       5 %  one object
scattered   25 %  3-13 objects, not touching
cluster     20 %  a dense pile of 4-10
=========== ===== ================================================================

and the arm: home 30 %, the clear view 15 %, at hover height (``HOVER_Z`` +- 2 cm) over
an object or midway between two 35 % (over a random point of an empty table), and
anywhere above the table (version 3's draw) 20 %.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import NDArray

from decograsp.errors import UnreachableError
from decograsp.objects.catalog import get_class
from decograsp.robots.base import HOVER_Z
from decograsp.robots.safety import CartesianTarget
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim import layouts
from decograsp.sim.scene import REGION
from decograsp.sim.world import HOME_Q, VIEW_Q, Placement, SimWorld

MIX = {
    "aftermath": 0.25,
    "empty": 0.05,
    "near_empty": 0.05,
    "touching": 0.15,
    "single": 0.05,
    "scattered": 0.25,
    "cluster": 0.20,
}
ARM = {"home": 0.30, "clear_view": 0.15, "hover": 0.35, "above": 0.20}
HOVER_BAND = 0.02  # m: hover poses are HOVER_Z +- this (the loop's looks and approaches)
TOUCH_GAP = 0.0005  # m: a sliding object stops this far from its partner's surface
TOUCHING = 0.003  # m: closer than this (true geometry), a pair counts as touching
TOUCH_CHECK = 0.05  # m: geom distances are computed up to this
SLIDE_STEPS = 16  # bisection steps: 2**-16 of the slide (well under 0.1 mm)


def _choose(rng: np.random.Generator, shares: dict[str, float]) -> str:
    """One key of ``shares`` with its probability (one uniform draw)."""
    u, acc = rng.random(), 0.0
    for key, p in shares.items():
        acc += p
        if u < acc:
            return key
    return key  # rounding of the shares' sum: the last one


def draw_mix(rng: np.random.Generator) -> str:
    """The layout family of one v4 image (a key of :data:`MIX`)."""
    return _choose(rng, MIX)


def sample_layout(
    world: SimWorld, rng: np.random.Generator, mix: str
) -> tuple[layouts.Layout, dict[str, object]]:
    """Sample a layout of family ``mix``; return it and what the record keeps of it.

    Raises:
        LayoutError: an unlucky draw (the caller falls back, as for v3).
    """
    if mix == "aftermath":  # runs the drop: the world holds the settled pile after
        return layouts.aftermath(world, rng), {}
    if mix == "empty":
        return layouts.empty(world, rng), {}
    if mix == "near_empty":
        return layouts.scattered(world, rng, n_objects=int(rng.integers(1, 3))), {}
    if mix == "touching":
        n = int(rng.integers(3, 11))
        layout = layouts.scattered(world, rng, n_objects=n)
        layout, pairs = touching_pairs(world, layout, rng, int(rng.integers(1, n // 2 + 1)))
        return layout, {"touching_pairs": pairs}
    if mix == "single":
        return layouts.single(world, rng), {}
    if mix == "scattered":
        return layouts.scattered(world, rng, n_objects=int(rng.integers(3, 14))), {}
    return layouts.cluster(world, rng, n_objects=int(rng.integers(4, 11))), {}


def _corners(p: Placement, world: SimWorld) -> NDArray[np.float64]:
    hx, hy = layouts.footprint_half_extents(get_class(world.class_of(p.name)))
    c, s = math.cos(p.yaw), math.sin(p.yaw)
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return local @ np.array([[c, s], [-s, c]]) + np.array([p.x, p.y])


def surface_distance(world: SimWorld, a: str, b: str) -> float:
    """Smallest distance between the geoms of objects ``a`` and ``b`` as placed, metres.

    Negative when they interpenetrate; :data:`TOUCH_CHECK` when farther than that.
    """
    m, d = world.model, world.data
    return min(
        mujoco.mj_geomDistance(m, d, int(ga), int(gb), TOUCH_CHECK, None)
        for ga in world.object_geoms[a]
        for gb in world.object_geoms[b]
    )


def touching_pairs(
    world: SimWorld, layout: layouts.Layout, rng: np.random.Generator, n_pairs: int
) -> tuple[layouts.Layout, int]:
    """Slide objects of a scattered layout against a neighbour; return it and the pairs made.

    Pairs are disjoint: a random free object and its nearest free neighbour (a partner
    across the table is almost always blocked by a third object). One of the two (half
    the time turned parallel to the other first: side by side) slides straight toward the
    other's centre until the true geometry (MuJoCo's geom distance, the randomised sizes
    included) is :data:`TOUCH_GAP` away; if a third object blocks it, the other one tries.
    Footprints keep the slider clear of every other object. Uses ``world``'s state.
    """
    placements = list(layout.placements)
    world.reset()
    world.place(placements)
    free = [int(k) for k in rng.permutation(len(placements))]
    made = 0
    while made < n_pairs and len(free) >= 2:
        a = free.pop(0)
        b = min(free, key=lambda k: _centre_distance(placements[a], placements[k]))
        free.remove(b)
        turn = bool(rng.random() < 0.5)
        for mover, partner in ((a, b), (b, a)):
            moved = _slide(world, placements, mover, partner, turn, rng)
            if moved is not None:
                placements[mover] = moved
                made += 1
                break
    return layouts.Layout(layout.kind, tuple(placements), settle_time=layout.settle_time), made


def _centre_distance(p: Placement, q: Placement) -> float:
    return math.hypot(p.x - q.x, p.y - q.y)


def _slide(
    world: SimWorld,
    placements: list[Placement],
    a: int,
    b: int,
    turn: bool,
    rng: np.random.Generator,
) -> Placement | None:
    """Object ``a`` slid against ``b`` (placed in ``world``), or None (a stays as it was)."""
    pa, pb = placements[a], placements[b]
    others = [_corners(p, world) for k, p in enumerate(placements) if k not in (a, b)]

    def at(s: float, yaw: float) -> Placement:
        return Placement(pa.name, pa.x + s * (pb.x - pa.x), pa.y + s * (pb.y - pa.y), yaw)

    def free(p: Placement) -> bool:
        c = _corners(p, world)
        if np.any(np.abs(c) > REGION) or any(
            layouts.rectangles_overlap(c, o, 0.002) for o in others
        ):
            return False
        world.place([p])
        return surface_distance(world, p.name, pb.name) > TOUCH_GAP

    yaw = pa.yaw
    parallel = pb.yaw + float(rng.choice([0.0, math.pi]))  # drawn either way: one stream
    if turn and free(at(0.0, parallel)):
        yaw = parallel
    if free(at(0.0, yaw)):
        lo, hi = 0.0, 1.0
        for _ in range(SLIDE_STEPS):  # lo is free, hi is not (the centres coincide)
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if free(at(mid, yaw)) else (lo, mid)
        moved = at(lo, yaw)
        world.place([moved])
        if surface_distance(world, pa.name, pb.name) < TOUCHING:
            return moved
    world.place([pa])  # blocked by a third object (or the turned start was refused)
    return None


def _object_xy(world: SimWorld, layout: layouts.Layout) -> list[tuple[float, float]]:
    """Where the layout's objects are: an aftermath pile as settled, others as placed."""
    if layout.kind == layouts.LayoutKind.aftermath:
        return [
            (world.object_state(p.name).pose.x, world.object_state(p.name).pose.y)
            for p in layout.placements
        ]
    return [(p.x, p.y) for p in layout.placements]


def arm_pose(
    robot: SimUR5, world: SimWorld, layout: layouts.Layout, rng: np.random.Generator
) -> tuple[NDArray[np.float64], str, str | None]:
    """The arm's joints, which pose it is (a key of :data:`ARM`) and, for hover, over what.

    ``over`` is ``object``, ``between`` (the midpoint of two objects) or ``table`` (a
    random point: the table holds nothing). Unreachable targets are redrawn up to five
    times, then the arm stays home.
    """
    kind = _choose(rng, ARM)
    if kind == "home":
        return HOME_Q.copy(), kind, None
    if kind == "clear_view":
        return VIEW_Q.copy(), kind, None
    xy = _object_xy(world, layout)
    for _ in range(5):
        over = None
        if kind == "above":  # the v3 draw
            x, y = (float(v) for v in rng.uniform(-0.28, 0.28, 2))
            z = float(rng.uniform(0.15, 0.40))
        else:
            if len(xy) >= 2 and rng.random() < 0.5:
                i, j = (int(k) for k in rng.choice(len(xy), size=2, replace=False))
                x, y, over = (xy[i][0] + xy[j][0]) / 2, (xy[i][1] + xy[j][1]) / 2, "between"
            elif xy:
                (x, y), over = xy[int(rng.integers(len(xy)))], "object"
            else:
                x, y, over = *(float(v) for v in rng.uniform(-REGION, REGION, 2)), "table"
            z = HOVER_Z + float(rng.uniform(-HOVER_BAND, HOVER_BAND))
        target = CartesianTarget(
            float(x), float(y), z, float(rng.uniform(-math.pi / 2, math.pi / 2))
        )
        try:
            return robot.solve(target, HOME_Q), kind, over
        except UnreachableError:
            continue
    return HOME_Q.copy(), "home", None


def place(world: SimWorld, layout: layouts.Layout, arm_q: NDArray[np.float64]) -> None:
    """Put ``layout`` into ``world`` with the arm at ``arm_q``.

    An aftermath pile is already there, settled and checked by its sampler: the arm is
    set over it instead of replaying the drop (:func:`decograsp.sim.layouts.apply` would
    replay it, as long again, to the same state).
    """
    if layout.kind == layouts.LayoutKind.aftermath:
        world.set_arm_joints(arm_q)
        return
    layouts.apply(world, layout, arm_q=arm_q)
