"""The UR5 adapter fails closed, in bounded time, against a misbehaving ur_rtde fake.

Hung calls (a process that must still exit, a stop that must still go out), a lost link on
the receive or the control side, any exception type, and recovery through a link that is
still failing. Every fault must end in a :class:`RobotError`, and after it no call at all
may reach the driver until :meth:`UR5Robot.recover` succeeds.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from decograsp.errors import ConfigError, RobotError
from decograsp.robots.rg2 import RG2Gripper
from decograsp.robots.safety import CartesianTarget
from decograsp.robots.units import BaseFromTable
from decograsp.robots.ur5_rtde import UR5Robot
from fakes.compute_box import FakeComputeBox
from fakes.ur_rtde import FakeUR

FRAME = BaseFromTable.planar(0.42, 0.0, 0.0, math.pi / 2)
HOME = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
HERE = CartesianTarget(0.0, 0.0, 0.18, 0.0)
DEADLINE = 0.3
TESTS = Path(__file__).resolve().parents[1]

Make = Callable[..., tuple[UR5Robot, FakeUR, FakeComputeBox]]


@pytest.fixture()
def cell() -> Iterator[Make]:
    """Builds executing robots on fakes; every hang still pending is released at the end."""
    fakes: list[FakeUR] = []

    def make(**ur: object) -> tuple[UR5Robot, FakeUR, FakeComputeBox]:
        fake, box = FakeUR(FRAME, **ur), FakeComputeBox(object_width=0.05)
        fakes.append(fake)
        gripper = RG2Gripper("box", client_factory=box)
        robot = UR5Robot(
            "ur", gripper, FRAME, HOME, execute=True, deadline=DEADLINE, rtde=fake.modules()
        )
        return robot, fake, box

    yield make
    for fake in fakes:
        fake.release()


def commands(robot: UR5Robot) -> list[Callable[[], object]]:
    """Every public command of the adapter."""
    return [
        lambda: robot.move_to(HERE),
        lambda: robot.move_by(0.01, 0.0, 0.0),
        robot.home,
        lambda: robot.set_joints(HOME),
        robot.state,
        robot.current_target,
        robot.open_gripper,
        robot.grasp,
        robot.place_outside,
    ]


def assert_refused_without_driver_calls(robot: UR5Robot, fake: FakeUR, box: FakeComputeBox):
    calls, requests = list(fake.calls), len(box.requests)
    for command in commands(robot):
        with pytest.raises(RobotError, match="faulted"):
            command()
    assert fake.calls == calls  # not even a status read reached the driver
    assert len(box.requests) == requests


def wait_until_returned(robot: UR5Robot) -> None:
    """Wait (briefly) for released fake calls to leave the driver."""
    deadline = time.monotonic() + 2.0
    while robot.link.guard.still_running() and time.monotonic() < deadline:
        time.sleep(0.01)


# -- a hung call: the process exits, the stop goes out ----------------------------------

SCRIPT = """
import math, sys, time
import numpy as np
from decograsp.errors import ConfigError, RobotError
from decograsp.robots.rg2 import RG2Gripper
from decograsp.robots.safety import CartesianTarget
from decograsp.robots.units import BaseFromTable
from decograsp.robots.ur5_rtde import UR5Robot
from fakes.compute_box import FakeComputeBox
from fakes.ur_rtde import FakeUR

frame = BaseFromTable.planar(0.42, 0.0, 0.0, math.pi / 2)
# math.inf: the call blocks on an Event nobody sets, and no stop ends it either.
fake = FakeUR(frame, hang={sys.argv[1]: math.inf}, stop_interrupts_motion=False)
gripper = RG2Gripper("box", client_factory=FakeComputeBox())
robot = UR5Robot("ur", gripper, frame, np.zeros(6), execute=True, deadline=0.5,
                 rtde=fake.modules())
t0 = time.monotonic()
try:
    robot.connect()
    robot.move_to(CartesianTarget(0.0, 0.0, 0.18, 0.0))
