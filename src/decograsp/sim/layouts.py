"""Seeded scene layouts: single, scattered, dense cluster, moving, aftermath, empty.

A layout is pure data (:class:`Layout`): which instances go where, plus an optional motion
path. :func:`make_layout` samples one from a ``numpy.random.Generator``; :func:`apply`
puts it into a :class:`~decograsp.sim.world.SimWorld` and lets it settle. Sampling is
bounded: impossible requests raise :class:`~decograsp.errors.LayoutError` with the reason
instead of looping forever.

Footprints are the oriented rectangles around each object's top view, so elongated objects
pack much more tightly than with bounding circles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from decograsp.errors import ConfigError, LayoutError
from decograsp.objects.catalog import ObjectClass, ObjectSet, get_class
from decograsp.sim import aftermath as _aftermath
from decograsp.sim.paths import CircularPath, PathKind, RandomPath, StraightPath
from decograsp.sim.scene import REGION
from decograsp.sim.world import MotionPath, Placement, SimWorld
from decograsp.types import ObjectPose

MAX_SLIDE_SPEED = 0.5  # m/s: the fastest a moving layout slides its object


class LayoutKind(StrEnum):
    """The layout families (one sampler each)."""

    single = "single"
    scattered = "scattered"
    cluster = "cluster"
    moving = "moving"
    aftermath = "aftermath"
    empty = "empty"


GAP = 0.01  # clearance between scattered footprints, m
MAX_TRIES_PER_OBJECT = 300
MAX_RESTARTS = 30
MAX_FILL = 0.55  # footprint area / region area beyond which scattering is refused


@dataclass(frozen=True)
class Layout:
    """A sampled scene.

    Attributes:
        kind: Layout family.
        placements: Instance placements, in placement order.
        moving: Name of the sliding instance and its path, for ``moving`` layouts.
        settle_time: Physics time to let the scene come to rest after placing, seconds.

    """

    kind: str
    placements: tuple[Placement, ...]
    moving: tuple[str, MotionPath] | None = None
    settle_time: float = 0.3


def footprint_half_extents(cls: ObjectClass) -> tuple[float, float]:
    """Half extents ``(hx, hy)`` of the top view's bounding rectangle in the object frame."""
    hx, hy, _ = cls.bounds()
    return hx, hy


def _corners(x: float, y: float, yaw: float, hx: float, hy: float) -> NDArray[np.float64]:
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return local @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def rectangles_overlap(a: NDArray[np.float64], b: NDArray[np.float64], gap: float = 0.0) -> bool:
    """Separating-axis test for two convex quadrilaterals (4x2 corner arrays)."""
    for poly in (a, b):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            axis = np.array([-edge[1], edge[0]]) / (np.linalg.norm(edge) + 1e-12)
            pa, pb = a @ axis, b @ axis
            if pa.max() + gap <= pb.min() or pb.max() + gap <= pa.min():
                return False
    return True


def _inside_region(corners: NDArray[np.float64]) -> bool:
    return bool(np.all(np.abs(corners) <= REGION))


# ---------------------------------------------------------------------------- sampling
@dataclass
class _Candidates:
    names: list[str]
    classes: list[ObjectClass] = field(default_factory=list)


def _candidates(
    world: SimWorld, object_set: ObjectSet | None, classes: tuple[str, ...] | None
) -> _Candidates:
    if classes is not None:
        for c in classes:
            get_class(c)
        names = [n for n in world.object_names if world.class_of(n) in classes]
    else:
        names = [
            n
            for n in world.object_names
            if object_set is None or get_class(world.class_of(n)).set == object_set
        ]
    if not names:
        raise LayoutError("no object instance in this world matches the requested classes")
    return _Candidates(names, [get_class(world.class_of(n)) for n in names])


def _pick(rng: np.random.Generator, cands: _Candidates, n: int) -> list[int]:
    if n > len(cands.names):
        raise LayoutError(
            f"{n} objects requested but the world holds only {len(cands.names)} matching "
            "instances (add repeats to the roster)"
        )
    return [int(i) for i in rng.choice(len(cands.names), size=n, replace=False)]


