"""The pipelined loop: the next target chosen from above the drop zone, no return home."""

import math
import time

import numpy as np
import pytest

from decograsp.cameras.sim import SimCamera
from decograsp.loop.clock import WallClock
from decograsp.loop.config import LoopConfig
from decograsp.loop.system import GraspingSystem
from decograsp.loop.view import LoopView
from decograsp.perception.detect import OracleDetector
from decograsp.policy.scripted import ScriptedController
from decograsp.robots.base import HOVER_Z
from decograsp.robots.phases import Timeline
from decograsp.robots.sim_ur5 import DROP_ZONE_X, SimUR5
from decograsp.sim import layouts


class Choices(LoopView):
    """Where the arm was when each target was chosen, and where each attempt's steps began."""

    def __init__(self) -> None:
        self.last_look_x = math.nan
        self.chosen_from: list[float] = []
        self.first_steps: list[tuple[float, float, float]] = []  # |TCP - target| m, TCP z
        self._stepped = False

    def looked(self, frame, detections) -> None:
        self.last_look_x = frame.arm.tcp.x

    def chose(self, target) -> None:
        self.chosen_from.append(self.last_look_x)
        self._target, self._stepped = target.pose, False

    def stepped(self, tracked, arm, action, fired) -> None:
        if not self._stepped:
            gap = math.hypot(arm.tcp.x - self._target.x, arm.tcp.y - self._target.y)
            self.first_steps.append((gap, arm.z, fired))
            self._stepped = True


def run(world, pipeline: bool) -> tuple[list, Choices, list[str]]:
    layouts.apply(world, layouts.scattered(world, np.random.default_rng(3), n_objects=2))
    camera = SimCamera(world)
    robot = SimUR5(world)
    homes: list[str] = []
    home = robot.home
    robot.home = lambda: (homes.append("home"), home())[1]  # type: ignore[method-assign]
    view = Choices()
    system = GraspingSystem(
        camera,
        OracleDetector(world.class_of, camera.model),
        ScriptedController(),
        robot,
        clock=WallClock(),
        config=LoopConfig(pipeline=pipeline),
        view=view,
    )
    with camera:
        attempts = system.clear()
    return attempts, view, homes


def test_the_next_target_is_chosen_before_the_arm_returns_over_the_table(clean_world) -> None:
    attempts, view, homes = run(clean_world, pipeline=True)
    assert [a.outcome for a in attempts] == ["grasped", "grasped"]
    # The first target from home; the second, and the look that found the table empty,
    # from above the drop zone, out of the camera's view: the arm never went home.
    assert view.chosen_from[0] < DROP_ZONE_X <= view.chosen_from[1]
    assert homes == []
    # Each attempt's first step starts at the hover height, straight above its target.
    for gap, z, _ in view.first_steps:
        assert gap < 0.01 and abs(z - HOVER_Z) < 0.005


def test_the_papers_loop_returns_home_and_steps_from_there(clean_world) -> None:
    attempts, view, homes = run(clean_world, pipeline=False)
    assert [a.outcome for a in attempts] == ["grasped", "grasped"]
    assert all(x < DROP_ZONE_X for x in view.chosen_from)
    assert len(homes) == 3  # after each pick, and after the clear view of the empty table
    assert all(gap > 0.01 for gap, _, _ in view.first_steps)


class SlowDetector:
    """The oracle, taking ``seconds`` of real compute per look (a Mask R-CNN pass)."""

    def __init__(self, detector: OracleDetector, seconds: float) -> None:
        self.detector, self.seconds, self.looks = detector, seconds, 0

    def detect(self, frame):
        self.looks += 1
        time.sleep(self.seconds)
        return self.detector.detect(frame)


def test_a_look_while_the_arm_waits_advances_the_cells_clock_by_its_measured_time(
    clean_world,
) -> None:
    layouts.apply(
        clean_world, layouts.scattered(clean_world, np.random.default_rng(3), n_objects=1)
    )
    camera = SimCamera(clean_world)
    robot = SimUR5(clean_world)
    detector = SlowDetector(OracleDetector(clean_world.class_of, camera.model), 0.05)
    system = GraspingSystem(
        camera, detector, ScriptedController(), robot, clock=WallClock(),
        config=LoopConfig(pipeline=True),
    )  # fmt: skip
    t0 = clean_world.time
    robot.timeline = Timeline(lambda: clean_world.time - t0 + system.eyes.compute_s)
    with camera:
        assert system.grasp().success
    seconds = robot.timeline.stop()
    # Every look's sleep is on the clock, as the arm's wait; the arm's motions are not.
    assert seconds["perception"] >= 0.05 * detector.looks
    assert seconds["perception"] == pytest.approx(system.eyes.compute_s)
    assert sum(seconds.values()) == pytest.approx(clean_world.time - t0 + system.eyes.compute_s)
