"""The aftermath (dropped by physics) and empty layouts, and placements with an orientation."""

import math

import mujoco
import numpy as np
import pytest
from typer.testing import CliRunner

from decograsp.cli import app
from decograsp.errors import ConfigError, LayoutError
from decograsp.sim import layouts
from decograsp.sim.scene import REGION
from decograsp.sim.world import VIEW_Q, Placement, SimWorld

SEEDS = (0, 1, 2, 5, 6)  # five piles; sampling plus replay take about 5 s in all


def _pile(world: SimWorld, seed: int) -> dict[str, object]:
    """Apply the seed's aftermath and measure what the camera would see."""
    layout = layouts.make_layout("aftermath", world, np.random.default_rng(seed))
    layouts.apply(world, layout)
    m, d = world.model, world.data
    table = m.geom("table").id
    names = [p.name for p in layout.placements]
    speeds, tilts, stacked = [], [], []
    for n in names:
        dof, adr = world.object_dof[n], world.object_qpos[n]
        speeds.append(float(np.linalg.norm(d.qvel[dof : dof + 3])))
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, d.qpos[adr + 3 : adr + 7])
        tilts.append(math.degrees(math.acos(np.clip(mat[8], -1.0, 1.0))))  # body z vs up
        body = world.object_body[n]
        others = set()
        for i in range(d.ncon):
            g1, g2 = int(d.contact.geom1[i]), int(d.contact.geom2[i])
            if body in (m.geom_bodyid[g1], m.geom_bodyid[g2]):
                others.add(g2 if m.geom_bodyid[g1] == body else g1)
        touches_table = table in others
        on_object = any(world.geom_instance[g] >= 0 for g in others)
        # Carried by objects only: it lies on top of another one, two high.
        stacked.append(on_object and not touches_table)
    return {
        "layout": layout,
        "names": names,
        "speeds": speeds,
        "tilts": tilts,
        "stacked": stacked,
        "on_table": [s.name for s in world.objects_on_table()],
        "xy": [(s.pose.x, s.pose.y) for s in world.objects_on_table()],
    }


@pytest.fixture(scope="module")
def piles(world: SimWorld) -> dict[int, dict[str, object]]:
    return {seed: _pile(world, seed) for seed in SEEDS}


def test_aftermath_piles_are_at_rest_on_the_table(piles, world: SimWorld) -> None:
    for seed, pile in piles.items():
        assert 4 <= len(pile["names"]) <= 10, seed
        assert max(pile["speeds"]) < 1e-3, (seed, pile["speeds"])
        assert sorted(pile["on_table"]) == sorted(pile["names"]), seed
        for x, y in pile["xy"]:
            assert abs(x) <= REGION and abs(y) <= REGION, (seed, x, y)
        assert all(world.class_of(n) in world.object_classes.values() for n in pile["names"])


def test_aftermath_topples_leans_and_stacks(piles) -> None:
    tilted = sum(t > 45 for pile in piles.values() for t in pile["tilts"])
    stacked = sum(sum(pile["stacked"]) for pile in piles.values())
    assert tilted >= 1
    assert stacked >= 1
    # Placement data: every aftermath release has a full orientation, above the table.
    for pile in piles.values():
        assert all(p.quat is not None and p.z > 0.0 for p in pile["layout"].placements)


def test_same_seed_gives_the_same_pile_in_a_fresh_world(world: SimWorld) -> None:
    layout = layouts.make_layout("aftermath", world, np.random.default_rng(1))
    sampled = world.data.qpos.copy()  # the sampler leaves its proven pile in the world
    layouts.apply(world, layout)
    np.testing.assert_array_equal(world.data.qpos, sampled)
    other = SimWorld()
    again = layouts.make_layout("aftermath", other, np.random.default_rng(1))
    assert again == layout
    layouts.apply(other, again)
    np.testing.assert_array_equal(other.data.qpos, world.data.qpos)
    assert layouts.make_layout("aftermath", other, np.random.default_rng(2)) != layout


def test_arm_pose_is_set_after_the_pile_settles(world: SimWorld) -> None:
    layout = layouts.make_layout("aftermath", world, np.random.default_rng(6))
    layouts.apply(world, layout)
    home = {
        n: world.data.qpos[world.object_qpos[n] : world.object_qpos[n] + 7].copy()
        for n in world.object_names
    }
    layouts.apply(world, layout, arm_q=VIEW_Q)
    np.testing.assert_allclose(world.arm_joints(), VIEW_Q)
    for n, q in home.items():
        np.testing.assert_array_equal(world.data.qpos[world.object_qpos[n] :][:7], q)


def test_aftermath_count_and_refusals(world: SimWorld) -> None:
    opts = layouts.layout_options(layouts.LayoutKind.aftermath, 4, 0.05, layouts.PathKind.straight)
    assert opts == {"n_objects": 4}
    layout = layouts.make_layout("aftermath", world, np.random.default_rng(3), **opts)
    assert len(layout.placements) == 4
    with pytest.raises(LayoutError, match="holds only"):
        layouts.make_layout("aftermath", world, np.random.default_rng(0), n_objects=60)


def test_empty_layout_leaves_a_bare_table(world: SimWorld) -> None:
    layouts.apply(world, layouts.make_layout("cluster", world, np.random.default_rng(0)))
    assert world.objects_on_table()
    layout = layouts.make_layout("empty", world, np.random.default_rng(0))
    assert layout.placements == ()
    layouts.apply(world, layout)
    assert world.objects_on_table() == []
    assert layouts.layout_options(layouts.LayoutKind.empty, 5, 0.05, "straight") == {}
    with pytest.raises(LayoutError, match="no objects"):
        layouts.make_layout("empty", world, np.random.default_rng(0), n_objects=3)


def test_placement_orientation_is_honoured(clean_world: SimWorld) -> None:
    w = clean_world
    q = (0.5, 0.5, 0.5, 0.5)  # 120 degrees about (1, 1, 1)
    w.place([Placement("apple", 0.0, 0.0, 0.0, 0.1, (1.0, 1.0, 1.0, 1.0))])
    adr = w.object_qpos["apple"]
    np.testing.assert_allclose(w.data.qpos[adr + 3 : adr + 7], q)
    w.place([Placement("apple", 0.0, 0.0, 0.8, 0.0)])  # None: upright at the yaw, as before
    np.testing.assert_allclose(
        w.data.qpos[adr + 3 : adr + 7], [math.cos(0.4), 0.0, 0.0, math.sin(0.4)]
    )
    for bad in ((0.0, 0.0, 0.0, 0.0), (math.nan, 0.0, 0.0, 1.0)):
        with pytest.raises(ConfigError, match="quaternion"):
            w.place([Placement("apple", 0.0, 0.0, 0.0, 0.1, bad)])


@pytest.mark.parametrize("layout, objects", [("aftermath", "9 objects"), ("empty", "0 objects")])
def test_scene_command_draws_aftermath_and_empty(tmp_path, layout: str, objects: str) -> None:
    out = tmp_path / f"{layout}.png"
    args = ["scene", "--layout", layout, "--seed", "3", "--out", str(out)]
    result = CliRunner().invoke(app, [*args, "--width", "96", "--height", "96"])
    assert result.exit_code == 0, result.output
    assert f"{layout}, {objects} on the table, seed 3" in result.output
    assert out.stat().st_size > 0
