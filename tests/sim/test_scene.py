import math

import mujoco
import numpy as np
import pytest

from decograsp.cameras.sim import SimCamera
from decograsp.errors import ConfigError, LayoutError, SimulationError
from decograsp.sim import layouts, paths
from decograsp.sim.scene import TABLE_COLOURS, SceneConfig, build_spec, parse_colour
from decograsp.sim.world import Placement, SimWorld

KINDS = ("single", "scattered", "cluster", "moving", "aftermath", "empty")


def total_warnings(world: SimWorld) -> int:
    return sum(int(world.data.warning[i].number) for i in range(len(world.data.warning)))


@pytest.mark.parametrize("kind", KINDS)
def test_every_layout_steps_five_seconds_without_warnings(world: SimWorld, kind: str) -> None:
    layout = layouts.make_layout(kind, world, np.random.default_rng(1))
    layouts.apply(world, layout)
    world.step(round(5.0 / world.model.opt.timestep))
    assert total_warnings(world) == 0
    assert np.all(np.isfinite(world.data.qpos))
    on_table = {s.name for s in world.objects_on_table()}
    assert on_table == {p.name for p in layout.placements}


def test_scattered_layouts_hold_10_to_13_objects_without_overlap(world: SimWorld) -> None:
    for seed in range(5):
        layout = layouts.scattered(world, np.random.default_rng(seed))
        assert 10 <= len(layout.placements) <= 13
        rects = []
        for p in layout.placements:
            hx, hy = layouts.footprint_half_extents(
                __import__("decograsp.objects.catalog", fromlist=["get_class"]).get_class(
                    world.class_of(p.name)
                )
            )
            rects.append(layouts._corners(p.x, p.y, p.yaw, hx, hy))
        for i in range(len(rects)):
            assert np.all(np.abs(rects[i]) <= layouts.REGION)
            for j in range(i):
                assert not layouts.rectangles_overlap(rects[i], rects[j])
        assert {world.class_of(p.name) for p in layout.placements} <= {
            n for n in world.object_names if n in world.object_classes
        }


def test_cluster_objects_touch_and_pile_up(world: SimWorld) -> None:
    layout = layouts.cluster(world, np.random.default_rng(3), n_objects=8)
    layouts.apply(world, layout)
    states = world.objects_on_table()
    assert len(states) == 8
    d = world.data
    # Objects touch each other: at least some object-object contacts.
    pairs = 0
    for i in range(d.ncon):
        a = world.geom_instance[d.contact.geom1[i]]
        b = world.geom_instance[d.contact.geom2[i]]
        pairs += int(a >= 0 and b >= 0 and a != b)
    assert pairs >= 3
    # And some were dropped on top of others.
    assert any(p.z > 0 for p in layout.placements)


def test_same_seed_gives_byte_identical_images_and_poses(world: SimWorld) -> None:
    cam = SimCamera(world, width=160, height=160)
    shots = []
    for seed in (5, 6, 5):
        layouts.apply(world, layouts.scattered(world, np.random.default_rng(seed)))
        frame = cam.read()
        poses = [(s.name, s.pose, s.z) for s in world.objects_on_table()]
        shots.append((frame.rgb.tobytes(), frame.instance_ids.tobytes(), poses))
    cam.close()
    assert shots[0] == shots[2]
    assert shots[0][0] != shots[1][0]


def test_same_seed_in_a_fresh_world_gives_the_same_state(world: SimWorld) -> None:
    other = SimWorld()
    for w in (world, other):
        layouts.apply(w, layouts.cluster(w, np.random.default_rng(9)))
    np.testing.assert_array_equal(world.data.qpos, other.data.qpos)


def test_reset_is_clean(world: SimWorld) -> None:
    layouts.apply(world, layouts.scattered(world, np.random.default_rng(2)))
    world.step(200)
    world.reset()
    fresh = SimWorld()
    assert world.time == 0.0
    np.testing.assert_array_equal(world.data.qpos, fresh.data.qpos)
    np.testing.assert_array_equal(world.data.qvel, fresh.data.qvel)
    np.testing.assert_array_equal(world.data.ctrl, fresh.data.ctrl)
    assert world.objects_on_table() == []


