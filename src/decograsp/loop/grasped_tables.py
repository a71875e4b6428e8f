"""Tables as grasping leaves them: a cluster after ``k`` grasps of the loop itself.

The second kind of aftermath scene (the first, dropped piles, is
:mod:`decograsp.sim.aftermath`): a dense cluster is laid out, then the grasping loop runs
``k`` attempts on it with ground-truth masks (:class:`OracleDetector`), the scripted
controller and the simulated arm, each at a target drawn at random. Whatever those attempts
did (lifted and carried away, pushed, knocked over, dropped back) stays. The table is then
kept as a snapshot :class:`~decograsp.sim.layouts.Layout`: every object still on it at its
settled position and full orientation. So the scene is data like every other layout, and
:func:`decograsp.sim.layouts.apply` puts it back.

It lives here, not in ``sim/``, because it runs the loop; ``sim/`` imports nothing above it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from decograsp.cameras.sim import SimCamera
from decograsp.loop.clock import SimulatedClock
from decograsp.loop.system import GraspingSystem
from decograsp.perception.choose import Chooser
from decograsp.perception.detect import OracleDetector
from decograsp.policy.scripted import ScriptedController
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim import layouts
from decograsp.sim.world import Placement, SimWorld
from decograsp.types import Detection, Outcome

KIND = "grasped"  # the snapshot layouts' kind
SNAPSHOT_SETTLE = 0.5  # s: the snapshot was at rest; re-placed, its contacts re-form


def random_target(rng: np.random.Generator) -> Chooser:
    """A choice rule that takes one of a look's detections at random (from ``rng``)."""

    def choose(detections: Sequence[Detection]) -> Detection | None:
        if not detections:
            return None
        return detections[int(rng.integers(len(detections)))]

    return choose


def snapshot(world: SimWorld, kind: str = KIND) -> layouts.Layout:
    """The objects on the table now, as a layout that places each where it is."""
    placements = []
    for state in world.objects_on_table():
        adr = world.object_qpos[state.name]
        x, y, z = (float(v) for v in world.data.qpos[adr : adr + 3])
        w, qx, qy, qz = (float(v) for v in world.data.qpos[adr + 3 : adr + 7])
        placements.append(Placement(state.name, x, y, state.pose.theta, z, (w, qx, qy, qz)))
    return layouts.Layout(kind, tuple(placements), settle_time=SNAPSHOT_SETTLE)


def after_grasps(
    world: SimWorld,
    rng: np.random.Generator,
    *,
    grasps: int | None = None,
    n_objects: int | None = None,
) -> layouts.Layout:
    """A cluster after ``grasps`` (default 1 to 3) loop attempts at random targets.

    Uses ``world``'s physics and leaves it holding the disturbed table (the arm at home).

    Args:
        world: The world to lay the cluster out and grasp in.
        rng: Every draw: the cluster, the number of grasps and each target.
        grasps: Attempts to run; fewer when the table is cleared first.
        n_objects: Objects in the cluster (default: the cluster layout's 6 to 10).
    """
    base = layouts.cluster(world, rng, n_objects=n_objects)
    layouts.apply(world, base)
    k = int(rng.integers(1, 4)) if grasps is None else grasps
    camera = SimCamera(world)
    try:
        system = GraspingSystem(
            camera,
            OracleDetector(world.class_of, camera.model),
            ScriptedController(),
            SimUR5(world),
            clock=SimulatedClock(world.settle, 0.0),
        )
        for _ in range(k):
            if system.grasp(random_target(rng)).outcome == Outcome.NOTHING:
                break
    finally:
        camera.close()
    return snapshot(world)
