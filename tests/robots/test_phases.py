"""Phases of a pick: every second of the cell's clock charged to exactly one phase."""

import itertools
from dataclasses import replace

import numpy as np
import pytest

from decograsp.robots.base import GRASP_Z
from decograsp.robots.motion import CONTACT_HEIGHT, RATED
from decograsp.robots.phases import Phase, Timeline
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim.world import Placement, SimWorld


class Ticks:
    """A clock the test sets by hand."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_a_nested_phase_returns_to_the_one_it_interrupted() -> None:
    clock = Ticks()
    timeline = Timeline(clock)
    with timeline.during(Phase.approach):
        clock.t = 2.0
        with timeline.during(Phase.perception):
            clock.t = 2.5
        assert timeline.phase == Phase.approach
        clock.t = 4.0
    assert timeline.phase is None
    clock.t = 9.0  # outside every phase: charged to none
    assert timeline.stop() == {"approach": 3.5, "perception": 0.5}


def test_a_timeline_without_a_clock_records_nothing() -> None:
    timeline = Timeline()
    with timeline.during(Phase.descent):
        pass
    assert timeline.stop() == {}


@pytest.mark.slow
def test_a_simulated_pick_charges_all_its_time_to_its_phases(world: SimWorld) -> None:
    robot = SimUR5(world, profile=RATED)
    world.reset()
    world.place([Placement("corn", 0.05, 0.02, 0.3)])
    world.settle(0.5)
    robot.move_to_hover(world.object_state("corn").pose)
    t0 = world.time
    robot.timeline = Timeline(lambda: world.time - t0)
    with robot.timeline.during(Phase.approach):  # the loop's phase around the arm's
        assert robot.grasp().success
        assert robot.place_outside() == ("corn",)
    seconds = robot.timeline.stop()
    arm = ("descent", "close", "lift", "carry", "release", "return")
    assert all(seconds[p] > 0 for p in arm), seconds
    assert sum(seconds.values()) == pytest.approx(world.time - t0, abs=1e-9)
    assert seconds.get("approach", 0.0) < 1e-9  # the arm's phases cover its motions whole


def rest_between_lift_and_release(world: SimWorld, profile) -> float:
    """Seconds the TCP stood still after the lift's gentle leg and before the release."""
    robot = SimUR5(world, profile=profile)
    world.reset()
    world.place([Placement("corn", 0.05, 0.02, 0.3)])
    world.settle(0.5)
    robot.move_to_hover(world.object_state("corn").pose)
    robot.timeline = Timeline(lambda: world.time)
    samples: list[tuple[str | None, float, np.ndarray]] = []
    world.observe(
        lambda: samples.append((robot.timeline.phase, world.time, world.tcp_position())), 0.01
    )
    try:
        assert robot.grasp().success
        assert robot.place_outside(home=False) == ("corn",)
    finally:
        world.observe(None)
    rest = 0.0
    for (phase, t0, p0), (_, t1, p1) in itertools.pairwise(samples):
        past_gentle = p0[2] > GRASP_Z + CONTACT_HEIGHT + 0.01
        moving = np.linalg.norm(p1 - p0) / (t1 - t0) > 0.005
        if phase in ("lift", "carry") and past_gentle and not moving:
            rest += t1 - t0
    return rest


@pytest.mark.slow
def test_a_blended_transfer_does_not_wait_on_its_way_to_the_drop_zone(world: SimWorld) -> None:
    assert RATED.blended
    assert rest_between_lift_and_release(world, RATED) < 0.05
    # The same arm, each leg to rest: it waits for its servos at the top and over the drop.
    assert rest_between_lift_and_release(world, replace(RATED, blended=False)) > 0.25