except RobotError as e:
    print(f"raised {time.monotonic() - t0:.3f}: {e}")
robot.close()
print("calls", " ".join(fake.calls))
print("end", time.time(), flush=True)
"""


@pytest.mark.parametrize("hung", ["RTDEReceiveInterface", "isProtectiveStopped", "moveL"])
def test_a_hung_driver_call_raises_at_the_deadline_and_the_process_still_exits(hung) -> None:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]),
    }
    # Without daemon threads the interpreter waits for the hung call at exit: forever.
    try:
        done = subprocess.run(
            [sys.executable, "-c", SCRIPT, hung],
            capture_output=True,
            text=True,
            timeout=30,
            env=env,
            check=False,
        )
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"the process did not exit; its output: {e.stdout!r}")
    exited = time.time()
    assert done.returncode == 0, done.stderr
    lines = {line.split(" ", 1)[0]: line.split(" ", 1)[1] for line in done.stdout.splitlines()}
    raised_after = float(lines["raised"].split(":")[0])
    assert f"{hung} did not return within 0.5 s" in lines["raised"]
    assert 0.5 <= raised_after < 1.2  # at the deadline, not at the hang's end
    assert exited - float(lines["end"]) < 2.0  # the process exits at once, hung call or not
    calls = lines["calls"].split()
    if hung == "moveL":  # control was taken: the stop went out behind the stuck motion
        assert calls.index("stopL") > calls.index("moveL")
        assert {"stopScript", "disconnect", "r_disconnect"} <= set(calls)


@pytest.mark.parametrize("stop_interrupts_motion", [True, False], ids=["stop-ends-it", "dead"])
def test_close_sends_the_stop_while_move_l_hangs_and_returns_in_bounded_time(
    cell: Make, stop_interrupts_motion: bool
) -> None:
    robot, fake, _ = cell(hang={"moveL": math.inf}, stop_interrupts_motion=stop_interrupts_motion)
    robot.connect()
    t0 = time.monotonic()
    with pytest.raises(RobotError, match=r"moveL did not return within 0\.3 s"):
        robot.move_to(HERE)
    assert time.monotonic() - t0 < DEADLINE + 0.5
    t0 = time.monotonic()
    robot.close()
    # Four calls at most, each waited for at most the deadline (none of them hangs here).
    assert time.monotonic() - t0 < 4 * DEADLINE
    after = fake.calls[fake.calls.index("moveL") + 1 :]
    assert after[:3] == ["stopL", "stopScript", "disconnect"] and "r_disconnect" in after


def test_recover_refuses_while_a_hung_call_is_still_inside_the_driver(cell: Make) -> None:
    robot, fake, _ = cell(hang={"moveL": math.inf}, stop_interrupts_motion=False)
    robot.connect()
    with pytest.raises(RobotError, match="moveL did not return"):
        robot.move_to(HERE)
    calls = len(fake.calls)
    with pytest.raises(RobotError, match="moveL from before is still running"):
        robot.recover()
    assert len(fake.calls) == calls  # refused before asking the driver anything
    fake.hang.clear()
    fake.release()  # the driver finally returns
    wait_until_returned(robot)
    robot.recover()
    robot.move_to(HERE)


# -- a lost link: latched, typed, nothing more sent -------------------------------------

LINK_FAULTS = [
    pytest.param({"fail": {"isProtectiveStopped": RuntimeError("RTDE receive: lost")}},
                 "isProtectiveStopped failed: RuntimeError", id="status-raises"),
    pytest.param({"fail": {"isEmergencyStopped": OSError("socket closed")}},
                 "isEmergencyStopped failed: OSError", id="any-exception-type"),
    pytest.param({"hang": {"isProtectiveStopped": math.inf}},
                 r"isProtectiveStopped did not return within 0\.3 s", id="status-hangs"),
    pytest.param({"receive_connected": False}, "receive link is down", id="receive-down"),
    pytest.param({"control_connected": False}, "control link is down", id="control-down"),
    pytest.param({"fail": {"r_isConnected": ValueError("bad state")}},
                 "receive isConnected failed: ValueError", id="isconnected-raises"),
    pytest.param({"fail": {"kickWatchdog": RuntimeError("lost")}},
                 "kickWatchdog failed", id="watchdog-kick-raises"),
    pytest.param({"fail": {"getActualTCPPose": RuntimeError("lost")}},
                 "getActualTCPPose failed", id="pose-read-raises"),
]  # fmt: skip


def inject(fake: FakeUR, fault: dict[str, object]) -> None:
    for key, value in fault.items():
        if isinstance(value, dict):
            getattr(fake, key).update(value)
        else:
            setattr(fake, key, value)


@pytest.mark.parametrize(("fault", "message"), LINK_FAULTS)
def test_a_lost_link_latches_a_fault_and_no_further_call_reaches_the_driver(
    cell: Make, fault: dict[str, object], message: str
) -> None:
    robot, fake, box = cell()
    robot.connect()
    inject(fake, fault)
    with pytest.raises(RobotError, match=message):
        robot.move_by(0.01, 0.0, 0.0)
    assert "moveL" not in fake.calls  # the fault was seen before the motion
    assert_refused_without_driver_calls(robot, fake, box)


@pytest.mark.parametrize(("fault", "message"), LINK_FAULTS)
def test_recover_through_a_still_failing_link_keeps_the_fault(
    cell: Make, fault: dict[str, object], message: str
) -> None:
    robot, fake, box = cell()
    robot.connect()
    inject(fake, fault)
    with pytest.raises(RobotError):
        robot.move_to(HERE)
    # The same call fails again (a hung one: recover sees it still inside the driver).
    with pytest.raises(RobotError, match=message.split()[0]):
        robot.recover()
    assert_refused_without_driver_calls(robot, fake, box)
    fake.fail.clear()  # the operator fixed the link
    fake.hang.clear()
    fake.release()
    fake.receive_connected = fake.control_connected = True
    wait_until_returned(robot)
    robot.recover()
    robot.move_to(HERE)
    assert fake.calls.count("moveL") == 1 and "reuploadScript" in fake.calls


def test_the_deadline_must_be_finite_and_positive() -> None:
    for deadline in (math.inf, math.nan, 0.0, -1.0):
        with pytest.raises(ConfigError, match="deadline"):
            UR5Robot("ur", RG2Gripper("box"), FRAME, HOME, deadline=deadline)


def test_a_failure_during_connect_closes_what_was_opened(cell: Make) -> None:
    robot, fake, _ = cell(fail={"setWatchdog": RuntimeError("script not running")})
    with pytest.raises(RobotError, match="setWatchdog failed"):
        robot.connect()
    assert {"stopL", "stopScript", "disconnect", "r_disconnect"} <= set(fake.calls)
    with pytest.raises(RobotError, match="not connected"):
        robot.move_to(HERE)


# -- shared/REFERENCE.md's row, pinned --------------------------------------------------


@pytest.mark.parametrize(
    "fault",
    [
        pytest.param({"stop_after_moves": 1}, id="protective-stop"),
        pytest.param({"disconnected": True}, id="disconnect"),
        pytest.param({"hang": {"moveL": math.inf}}, id="hang"),
    ],
)
def test_reference_robot_stop_disconnect_hang_typed_error_no_more_commands_no_retry(
    cell: Make, fault: dict[str, object]
) -> None:
    robot, fake, box = cell()
    robot.connect()
    inject(fake, fault)
    with pytest.raises(RobotError):  # typed: never a raw RuntimeError or a hang
        robot.move_to(HERE)
    assert fake.calls.count("moveL") <= 1  # no automatic retry
    assert_refused_without_driver_calls(robot, fake, box)  # no further commands