def _random_pose(rng: np.random.Generator, hx: float, hy: float) -> tuple[float, float, float]:
    yaw = float(rng.uniform(-math.pi, math.pi))
    margin = math.hypot(hx, hy)
    lim = max(REGION - margin, 0.0)
    return float(rng.uniform(-lim, lim)), float(rng.uniform(-lim, lim)), yaw


def single(
    world: SimWorld,
    rng: np.random.Generator,
    *,
    class_name: str | None = None,
    pose: ObjectPose | None = None,
    object_set: ObjectSet | None = ObjectSet.world,
) -> Layout:
    """One object at ``pose`` (or a random pose), of ``class_name`` (or a random class)."""
    cands = _candidates(world, object_set, (class_name,) if class_name else None)
    i = _pick(rng, cands, 1)[0]
    hx, hy = footprint_half_extents(cands.classes[i])
    if pose is None:
        x, y, yaw = _random_pose(rng, hx, hy)
    else:
        x, y, yaw = pose.x, pose.y, pose.theta
        if not _inside_region(_corners(x, y, yaw, hx, hy)):
            raise LayoutError(f"pose {pose} puts {cands.names[i]} outside the workspace")
    return Layout("single", (Placement(cands.names[i], x, y, yaw),))


def scattered(
    world: SimWorld,
    rng: np.random.Generator,
    *,
    n_objects: int | None = None,
    object_set: ObjectSet | None = ObjectSet.world,
    classes: tuple[str, ...] | None = None,
) -> Layout:
    """``n_objects`` (default 10 to 13) objects at random poses, footprints not touching."""
    n = int(rng.integers(10, 14)) if n_objects is None else n_objects
    if n < 1:
        raise LayoutError(f"n_objects must be at least 1, got {n}")
    cands = _candidates(world, object_set, classes)
    for restart in range(MAX_RESTARTS):
        idx = _pick(rng, cands, n)
        ext = [footprint_half_extents(cands.classes[i]) for i in idx]
        fill = sum(4 * hx * hy for hx, hy in ext) / (2 * REGION) ** 2
        if fill > MAX_FILL:
            if restart == MAX_RESTARTS - 1 or n == len(cands.names):
                raise LayoutError(
                    f"{n} objects cover {fill:.0%} of the {2 * REGION:.2f} m workspace; "
                    f"at most {MAX_FILL:.0%} can be scattered without overlap"
                )
            continue
        # Big objects first: they are the hard ones to fit.
        order = sorted(range(n), key=lambda k: -ext[k][0] * ext[k][1])
        placed: list[tuple[int, NDArray[np.float64], Placement]] = []
        for k in order:
            hx, hy = ext[k]
            for _ in range(MAX_TRIES_PER_OBJECT):
                x, y, yaw = _random_pose(rng, hx, hy)
                c = _corners(x, y, yaw, hx, hy)
                if _inside_region(c) and not any(
                    rectangles_overlap(c, o, GAP) for _, o, _ in placed
                ):
                    placed.append((k, c, Placement(cands.names[idx[k]], x, y, yaw)))
                    break
            else:
                break
        if len(placed) == n:
            placed.sort(key=lambda t: t[0])
            return Layout("scattered", tuple(p for _, _, p in placed))
    raise LayoutError(
        f"could not scatter {n} objects without overlap after {MAX_RESTARTS} attempts"
    )


