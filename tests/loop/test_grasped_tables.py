"""Tables as grasping leaves them (loop/grasped_tables.py): seeded, replayable, at rest."""

from __future__ import annotations

import math

import numpy as np
import pytest

from decograsp.loop.grasped_tables import after_grasps, random_target, snapshot
from decograsp.sim import layouts
from decograsp.sim.aftermath import REST_SPEED, max_speed
from decograsp.sim.world import SimWorld
from decograsp.types import Detection, ObjectPose


def test_random_target_draws_from_the_look_and_nothing_from_an_empty_one() -> None:
    looks = [
        Detection(f"c{k}", 0.9, ObjectPose(0.0, 0.0, 0.0), 1.0, False, 100, False) for k in range(5)
    ]
    choose = random_target(np.random.default_rng(0))
    picked = {choose(looks).class_name for _ in range(60)}
    assert len(picked) == 5 and choose([]) is None


def test_a_snapshot_puts_every_object_back_where_it_was(clean_world: SimWorld) -> None:
    layouts.apply(clean_world, layouts.aftermath(clean_world, np.random.default_rng(1)))
    before = {s.name: s for s in clean_world.objects_on_table()}
    layout = snapshot(clean_world)
    layouts.apply(clean_world, layout)
    after = {s.name: s for s in clean_world.objects_on_table()}
    assert set(after) == set(before)
    for name, s in after.items():
        b = before[name]
        assert math.dist((s.pose.x, s.pose.y, s.z), (b.pose.x, b.pose.y, b.z)) < 0.003, name
    assert max_speed(clean_world, list(after)) < REST_SPEED


@pytest.mark.slow
def test_grasps_disturb_the_cluster_and_the_same_seed_gives_the_same_table() -> None:
    first, again = SimWorld(), SimWorld()
    a = after_grasps(first, np.random.default_rng(4), grasps=2, n_objects=7)
    b = after_grasps(again, np.random.default_rng(4), grasps=2, n_objects=7)
    assert a == b  # every placement, orientation included
    cluster = layouts.cluster(SimWorld(), np.random.default_rng(4), n_objects=7)
    assert len(a.placements) < len(cluster.placements)  # something was carried away
    layouts.apply(first, a)
    assert max_speed(first, [p.name for p in a.placements]) < REST_SPEED
