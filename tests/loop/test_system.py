"""The vision loop (system.py) end to end on the simulated cell."""

import math

import numpy as np
import pytest

from decograsp.cameras.sim import SimCamera
from decograsp.loop.clock import SimulatedClock
from decograsp.loop.config import AttemptLimits, LoopConfig
from decograsp.loop.system import GraspingSystem
from decograsp.perception.choose import named
from decograsp.perception.detect import OracleDetector
from decograsp.perception.tracking.views import MIN_VISIBLE
from decograsp.policy.scripted import ScriptedController
from decograsp.robots.base import HOVER_Z
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim import layouts
from decograsp.sim.world import Placement
from decograsp.types import Detection, ObjectPose


def make_system(world, latency: float = 0.0, **settings) -> tuple[GraspingSystem, SimCamera]:
    """``settings``: the loop's options and an attempt's limits, by name."""
    limits = {k: settings.pop(k) for k in list(settings) if k in AttemptLimits.__annotations__}
    camera = SimCamera(world)
    robot = SimUR5(world)
    system = GraspingSystem(
        camera,
        OracleDetector(world.class_of, camera.model),
        ScriptedController(),
        robot,
        clock=SimulatedClock(world.settle, latency),
        config=LoopConfig(**settings),
        limits=AttemptLimits(**limits),
    )
    return system, camera


def test_the_loop_clears_a_two_object_scene(clean_world) -> None:
    layout = layouts.scattered(clean_world, np.random.default_rng(3), n_objects=2)
    layouts.apply(clean_world, layout)
    system, camera = make_system(clean_world)
    heights: list[float] = []
    system.on_step = lambda: heights.append(system.robot.state().z)
    with camera:
        attempts = system.clear()
    assert [a.outcome for a in attempts] == ["grasped", "grasped"]
    assert clean_world.objects_on_table() == []
    assert all(a.steps >= 3 and a.compute_ms > 0 for a in attempts)
    # The policy acts at the hover height it was trained at, not at home (0.30 m).
    assert heights and max(abs(z - HOVER_Z) for z in heights) < 0.005


def test_semantic_choice_grasps_the_named_class(clean_world) -> None:
    layout = layouts.scattered(clean_world, np.random.default_rng(4), n_objects=3)
    layouts.apply(clean_world, layout)
    wanted = clean_world.class_of(layout.placements[1].name)
    system, camera = make_system(clean_world)
    with camera:
        attempt = system.grasp(named(wanted), wanted)
        missing = system.grasp(named("no_such_class"))
    assert attempt.target_class == wanted and attempt.success
    assert [s.class_name for s in clean_world.objects_on_table()].count(wanted) == 0
    assert missing.outcome == "nothing to grasp" and missing.steps == 0


def test_a_target_that_vanishes_is_given_up_after_the_lost_frames(clean_world) -> None:
    layout = layouts.scattered(clean_world, np.random.default_rng(5), n_objects=1)
    layouts.apply(clean_world, layout)
    system, camera = make_system(clean_world, lost_frames=2)
    name = layout.placements[0].name
    vanish = system.detector.detect

    def detect_then_vanish(frame):
        found = vanish(frame)
        clean_world.park(name)  # gone after the first frame
        return found

    system.detector.detect = detect_then_vanish  # type: ignore[method-assign]
    with camera:
        attempt = system.grasp()
    # The arm went from home to the hover height first, so every step read a new frame:
    # lost at the second step, after lost_frames = 2 frames without the target.
    assert attempt.outcome == "lost" and not attempt.success and attempt.steps == 2


def test_a_lost_target_is_looked_for_again_from_home_and_grasped(clean_world) -> None:
    layout = layouts.scattered(clean_world, np.random.default_rng(5), n_objects=1)
    for redetections, outcome in ((1, "grasped"), (0, "lost")):
        layouts.apply(clean_world, layout)
        system, camera = make_system(clean_world, lost_frames=2, redetections=redetections)
        see = system.detector.detect
        calls = {"n": 0}

        def blind_for_two_frames(frame, see=see, calls=calls):
            calls["n"] += 1
            return [] if calls["n"] in (2, 3) else see(frame)  # lost at the third step

        system.detector.detect = blind_for_two_frames  # type: ignore[method-assign]
        with camera:
            attempt = system.grasp()
        assert attempt.outcome == outcome, attempt
        assert attempt.success == (outcome == "grasped")