def cluster(
    world: SimWorld,
    rng: np.random.Generator,
    *,
    n_objects: int | None = None,
    object_set: ObjectSet | None = ObjectSet.world,
    classes: tuple[str, ...] | None = None,
    spread: float = 0.05,
    stack_fraction: float = 0.3,
) -> Layout:
    """A dense pile: objects touch, occlude each other and some lie on top of others.

    Around a random centre, each object either goes on the table, slid toward the centre
    until it (almost) touches its neighbours, or - with probability ``stack_fraction`` -
    is released just above the ground-level objects it overlaps (at most two levels, so
    the pile stays below the arm's home pose). The physics then settles the pile.
    """
    n = int(rng.integers(6, 11)) if n_objects is None else n_objects
    if n < 1:
        raise LayoutError(f"n_objects must be at least 1, got {n}")
    cands = _candidates(world, object_set, classes)
    idx = _pick(rng, cands, n)
    centre = rng.uniform(-REGION / 3, REGION / 3, size=2)
    ground: list[tuple[NDArray[np.float64], float]] = []  # (corners, top) of table-level ones
    placements: list[Placement] = []
    for i in idx:
        hx, hy, top = cands.classes[i].bounds()
        name = cands.names[i]
        stack = bool(ground) and rng.random() < stack_fraction
        for attempt in range(MAX_TRIES_PER_OBJECT):
            yaw = float(rng.uniform(-math.pi, math.pi))
            offset = rng.normal(0.0, spread * (1.0 + attempt / 30), size=2)
            x, y = (float(v) for v in centre + offset)
            c = _corners(x, y, yaw, hx, hy)
            if not _inside_region(c):
                continue
            below = [t for o, t in ground if rectangles_overlap(c, o)]
            # No free spot on the table after many tries: lay it on the pile instead.
            if (stack or attempt >= MAX_TRIES_PER_OBJECT // 2) and below:
                placements.append(Placement(name, x, y, yaw, max(below) + 0.003))
                break
            if not below:
                x, y = _slide_toward(centre, x, y, yaw, hx, hy, [o for o, _ in ground])
                ground.append((_corners(x, y, yaw, hx, hy), top))
                placements.append(Placement(name, x, y, yaw, 0.0))
                break
        else:
            raise LayoutError(
                f"could not fit {name} into the cluster after {MAX_TRIES_PER_OBJECT} tries"
            )
    return Layout("cluster", tuple(placements), settle_time=1.5)


def _slide_toward(
    centre: NDArray[np.float64],
    x: float,
    y: float,
    yaw: float,
    hx: float,
    hy: float,
    others: list[NDArray[np.float64]],
) -> tuple[float, float]:
    """Move a free footprint along the line to ``centre`` until it nearly touches others."""
    start = np.array([x, y])

    def free(s: float) -> bool:
        p = start + s * (centre - start)
        c = _corners(float(p[0]), float(p[1]), yaw, hx, hy)
        return not any(rectangles_overlap(c, o, 0.002) for o in others)

    lo, hi = 0.0, 1.0
    if free(hi):
        lo = hi
    else:
        for _ in range(20):  # bisection: lo is free, hi collides
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if free(mid) else (lo, mid)
    p = start + lo * (centre - start)
    return float(p[0]), float(p[1])


def moving(
    world: SimWorld,
    rng: np.random.Generator,
    *,
    class_name: str = "toy_mouse",
    speed: float = 0.05,
    path: PathKind = PathKind.straight,
) -> Layout:
    """One object sliding on the table at ``speed`` m/s along a ``path``."""
    if not (math.isfinite(speed) and 0.0 <= speed <= MAX_SLIDE_SPEED):
        raise ConfigError(f"speed {speed} m/s outside [0, {MAX_SLIDE_SPEED}] m/s")
    start = single(world, rng, class_name=class_name, object_set=None)
    p = start.placements[0]
    motion: MotionPath
    if path == "straight":
        motion = StraightPath(speed, float(rng.uniform(-math.pi, math.pi)))
    elif path == "circular":
        radius = float(rng.uniform(0.08, 0.14))
        # Start on the circle: put the centre ``radius`` away from the start position,
        # toward the middle of the table so that the whole circle stays in the region.
        toward = math.atan2(-p.y, -p.x)
        centre = (p.x + radius * math.cos(toward), p.y + radius * math.sin(toward))
        p = Placement(p.name, p.x, p.y, p.yaw)
        motion = CircularPath(speed, centre, radius)
        lim = REGION - radius - 0.05
        if abs(centre[0]) > lim or abs(centre[1]) > lim:
            cx, cy = (max(-lim, min(lim, v)) for v in centre)
            centre = (cx, cy)
            p = Placement(
                p.name, cx - radius * math.cos(toward), cy - radius * math.sin(toward), p.yaw
            )
            motion = CircularPath(speed, centre, radius)
    elif path == "random":
        motion = RandomPath(speed, tuple(float(h) for h in rng.uniform(-math.pi, math.pi, 120)))
    else:
        raise ConfigError(f"unknown path {path!r}; use one of {', '.join(PathKind)}")
    return Layout("moving", (p,), moving=(p.name, motion))


def aftermath(
    world: SimWorld,
    rng: np.random.Generator,
    *,
    n_objects: int | None = None,
    object_set: ObjectSet | None = ObjectSet.world,
    classes: tuple[str, ...] | None = None,
) -> Layout:
    """``n_objects`` (default 4 to 10) objects dropped in random 3-D orientations.

    See :mod:`decograsp.sim.aftermath`: the sampler runs the drop in ``world`` (leaving
    the settled pile there) and redraws piles that leave the region or do not come to rest.
    """
    n = int(rng.integers(4, 11)) if n_objects is None else n_objects
    if n < 1:
        raise LayoutError(f"n_objects must be at least 1, got {n}")
    cands = _candidates(world, object_set, classes)
    _pick(rng, cands, n)  # refuses too many objects before any physics

    def pick() -> list[tuple[str, ObjectClass]]:
        return [(cands.names[i], cands.classes[i]) for i in _pick(rng, cands, n)]

    placements, settle_time = _aftermath.sample(world, rng, pick)
    return Layout("aftermath", placements, settle_time=settle_time)


def empty(world: SimWorld, rng: np.random.Generator, *, n_objects: int | None = None) -> Layout:
    """A bare table (``n_objects`` may only be None or 0)."""
    if n_objects:
        raise LayoutError(f"an empty table holds no objects, {n_objects} requested")
    return Layout("empty", ())


def layout_options(
    kind: LayoutKind, n_objects: int | None, speed: float, path: PathKind
) -> dict[str, object]:
    """The options of :func:`make_layout` that apply to ``kind`` (the others are ignored)."""
    if kind in (LayoutKind.scattered, LayoutKind.cluster, LayoutKind.aftermath) and (
        n_objects is not None
    ):
        return {"n_objects": n_objects}
    if kind == LayoutKind.moving:
        return {"speed": speed, "path": path}
    return {}


def make_layout(kind: str, world: SimWorld, rng: np.random.Generator, **kwargs: object) -> Layout:
    """Sample a layout of ``kind`` (one of :class:`LayoutKind`); see each function."""
    factories = {
        "single": single,
        "scattered": scattered,
        "cluster": cluster,
        "moving": moving,
        "aftermath": aftermath,
        "empty": empty,
    }
    if kind not in factories:
        raise ConfigError(f"unknown layout {kind!r}; use one of {', '.join(LayoutKind)}")
    return factories[kind](world, rng, **kwargs)  # type: ignore[operator]


def apply(world: SimWorld, layout: Layout, arm_q: NDArray[np.float64] | None = None) -> None:
    """Reset ``world``, place the layout, let it settle, and start any motion.

    An aftermath pile settles until at rest under the arm at home, and the arm moves to
    ``arm_q`` after (:func:`decograsp.sim.aftermath.finish`).
    """
    if layout.kind == LayoutKind.aftermath:
        _aftermath.finish(world, layout.placements, layout.settle_time, arm_q)
        return
    world.reset(arm_q)
    world.place(layout.placements)
    world.settle(layout.settle_time)
    if layout.moving is not None:
        world.drive(*layout.moving)
