"""Honest measurement: the simulator removes only what the robot placed, every grasp is
scored on its target, every object has a fate, and the seed splits are disjoint."""

from dataclasses import replace

import numpy as np
import pytest

from builders import attempt
from decograsp.experiments.records import TrialRecord
from decograsp.experiments.scoring import instance_of, object_fates, rates, summarise
from decograsp.experiments.specs import SPECS
from decograsp.robots.sim_ur5 import DROP_ZONE_X, SimUR5
from decograsp.sim.world import Placement, SimWorld
from decograsp.types import Attempt, Detection, ObjectPose


@pytest.fixture(scope="module")
def stacked() -> tuple[SimWorld, SimUR5]:
    """A soap bar resting on a milk carton (7 cm up), a potato apart, a sponge on the floor
    beyond the table's edge on the drop-zone side."""
    world = SimWorld()
    world.place(
        [
            Placement("milk_carton", 0.0, 0.1, 0.0),
            Placement("soap_bar", 0.0, 0.1, 0.0, z=0.072),
            Placement("potato", 0.1, -0.1, 0.3),
            Placement("sponge", 0.66, 0.0, 0.0, z=0.05),
        ]
    )
    world.settle(1.0)
    return world, SimUR5(world)


def grasp_and_place(robot: SimUR5, name: str):
    robot.move_to_hover(robot.world.object_state(name).pose)
    result = robot.grasp()
    return result, robot.place_outside()


def test_only_what_the_robot_released_in_the_drop_zone_is_removed(stacked) -> None:
    world, robot = stacked
    result, removed = grasp_and_place(robot, "potato")
    assert result.lifted == ("potato",) and removed == ("potato",)
    assert not world.object_state("potato").on_table
    # The soap bar resting on the carton (z 7 cm) stays where physics put it.
    soap = world.object_state("soap_bar")
    assert soap.on_table and soap.z > 0.06
    # The sponge on the floor past the table's edge was never carried: it stays there,
    # although it lies beyond the drop zone's edge.
    sponge = world.object_state("sponge")
    assert sponge.pose.x > DROP_ZONE_X and sponge.z < -0.05 and not sponge.on_table
    fates = object_fates(
        ["potato", "soap_bar", "sponge"],
        [attempt("potato", target_instance="potato", removed=removed)],
        world.object_state,
        lambda s: True,
    )
    assert fates == {"potato": "grasped", "soap_bar": "left", "sponge": "fell_off"}


def test_a_double_lift_lists_both_objects_and_both_are_removed(stacked) -> None:
    world, robot = stacked
    result, removed = grasp_and_place(robot, "milk_carton")
    assert set(result.lifted) == {"milk_carton", "soap_bar"} == set(removed)
    assert result.object_name == "milk_carton"  # the one the jaws held
    for name in removed:
        assert not world.object_state(name).on_table
    record = attempt("milk", target_instance="milk_carton", removed=removed)
    fates = object_fates(["milk_carton", "soap_bar"], [record], world.object_state, bool)
    assert fates == {"milk_carton": "grasped", "soap_bar": "lifted_with_other"}


def grasp(target: str | None, lifted: tuple[str, ...]) -> Attempt:
    held = bool(lifted)
    outcome = "grasped" if held else "missed"
    return attempt("x", outcome, target_instance=target, lifted=lifted, removed=lifted)


def trial(attempts=(), **fields) -> TrialRecord:
    return TrialRecord(0, fields.pop("background", "white"), None, 1, 0, False, attempts, **fields)


def test_a_lifted_neighbour_is_a_miss_of_its_attempt_but_counts_as_lifted_any() -> None:
    attempts = [
        grasp("apple", ("apple",)),
        grasp("apple_1", ("banana",)),  # the neighbour came up instead
        grasp(None, ("lemon",)),  # a phantom target; something else was lifted
        grasp("carrot", ()),
        attempt("corn", "lost", steps=9, target_instance="corn", lifted=(), removed=()),
    ]
    r = rates([trial(tuple(attempts), fates={})], SPECS["multi-object"])
    assert r.grasps == (1, 4) and r.grasp_success == 0.25
    assert r.lifted_any == 0.75
    assert r.no_grasps == (1, 5) and r.no_grasp_rate == 0.2


def test_remove_completion_agrees_with_the_fates() -> None:
    def ended(*fates: str) -> TrialRecord:
        return trial(background="brown", fates={f"o{i}": f for i, f in enumerate(fates)})

    trials = [ended("grasped", "lifted_with_other"), ended("grasped", "out_of_view")]
    trials.append(ended("grasped", "fell_off"))
    r = summarise(trials, SPECS["clutter"])
    assert r.cleared == (1, 3)
    assert r.fates == {
        "grasped": 3,
        "lifted_with_other": 1,
        "fell_off": 1,
        "out_of_view": 1,
        "left": 0,
    }


def test_disturbance_recovery_counts_disturbed_trials_and_shows_undisturbed_failures() -> None:
    def run(disturbed: bool, success: bool) -> TrialRecord:
        return replace(trial(background="w", success=success), disturbed=disturbed)

    trials = [run(True, True), run(True, False), run(False, False), run(False, True)]
    r = summarise(trials, SPECS["disturbance"])
    assert r.recovery_rate == 0.5 and r.n_disturbed == 2
    assert r.undisturbed_failures == (1, 2)


def detection(mask: np.ndarray, scale: tuple[float, float] = (1.0, 1.0)) -> Detection:
    pose = ObjectPose(0.0, 0.0, 0.0)
    return Detection("apple", 0.9, pose, 1.0, False, int(mask.sum()), False, mask, scale)


def test_a_detection_is_the_instance_most_of_its_mask_lies_on() -> None:
    ids = np.full((60, 60), -1, dtype=np.int32)
    ids[10:30, 10:30] = 0
    ids[30:50, 10:30] = 1
    names = ("apple", "lemon")
    mask = np.zeros((60, 60), dtype=bool)
    mask[12:34, 12:28] = True  # mostly on the apple, a little on the lemon
    assert instance_of(detection(mask), ids, names) == "apple"
    # The same mask at half resolution (the network's), two image pixels per mask pixel.
    assert instance_of(detection(mask[::2, ::2], (2.0, 2.0)), ids, names) == "apple"
    phantom = np.zeros((60, 60), dtype=bool)
    phantom[40:60, 40:60] = True  # bare table
    assert instance_of(detection(phantom), ids, names) is None
    across = np.zeros((60, 60), dtype=bool)
    across[20:40, 10:30] = True  # half on each, and a quarter of it nowhere
    across[20:40, 30:40] = True
    assert instance_of(detection(across), ids, names) is None
