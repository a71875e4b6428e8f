"""Phases of a pick: every second of the cell's clock charged to exactly one phase."""

import pytest

from decograsp.robots.motion import RATED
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
