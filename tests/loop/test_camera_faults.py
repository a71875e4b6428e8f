"""A camera that fails mid-attempt stops the loop with its typed error, and the arm with it.

REFERENCE.md: "camera | no frame, stale frame, all-zero frame | CameraTimeout/StaleFrame;
no motion". The RealSense adapter raises those errors (tests/cameras/test_realsense.py);
this pins what the loop does with them: the error reaches the caller unchanged and no
motion is commanded after the failed read.
"""

from __future__ import annotations

import numpy as np
import pytest

from decograsp.cameras.sim import SimCamera
from decograsp.errors import CameraError, CameraTimeout, StaleFrame
from decograsp.loop.clock import SimulatedClock
from decograsp.loop.system import GraspingSystem
from decograsp.perception.detect import OracleDetector
from decograsp.policy.scripted import ScriptedController
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim import layouts
from decograsp.types import Frame

MOTIONS = ("move_to", "move_by", "grasp", "place_outside", "home", "set_joints", "clear_view")


class FailingCamera(SimCamera):
    """The simulated camera, until its ``fail_at``-th read raises ``error``."""

    def __init__(self, world, fail_at: int, error: CameraError) -> None:
        super().__init__(world)
        self.fail_at, self.error, self.reads = fail_at, error, 0
        self.log: list[str] = []

    def read(self) -> Frame:
        self.reads += 1
        if self.reads >= self.fail_at:
            self.log.append("camera failed")
            raise self.error
        return super().read()


class LoggedRobot(SimUR5):
    """The simulated arm, logging every motion command into the camera's log."""

    def __init__(self, world, log: list[str]) -> None:
        super().__init__(world)
        self.log = log
        for name in MOTIONS:
            method = getattr(self, name)
            setattr(self, name, self._logged(name, method))

    def _logged(self, name, method):
        def call(*args, **kwargs):
            self.log.append(name)
            return method(*args, **kwargs)

        return call


@pytest.mark.parametrize(
    "error", [CameraTimeout("no frame in 1000 ms"), StaleFrame("frame 7 seen twice")]
)
@pytest.mark.parametrize("fail_at", [1, 4])
def test_a_failed_read_raises_through_the_loop_and_no_motion_follows(
    clean_world, error: CameraError, fail_at: int
) -> None:
    layouts.apply(
        clean_world, layouts.scattered(clean_world, np.random.default_rng(3), n_objects=2)
    )
    camera = FailingCamera(clean_world, fail_at, error)
    robot = LoggedRobot(clean_world, camera.log)
    system = GraspingSystem(
        camera,
        OracleDetector(clean_world.class_of, camera.model),
        ScriptedController(),
        robot,
        clock=SimulatedClock(clean_world.settle, 0.0),
    )
    with camera, pytest.raises(type(error)) as raised:
        system.clear()
    assert raised.value is error
    assert camera.log[-1] == "camera failed"  # nothing commanded after the failure
    if fail_at > 1:
        assert any(m in camera.log for m in MOTIONS)  # the arm was moving until then