def test_a_target_partly_hidden_by_the_arm_at_home_is_chosen_from_the_clear_view(
    clean_world,
) -> None:
    # Right under the gripper at home a lemon is about a third hidden. A detector that
    # misses partly hidden objects (as Mask R-CNN may, with pale ones on a pale table)
    # sees nothing from home, however often it looks from there.
    lemon = next(n for n in clean_world.object_names if clean_world.class_of(n) == "lemon")
    clean_world.place([Placement(lemon, 0.0, -0.235, 0.0)])
    clean_world.settle(0.3)
    system, camera = make_system(clean_world)
    see = system.detector.detect
    system.detector.detect = lambda frame: [  # type: ignore[method-assign]
        d for d in see(frame) if d.mask_ratio >= MIN_VISIBLE
    ]
    with camera:
        attempt = system.grasp(named("lemon"), "lemon")
    assert attempt.outcome == "grasped", attempt
    assert clean_world.objects_on_table() == []


def test_a_phantom_only_the_clear_view_sees_is_not_chosen(clean_world) -> None:
    # The lemon under the gripper is partly hidden at home, so the loop looks again from
    # the clear view. Every view but home's "sees" a milk carton on the bare table, with a
    # larger mask ratio than the lemon's but a weak score (as Mask R-CNN once did, at
    # 0.54): home never saw it, so it is not believed, and the lemon is grasped.
    lemon = next(n for n in clean_world.object_names if clean_world.class_of(n) == "lemon")
    clean_world.place([Placement(lemon, 0.0, -0.235, 0.0)])
    clean_world.settle(0.3)
    system, camera = make_system(clean_world)
    see = system.detector.detect
    phantom = Detection("milk_carton", 0.54, ObjectPose(0.05, 0.05, 0.0), 1.29, False, 900, False)

    def see_a_phantom_from_the_clear_view(frame):
        found = see(frame)
        tcp = system.robot.state()
        at_home = math.dist((tcp.tcp.x, tcp.tcp.y, tcp.z), (0.0, -0.22, 0.30)) < 0.01
        return found if at_home else [*found, phantom]

    system.detector.detect = see_a_phantom_from_the_clear_view  # type: ignore[method-assign]
    with camera:
        attempt = system.grasp()
    assert attempt.target_class == "lemon" and attempt.outcome == "grasped", attempt


def test_a_fixed_latency_passes_once_per_control_step(clean_world) -> None:
    # A fixed latency is the compute time between a frame and its motion: the world must
    # move on by that much per step, not once for perception and again for the policy.
    layout = layouts.scattered(clean_world, np.random.default_rng(3), n_objects=1)
    layouts.apply(clean_world, layout)
    system, camera = make_system(clean_world, latency=0.1)
    waited: list[float] = []
    system.clock.wait = lambda seconds: (waited.append(seconds), clean_world.settle(seconds))[1]
    with camera:
        attempt = system.grasp()
    # Every step's, and the choosing look's: the world does not wait while a target is chosen.
    assert attempt.steps >= 3 and sum(waited) == pytest.approx(0.1 * (attempt.steps + 1))


@pytest.mark.slow
def test_aimed_grasps_catch_a_sliding_target_that_the_papers_rule_misses(clean_world) -> None:
    caught = {}
    for aim in (True, False):
        caught[aim] = 0
        for seed in range(10):
            layout = layouts.moving(clean_world, np.random.default_rng(seed), speed=0.02)
            layouts.apply(clean_world, layout)
            system, camera = make_system(clean_world, latency=0.1, aim=aim)
            with camera:
                caught[aim] += system.grasp().success
    # On 30 other scenes (benchmarks/velocity_models.py, BENCHMARKS.md): aimed 24, the
    # paper's rule 3; at 5 cm/s neither catches the mouse in the paper's loop (1 and 0).
    assert caught[True] >= 5, caught
    assert caught[True] - caught[False] >= 4, caught
