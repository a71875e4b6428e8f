"""The failure memory (memory.py) alone and in the loop's clearing run."""

import math

import numpy as np

from builders import det
from decograsp.cameras.sim import SimCamera
from decograsp.loop.clock import SimulatedClock
from decograsp.loop.config import LoopConfig
from decograsp.loop.memory import FailureMemory
from decograsp.loop.system import GraspingSystem
from decograsp.perception.choose import largest_mask_ratio, preferring
from decograsp.perception.detect import OracleDetector
from decograsp.policy.scripted import ScriptedController
from decograsp.robots.base import GRASP_Z
from decograsp.robots.safety import TcpVelocity
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim.world import Placement
from decograsp.types import Detection, GraspResult, ObjectPose


def test_an_object_is_matched_by_class_and_place_and_forgotten_once_grasped() -> None:
    memory = FailureMemory()
    memory.record(det("apple", 0.10, 0.0), 0, success=False)
    assert memory.failures(det("apple", 0.12, 0.01)) == 1  # nudged by the failed grasp
    assert memory.failures(det("banana", 0.10, 0.0)) == 0  # another class
    assert memory.failures(det("apple", 0.20, 0.0)) == 0  # another place
    memory.record(det("apple", 0.12, 0.01), 3, success=False)
    assert memory.tried(det("apple", 0.12, 0.0)) == {0, 3}
    memory.record(det("apple", 0.12, 0.01), 1, success=True)
    assert memory.objects == []


def test_a_twice_failed_object_goes_last_and_a_spent_one_is_not_chosen() -> None:
    memory = FailureMemory()
    hard, easy = det("apple", 0.10, 0.0, ratio=0.95), det("lemon", -0.10, 0.0, ratio=0.5)
    choose = memory.prefer(largest_mask_ratio)
    memory.record(hard, 0, success=False)
    assert choose([hard, easy]) is hard  # one failure: it is still the least hidden
    memory.record(hard, 1, success=False)
    assert choose([hard, easy]) is easy
    assert choose([hard]) is hard  # nothing else left: it is tried once more
    memory.record(hard, 2, success=False)
    assert choose([hard]) is None


def test_preferring_skips_failing_detections_lazily_and_falls_back_to_all() -> None:
    a, b, c = det("a", 0, 0, ratio=0.9), det("b", 0.1, 0, ratio=0.6), det("c", 0.2, 0, ratio=0.3)
    asked: list[str] = []

    def free(d: Detection) -> bool:
        asked.append(d.class_name)
        return d is not a

    assert preferring(largest_mask_ratio, free)([a, b, c]) is b
    assert asked == ["a", "b"]  # c was never checked
    assert preferring(largest_mask_ratio, lambda d: False)([a, b, c]) is a


class GripsNothingAt(SimUR5):
    """A robot whose gripper slips on everything near ``where``; it logs every grasp."""

    def __init__(self, world, where: tuple[float, float]) -> None:
        super().__init__(world)
        self.where = where
        self.grasps: list[tuple[float, float, float, float]] = []

    def grasp(
        self,
        at: ObjectPose | None = None,
        z: float = GRASP_Z,
        opening: float | None = None,
        carry: TcpVelocity | None = None,
        contact: float | None = None,
    ) -> GraspResult:
        assert at is not None and carry is None
        self.grasps.append((at.x, at.y, at.theta, z))
        if math.hypot(at.x - self.where[0], at.y - self.where[1]) < 0.05:
            self.move_by(0.0, 0.0, 0.0, -0.05)  # down and back up, holding nothing
            return GraspResult(False, 0.0, 0.0, None, True)
        return super().grasp(at, z, opening, carry, contact)


def test_a_failed_grasp_is_not_repeated_unchanged_and_the_other_object_goes_first(
    clean_world,
) -> None:
    clean_world.place(
        [Placement("apple", 0.0, 0.05, 0.0), Placement("remote_control", -0.15, -0.10, 0.3)]
    )
    clean_world.settle(0.3)
    camera = SimCamera(clean_world)
    robot = GripsNothingAt(clean_world, (0.0, 0.05))
    system = GraspingSystem(
        camera,
        OracleDetector(clean_world.class_of, camera.model),
        ScriptedController(),
        robot,
        clock=SimulatedClock(clean_world.settle, 0.0),
        config=LoopConfig(memory=True),
    )
    with camera:
        attempts = system.clear(max_failures=3)
    on_apple = [g for g in robot.grasps if math.hypot(g[0], g[1] - 0.05) < 0.05]
    assert [a.target_class for a in attempts].count("apple") == len(on_apple) == 3
    assert (
        len({(round(x, 3), round(y, 3), round(t, 2), round(z, 3)) for x, y, t, z in on_apple}) == 3
    )
    order = [a.target_class for a in attempts]
    assert order.index("remote_control") <= 2  # after at most two failures on the apple
    assert [a.success for a in attempts if a.target_class == "remote_control"] == [True]
    assert len(attempts) == 4 and [o.class_name for o in clean_world.objects_on_table()] == [
        "apple"
    ]
    assert np.isfinite([a.compute_ms for a in attempts]).all()
    # The records say which grasp each attempt made: three variants on the apple.
    assert len({a.variant for a in attempts if a.target_class == "apple"}) == 3
    assert all(a.grasp is not None and a.grasp[3] == GRASP_Z for a in attempts)
