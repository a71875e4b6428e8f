"""The ``aftermath`` layout: a table as clearing leaves it, made by dropping objects.

Objects are released one after another, each 5-25 cm above the table or above the objects
already lying under it, in uniformly random 3-D orientations, and the physics makes the
pile: some land on their sides, some lean on others, some stay on top of others, some end
at the region's edge. The layout itself stays data (releases and a settle time); the
sampler proves each sample in the world before handing it out:

- it settles the drop until every object is at rest (no free joint's linear speed above
  :data:`REST_SPEED`), and records that time as the layout's ``settle_time``, so that
  :func:`finish` replays exactly that state (the physics is deterministic);
- an object that comes to rest outside the region, below the table top or on the arm
  makes the sample bad; bad samples are redrawn a bounded number of times, then
  :class:`~decograsp.errors.LayoutError`.

The pile always settles under the arm at home; a requested arm pose is set afterwards, so
a seed gives the same pile whatever the arm does in the picture.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import mujoco
import numpy as np
from numpy.typing import NDArray

from decograsp.errors import LayoutError
from decograsp.objects.catalog import ObjectClass
from decograsp.sim.scene import REGION
from decograsp.sim.world import Placement, SimWorld

DROP_MIN, DROP_MAX = 0.05, 0.25  # release height above what lies below, metres
RELEASE_TOP_MAX = 0.45  # metres: no release box reaches higher
ARM_CLEARANCE = 0.02  # metres: release boxes under the arm stay this far below it
DROP_INTERVAL = 0.3  # seconds between releases: the last one has landed (25 cm: 0.23 s)
PILE_FRACTION = 0.7  # share of objects aimed at the pile's centre (the rest anywhere)
PILE_SPREAD = 0.05  # standard deviation of the aim around the pile's centre, metres
EDGE_AIM = 0.04  # metres: scattered objects aim this far inside the region's edge
REST_SPEED = 1e-3  # m/s: faster than this, an object is still moving
REST_CHECK = 0.1  # seconds of physics between two rest checks
MIN_SETTLE = 0.5  # seconds before the first rest check (objects are still falling)
MAX_SETTLE = 8.0  # seconds after the last release: a pile still moving is a bad sample
MAX_TRIES_PER_OBJECT = 200
MAX_SAMPLES = 20

Pick = Callable[[], list[tuple[str, ObjectClass]]]


def random_quat(rng: np.random.Generator) -> NDArray[np.float64]:
    """A uniformly distributed rotation, as a unit quaternion ``(w, x, y, z)`` with w >= 0."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def _rotation(q: NDArray[np.float64]) -> NDArray[np.float64]:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, q)
    return mat.reshape(3, 3)


def _box(cls: ObjectClass) -> NDArray[np.float64]:
    """The 8 corners of the parts' bounding box in the object frame."""
    lows, highs = zip(*(p.bounds() for p in cls.parts), strict=True)
    lo, hi = np.min(lows, axis=0), np.max(highs, axis=0)
    return np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )


def _release(
    world: SimWorld,
    rng: np.random.Generator,
    name: str,
    cls: ObjectClass,
    centre: NDArray[np.float64],
    arm: list[_Box],
) -> Placement:
    """Draw one object's release over the table as it lies now, and place it in ``world``."""
    corners = _box(cls)
    for _ in range(MAX_TRIES_PER_OBJECT):
        q = random_quat(rng)
        rot = _rotation(q)
        rotated = corners @ rot.T
        lo, hi = rotated.min(axis=0), rotated.max(axis=0)
        if rng.random() < PILE_FRACTION:
            xy = centre + rng.normal(0.0, PILE_SPREAD, size=2)
        else:
            xy = rng.uniform(-REGION + EDGE_AIM, REGION - EDGE_AIM, size=2)
        shift = np.array([xy[0], xy[1], 0.0])
        box = _Box(lo + shift, hi + shift)
        if np.any(box.lo[:2] < -REGION) or np.any(box.hi[:2] > REGION):
            continue
        surface = max((b.hi[2] for b in _object_boxes(world) if b.overlaps(box)), default=0.0)
        height = float(hi[2] - lo[2])
        bottom = surface + float(rng.uniform(DROP_MIN, DROP_MAX))
        ceiling = min([RELEASE_TOP_MAX, *(a.lo[2] - ARM_CLEARANCE for a in arm if a.overlaps(box))])
        if bottom + height > ceiling:
            bottom = ceiling - height  # a lower drop, if that is still a drop
            if bottom < surface + DROP_MIN:
                continue
        heading = math.atan2(rot[1, 0], rot[0, 0])
        z = bottom - float(lo[2])
        p = Placement(name, float(xy[0]), float(xy[1]), heading, z, tuple(float(v) for v in q))
        world.place([p])
        if _touches(world, name, robot_only=False):  # a box corner misjudged the surface
            world.park(name)
            continue
        return p
    raise LayoutError(
        f"could not find a free release for {name} after {MAX_TRIES_PER_OBJECT} tries"
    )


class _Box:
    """A world-frame axis-aligned box."""

    def __init__(self, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> None:
        self.lo, self.hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)

    def overlaps(self, other: _Box) -> bool:
        """True when the top views of the two boxes overlap."""
        return bool(np.all(other.lo[:2] < self.hi[:2]) and np.all(self.lo[:2] < other.hi[:2]))


def _geom_box(world: SimWorld, g: int) -> _Box:
    m, d = world.model, world.data
    rot = d.geom_xmat[g].reshape(3, 3)
    c = d.geom_xpos[g] + rot @ m.geom_aabb[g][:3]
    half = np.abs(rot) @ m.geom_aabb[g][3:]
    return _Box(c - half, c + half)