def test_moving_object_slides_at_the_requested_speed(world: SimWorld) -> None:
    for path in ("straight", "circular", "random"):
        layout = layouts.moving(world, np.random.default_rng(4), speed=0.06, path=path)
        layouts.apply(world, layout)
        name = layout.moving[0]
        dist = 0.0
        prev = world.object_state(name).pose
        for _ in range(50):
            world.step(10)  # 20 ms
            now = world.object_state(name).pose
            dist += math.hypot(now.x - prev.x, now.y - prev.y)
            prev = now
        assert dist == pytest.approx(0.06, rel=0.1), path
        assert world.object_state(name).on_table


def test_circular_path_stays_on_its_circle(world: SimWorld) -> None:
    layout = layouts.moving(world, np.random.default_rng(8), speed=0.08, path="circular")
    layouts.apply(world, layout)
    name, path = layout.moving
    radii = []
    for _ in range(100):
        world.step(25)
        s = world.object_state(name).pose
        radii.append(math.hypot(s.x - path.centre[0], s.y - path.centre[1]))
    assert max(abs(r - path.radius) for r in radii) < 0.01


def test_moving_object_bounces_off_the_edges_and_keeps_its_speed(world: SimWorld) -> None:
    layout = layouts.moving(world, np.random.default_rng(0), speed=0.1, path="straight")
    layouts.apply(world, layout)
    prev, dist, hits = world.object_state(layout.moving[0]).pose, 0.0, 0
    for _ in range(60):  # 6 s at 10 cm/s: over half a metre, so it must meet a wall
        world.step(50)
        s = world.object_state(layout.moving[0]).pose
        assert abs(s.x) < layouts.REGION and abs(s.y) < layouts.REGION
        dist += math.hypot(s.x - prev.x, s.y - prev.y)
        hits += max(abs(s.x), abs(s.y)) > paths.EDGE
        prev = s
    # An object pinned at the wall (jittering there) would fall far short of 0.6 m.
    assert hits > 0
    assert dist == pytest.approx(0.6, rel=0.1)


def test_single_layout_at_a_given_pose(world: SimWorld) -> None:
    from decograsp.types import ObjectPose

    layout = layouts.single(
        world, np.random.default_rng(0), class_name="corn", pose=ObjectPose(0.1, -0.05, 0.4)
    )
    layouts.apply(world, layout)
    s = world.object_state("corn")
    assert (s.pose.x, s.pose.y) == pytest.approx((0.1, -0.05), abs=2e-3)
    assert s.pose.theta == pytest.approx(0.4, abs=0.02)
    with pytest.raises(LayoutError, match="outside the workspace"):
        layouts.single(
            world, np.random.default_rng(0), class_name="corn", pose=ObjectPose(0.27, 0.0, 0.0)
        )


def test_impossible_layouts_raise_after_bounded_work(world: SimWorld) -> None:
    with pytest.raises(LayoutError, match="holds only"):
        layouts.scattered(world, np.random.default_rng(0), n_objects=40)
    crowded = SimWorld(SceneConfig(roster=("milk_carton",) * 30))
    with pytest.raises(LayoutError, match="at most"):
        layouts.scattered(crowded, np.random.default_rng(0), n_objects=30, object_set=None)
    with pytest.raises(LayoutError):
        layouts.scattered(world, np.random.default_rng(0), n_objects=0)


def test_unknown_names_raise_config_errors(world: SimWorld) -> None:
    with pytest.raises(ConfigError, match="unknown object class"):
        SceneConfig(roster=("unicorn",))
    with pytest.raises(ConfigError, match="unknown object class"):
        layouts.single(world, np.random.default_rng(0), class_name="unicorn")
    with pytest.raises(ConfigError, match="unknown layout"):
        layouts.make_layout("spiral", world, np.random.default_rng(0))
    with pytest.raises(ConfigError, match="unknown path"):
        layouts.moving(world, np.random.default_rng(0), path="zigzag")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="no object instance"):
        world.place([Placement("unicorn", 0, 0, 0)])


def test_table_colours_named_and_rgb() -> None:
    for name, rgb in TABLE_COLOURS.items():
        assert parse_colour(name) == rgb
        m = build_spec(SceneConfig(background=name, roster=())).compile()
        np.testing.assert_allclose(m.geom("table").rgba[:3], rgb, atol=1e-6)
    assert parse_colour("0.1,0.2,0.3") == (0.1, 0.2, 0.3)
    assert parse_colour((1.0, 0.5, 0.0)) == (1.0, 0.5, 0.0)
    for bad in ("purple", "1,2", "0.1,0.2,1.5", "a,b,c", (0.1, math.nan, 0.2)):
        with pytest.raises(ConfigError):
            parse_colour(bad)


