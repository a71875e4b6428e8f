"""The vision loop (system.py) end to end on the simulated cell."""

import numpy as np

from decograsp.cameras.sim import SimCamera
from decograsp.perception.detect import OracleDetector
from decograsp.perception.tracking import named
from decograsp.policy.scripted import ScriptedController
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim import layouts
from decograsp.system import GraspingSystem, LoopSettings


def make_system(world, **settings) -> tuple[GraspingSystem, SimCamera]:
    camera = SimCamera(world)
    robot = SimUR5(world)
    system = GraspingSystem(
        camera,
        OracleDetector(world.class_of, camera.model),
        ScriptedController(),
        robot,
        wait=world.settle,
        settings=LoopSettings(**settings),
    )
    return system, camera


def test_the_loop_clears_a_two_object_scene(clean_world) -> None:
    layout = layouts.scattered(clean_world, np.random.default_rng(3), n_objects=2)
    layouts.apply(clean_world, layout)
    system, camera = make_system(clean_world)
    with camera:
        attempts = system.clear()
    assert [a.outcome for a in attempts] == ["grasped", "grasped"]
    assert clean_world.objects_on_table() == []
    assert all(a.steps >= 3 and a.compute_ms > 0 for a in attempts)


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
    assert attempt.outcome == "lost" and not attempt.success and attempt.steps == 3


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