def _object_boxes(world: SimWorld) -> list[_Box]:
    """Boxes of the geoms of every object in the scene (what a drop lands on)."""
    active = [n for n in world.object_names if world.model.body_gravcomp[world.object_body[n]] == 0]
    return [_geom_box(world, int(g)) for n in active for g in world.object_geoms[n]]


def _arm_boxes(world: SimWorld) -> list[_Box]:
    """Boxes of the robot's geoms (nothing is released above them)."""
    bodies = world.model.geom_bodyid
    return [
        _geom_box(world, g) for g in range(world.model.ngeom) if _is_robot(world, int(bodies[g]))
    ]


def _touches(world: SimWorld, name: str, *, robot_only: bool) -> bool:
    """True when a contact joins ``name`` and the robot (or, unless robot_only, anything)."""
    m, d = world.model, world.data
    body = world.object_body[name]
    for i in range(d.ncon):
        g1, g2 = int(d.contact.geom1[i]), int(d.contact.geom2[i])
        b1, b2 = int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])
        if body not in (b1, b2):
            continue
        other = b2 if b1 == body else b1
        if not robot_only or _is_robot(world, other):
            return True
    return False


def _is_robot(world: SimWorld, body: int) -> bool:
    return body != 0 and body not in world.object_body.values()


def max_speed(world: SimWorld, names: Sequence[str]) -> float:
    """Fastest linear speed of the named objects' free joints, m/s."""
    qvel = world.data.qvel
    return max(
        (float(np.linalg.norm(qvel[world.object_dof[n] : world.object_dof[n] + 3])) for n in names),
        default=0.0,
    )


def settle_until_rest(world: SimWorld, names: Sequence[str], start: float = MIN_SETTLE) -> None:
    """Settle ``start`` seconds, then on in steps of :data:`REST_CHECK` until at rest.

    At rest means two rest checks in a row pass: a single slow instant may be a bounce's
    apex or a rocking object's turn.

    Raises:
        LayoutError: if the objects are still moving :data:`MAX_SETTLE` seconds on.

    """
    deadline = world.time + MAX_SETTLE
    world.settle(start)
    calm = 0
    while True:
        calm = calm + 1 if max_speed(world, names) < REST_SPEED else 0
        if calm >= 2:
            return
        if world.time >= deadline:
            raise LayoutError(
                f"the dropped objects are still moving after {MAX_SETTLE:.0f} s "
                f"({max_speed(world, names) * 1000:.1f} mm/s)"
            )
        world.settle(REST_CHECK)


def off_table(world: SimWorld, names: Sequence[str]) -> str | None:
    """The first object not resting inside the region on the table (and why), or None."""
    m, d = world.model, world.data
    for n in names:
        for g in world.object_geoms[n]:
            rot = d.geom_xmat[g].reshape(3, 3)
            c = d.geom_xpos[g] + rot @ m.geom_aabb[g][:3]
            half = np.abs(rot) @ m.geom_aabb[g][3:]
            if np.any(np.abs(c[:2]) + half[:2] > REGION):
                return f"{n} came to rest outside the {2 * REGION:.2f} m region"
        # The centre of mass, not the boxes: a tilted box's corners dip below the top.
        if d.xipos[world.object_body[n]][2] < 0.0:
            return f"{n} fell below the table top"
        if _touches(world, n, robot_only=True):
            return f"{n} came to rest on the arm"
    return None


def sample(
    world: SimWorld, rng: np.random.Generator, pick: Pick
) -> tuple[tuple[Placement, ...], float]:
    """Draw a drop that settles at rest on the table: its releases and settle time.

    Objects are released one after another, :data:`DROP_INTERVAL` apart, each over the
    table as the earlier ones left it. ``pick`` draws the objects (afresh for every
    redrawn sample). Uses ``world``'s physics and leaves it holding the settled pile.

    Raises:
        LayoutError: if :data:`MAX_SAMPLES` draws in a row give no usable pile.

    """
    reason = ""
    for _ in range(MAX_SAMPLES):
        objects = pick()
        world.reset()
        arm = _arm_boxes(world)
        centre = rng.uniform(-REGION / 3, REGION / 3, size=2)
        placements: list[Placement] = []
        try:
            for k, (name, cls) in enumerate(objects):
                if k:
                    world.settle(DROP_INTERVAL)
                placements.append(_release(world, rng, name, cls, centre, arm))
            released = world.time
            settle_until_rest(world, [p.name for p in placements])
        except LayoutError as e:
            reason = str(e)
            continue
        reason = off_table(world, [p.name for p in placements]) or ""
        if not reason:
            return tuple(placements), world.time - released
    raise LayoutError(f"no usable aftermath pile in {MAX_SAMPLES} draws (last: {reason})")


def finish(
    world: SimWorld,
    placements: Sequence[Placement],
    settle_time: float,
    arm_q: NDArray[np.float64] | None = None,
) -> None:
    """Replay a drop in a reset ``world``, settle it to rest, then set the arm at ``arm_q``.

    Raises:
        LayoutError: if the pile does not come to rest or leaves the region (never for a
            layout in the world it was sampled in: that replays the proven pile).

    """
    world.reset()
    for k, p in enumerate(placements):
        if k:
            world.settle(DROP_INTERVAL)
        world.place([p])
    names = [p.name for p in placements]
    world.settle(settle_time)
    # The sampler proved this state at rest; only another world (or model) may differ.
    if max_speed(world, names) >= REST_SPEED:
        settle_until_rest(world, names, REST_CHECK)
    reason = off_table(world, names)
    if reason:
        raise LayoutError(reason)
    if arm_q is not None:
        world.set_arm_joints(arm_q)