def test_camera_resolution_is_configurable() -> None:
    w = SimWorld(SceneConfig(width=320, height=240, roster=("orange",)))
    cam = SimCamera(w)
    frame = cam.read()
    cam.close()
    assert frame.rgb.shape == (240, 320, 3)
    assert frame.instance_ids.shape == (240, 320)
    with pytest.raises(ConfigError):
        SceneConfig(width=0)


def test_divergence_ends_with_an_error_and_reset_recovers(world: SimWorld) -> None:
    layouts.apply(world, layouts.single(world, np.random.default_rng(0), class_name="corn"))
    dof = world.object_dof["corn"]
    world.data.qvel[dof : dof + 3] = 1e12
    with pytest.raises(SimulationError, match="diverged"):
        world.step(5)
    world.reset()
    layouts.apply(world, layouts.single(world, np.random.default_rng(0), class_name="corn"))
    world.step(100)
    assert world.object_state("corn").on_table


def test_no_mujoco_compile_warnings_for_the_full_model() -> None:
    spec = build_spec(SceneConfig())
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert sum(int(d.warning[i].number) for i in range(len(d.warning))) == 0


def test_a_driven_object_keeps_its_drive_through_a_touch_until_lifted(world: SimWorld) -> None:
    """A motorised toy is pushed by the fingers, not stopped by them; lifting ends the drive."""
    from decograsp.robots.base import grasp_descent
    from decograsp.robots.safety import TcpVelocity
    from decograsp.robots.sim_ur5 import SimUR5

    layout = layouts.moving(world, np.random.default_rng(1), speed=0.0, path="straight")
    layouts.apply(world, layout)
    name = layout.moving[0]
    robot = SimUR5(world)
    pose = world.object_state(name).pose
    robot.move_to_hover(pose)
    robot.move_to(grasp_descent(robot.current_target(), pose, robot.limits))
    speed = 0.02
    world.drive(name, paths.StraightPath(speed, 0.0))
    seen: list[tuple[bool, str | None, float]] = []
    world.observe(
        lambda: seen.append(
            (world.touching_gripper(name), world.driven_object, world.object_state(name).z)
        ),
        0.01,
    )
    result = robot.grasp(carry=TcpVelocity(vx=speed))  # the jaws close carried along
    world.observe(None)
    assert result.success and result.object_name == name
    touched = [(driven, z) for touching, driven, z in seen if touching]
    assert any(driven == name for driven, _ in touched)  # held by the pads, still driven
    assert world.driven_object is None  # lifted: the drive let go
    assert all(driven is None for _, driven, z in seen if z > 0.02)


def test_the_tray_rim_is_outside_the_image_and_keeps_a_pushed_object_in_view() -> None:
    """Renders are the same with and without the rim; a shoved apple stops inside the view."""
    from decograsp.cameras.sim import SimCamera
    from decograsp.experiments.scoring import in_image
    from decograsp.sim.scene import TRAY_INNER, TRAY_RIM_HEIGHT
    from decograsp.sim.world import Placement, SimWorld

    ends = {}
    for tray in (False, True):
        world = SimWorld(SceneConfig(background="brown", tray=tray))
        world.place([Placement("apple", 0.25, 0.0, 0.0), Placement("banana", -0.2, 0.2, 0.4)])
        world.settle(0.3)
        with SimCamera(world, depth=True) as camera:
            frame = camera.read()
            ends[tray, "rgb"], ends[tray, "depth"] = frame.rgb, frame.depth
            visible = in_image(camera.model)
        world.data.qvel[world.object_dof["apple"]] = 1.2  # 1.2 m/s towards +x
        world.settle(1.5)
        ends[tray] = world.object_state("apple")
        ends[tray, "seen"] = visible(ends[tray])
    assert np.array_equal(ends[False, "rgb"], ends[True, "rgb"])
    assert np.array_equal(ends[False, "depth"], ends[True, "depth"])
    assert not ends[False, "seen"] and ends[True, "seen"]
    assert ends[True].pose.x < TRAY_INNER and ends[True].z < TRAY_RIM_HEIGHT + 0.1
