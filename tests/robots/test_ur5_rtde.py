"""The UR5 adapter against faithful fakes of ur_rtde and the Compute Box (no network)."""

import math
import time
from dataclasses import replace

import numpy as np
import pytest

from decograsp.errors import GripperError, RobotError, SafetyViolation
from decograsp.robots.motion import PENDANT, RATED
from decograsp.robots.rg2 import RG2Gripper
from decograsp.robots.safety import CartesianTarget, TcpVelocity
from decograsp.robots.units import BaseFromTable
from decograsp.robots.ur5_rtde import UR5Robot
from fakes.compute_box import FakeComputeBox
from fakes.ur_rtde import FakeUR, table_xy

FRAME = BaseFromTable.planar(0.42, 0.0, 0.0, math.pi / 2)
HOME = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])


def make(execute: bool = True, box: FakeComputeBox | None = None, deadline: float = 2.0, **ur):
    fake = FakeUR(FRAME, **ur)
    gripper = RG2Gripper("box", client_factory=box or FakeComputeBox(object_width=0.05))
    robot = UR5Robot(
        "ur", gripper, FRAME, HOME, execute=execute, deadline=deadline, rtde=fake.modules()
    )
    return robot, fake


def test_moves_go_to_the_base_frame_and_the_state_comes_back_in_the_table_frame() -> None:
    robot, fake = make()
    with robot.connect():
        robot.move_to(CartesianTarget(0.1, 0.05, 0.18, 0.4))
        np.testing.assert_allclose(table_xy(fake), [0.1, 0.05], atol=1e-9)
        state = robot.state()
        assert (state.tcp.x, state.tcp.y, state.z) == pytest.approx((0.1, 0.05, 0.18))
        assert state.tcp.theta == pytest.approx(0.4)
        robot.move_by(0.02, 0.0, 0.0)
        assert robot.state().tcp.x == pytest.approx(0.12)
        result = robot.grasp()
        assert result.success and result.finger_width == pytest.approx(0.05, abs=1e-3)
    assert "stopL" in fake.calls and "disconnect" in fake.calls


def test_protective_stop_mid_motion_faults_and_nothing_more_is_sent() -> None:
    robot, fake = make(stop_after_moves=2)
    robot.connect()
    robot.move_to(CartesianTarget(0.0, 0.0, 0.18, 0.0))
    with pytest.raises(RobotError, match="protective"):
        robot.move_to(CartesianTarget(0.05, 0.0, 0.18, 0.0))
    sent = fake.calls.count("moveL")
    for command in (lambda: robot.move_by(0.01, 0, 0), robot.home, robot.state):
        with pytest.raises(RobotError, match=r"stop|faulted"):
            command()
    assert fake.calls.count("moveL") == sent  # no retry, no further motion
    with pytest.raises(RobotError, match="still stopped"):
        robot.recover()
    fake.protective = False  # the operator cleared it on the pendant
    robot.recover()
    robot.move_to(CartesianTarget(0.05, 0.0, 0.18, 0.0))
    assert "reuploadScript" in fake.calls


def test_disconnect_and_a_hanging_constructor_end_in_typed_errors() -> None:
    robot, fake = make()
    robot.connect()
    fake.disconnected = True
    with pytest.raises(RobotError, match="connection lost"):
        robot.move_to(CartesianTarget(0.0, 0.0, 0.18, 0.0))
    with pytest.raises(RobotError, match="faulted"):
        robot.move_to(CartesianTarget(0.0, 0.0, 0.18, 0.0))
    hanging, _ = make(deadline=0.2, hang_seconds=1.0)
    with pytest.raises(RobotError, match=r"did not return within 0\.2 s"):
        hanging.connect()


def test_watchdog_expiry_stops_the_arm_and_the_adapter_reports_it() -> None:
    robot, fake = make()
    robot.connect()
    fake.watchdog_period = 0.05  # as if this process had hung for longer than the period
    fake.last_kick -= 1.0
    with pytest.raises(RobotError, match="stop"):
        robot.move_to(CartesianTarget(0.0, 0.0, 0.18, 0.0))


def test_unsafe_commands_are_rejected_before_the_driver() -> None:
    robot, fake = make()
    robot.connect()
    for target in (
        CartesianTarget(math.nan, 0.0, 0.18, 0.0),
        CartesianTarget(0.9, 0.0, 0.18, 0.0),
        CartesianTarget(0.0, 0.0, -0.05, 0.0),
    ):
        with pytest.raises(SafetyViolation):
            robot.move_to(target)
    with pytest.raises(SafetyViolation, match="speed"):
        robot.move_to(CartesianTarget(0.0, 0.0, 0.18, 0.0), speed=2.0)
    with pytest.raises(SafetyViolation, match="non-finite"):
        robot.move_by(math.inf, 0.0, 0.0)
    assert fake.calls.count("moveL") == 0
    past_the_elbow = HOME.copy()
    past_the_elbow[2] = math.radians(181)  # the elbow turns +-180 deg
    with pytest.raises(SafetyViolation, match="outside the UR5's joint limits"):
        robot.set_joints(past_the_elbow)
    assert fake.calls.count("moveJ") == 0 and "getForwardKinematics" not in fake.calls
    with pytest.raises(SafetyViolation, match="speed"):
        UR5Robot("ur", RG2Gripper("box"), FRAME, HOME, profile=replace(PENDANT, speed=5.0))


@pytest.mark.parametrize("fault", ["io_error", "stuck_busy"], ids=["modbus-error", "busy-stuck"])
def test_reference_gripper_row_modbus_error_or_busy_stuck_fail_the_grasp_then_refuse(fault) -> None:
    box = FakeComputeBox(object_width=0.05)
    robot, _ = make(box=box)
    robot.gripper.busy_timeout = 0.1
    robot.connect()
    setattr(box, fault, True)
    result = robot.grasp()  # GripperError inside: the grasp is reported failed, the arm lifts
    assert not result.success
    assert robot.current_target().z == pytest.approx(0.20)
    assert box.write_count == 1  # the one grip command, not retried
    setattr(box, fault, False)  # even once the box answers again: latched until recover()
    with pytest.raises(GripperError, match="faulted"):
        robot.open_gripper()
    assert box.write_count == 1
    robot.gripper.recover()
    robot.open_gripper()
    assert box.write_count == 2


def test_a_grasp_opens_the_fingers_to_its_width_before_the_descent() -> None:
    box = FakeComputeBox(object_width=0.03)
    robot, fake = make(box=box)
    with robot.connect():
        robot.move_to(CartesianTarget(0.0, 0.0, 0.18, 0.0))
        moves = fake.calls.count("moveL")
        assert robot.grasp(opening=0.06).success
        assert robot.planned_motions[-4] == "gripper to 60 mm"
        assert robot.planned_motions[-3].startswith("moveL")  # then the descent
        assert fake.calls.count("moveL") == moves + 2  # down and up
        assert box.write_count == 2  # the width, then the grip
    dry, _ = make(execute=False)
    dry.connect()
    dry.grasp(opening=0.2)  # beyond the stroke: the widest the RG2 opens
    assert "gripper to 110 mm" in dry.planned_motions


def test_dry_run_plans_every_motion_and_sends_none() -> None:
    robot, fake = make(execute=False)
    robot.connect()
    robot.move_to(CartesianTarget(0.1, 0.1, 0.18, 0.0))
    robot.move_by(0.02, 0.0, 0.1)
    assert robot.state().tcp.x == pytest.approx(0.12)  # the plan moved, the arm did not
    robot.grasp()
    robot.place_outside()
    assert fake.calls.count("moveL") == fake.calls.count("moveJ") == 0
    assert "RTDEControlInterface" not in fake.calls  # never took control of the arm
    assert sum(m.startswith("moveL") for m in robot.planned_motions) >= 6


def test_a_streamed_velocity_is_one_speed_l_in_the_base_frame_stopped_before_a_move() -> None:
    robot, fake = make()
    with robot.connect():
        robot.move_to(CartesianTarget(0.0, 0.0, 0.18, 0.0))
        x0 = robot.state().tcp.x
        sent = robot.stream(TcpVelocity(0.05, 0.0, 0.0, 0.2), hold=0.3)
        assert sent == TcpVelocity(0.05, 0.0, 0.0, 0.2)
        xd = fake.speeding[1]  # the table's x is the base's y (FRAME turns it a quarter)
        np.testing.assert_allclose(xd, [0.0, 0.05, 0.0, 0.0, 0.0, 0.2], atol=1e-12)
        time.sleep(0.1)
        state = robot.state()
        assert 0.05 * 0.08 < state.tcp.x - x0 < 0.05 * 0.3  # it moved on by itself
        assert state.tcp.theta == pytest.approx(0.2 * (state.tcp.x - x0) / 0.05, abs=0.01)
        robot.move_to(CartesianTarget(0.0, 0.0, 0.18, 0.0))
        assert fake.calls.index("speedStop") < len(fake.calls) - fake.calls[::-1].index("moveL")


def test_a_streamed_velocity_stops_at_the_workspace_edge_and_a_fault_refuses_it() -> None:
    robot, fake = make(stop_after_moves=2)
    robot.connect()
    edge = robot.limits.workspace_x[1]
    robot.move_to(CartesianTarget(edge, 0.0, 0.18, 0.0))
    assert robot.stream(TcpVelocity(0.1, 0.02)).vx == 0.0  # outward: none; along: kept
    with pytest.raises(SafetyViolation, match="non-finite"):
        robot.stream(TcpVelocity(math.nan))
    assert fake.calls.count("speedL") == 1
    with pytest.raises(RobotError, match="protective"):
        robot.move_to(CartesianTarget(0.0, 0.0, 0.18, 0.0))
    with pytest.raises(RobotError, match="faulted"):
        robot.stream(TcpVelocity(-0.05, 0.0))
    assert fake.calls.count("speedL") == 1


def test_a_dry_run_streams_nothing_but_its_plan_moves_on() -> None:
    robot, fake = make(execute=False)
    robot.connect()
    x0 = robot.current_target().x
    robot.stream(TcpVelocity(0.05, 0.0), hold=0.05)
    time.sleep(0.1)  # past the hold: the plan stops where the command ran out
    assert robot.current_target().x == pytest.approx(x0 + 0.05 * 0.05)
    assert robot.planned_motions[-1].startswith("speedL")
    assert "speedL" not in fake.calls


def test_a_carried_grasp_closes_under_speed_l_and_lifts_from_where_it_ended() -> None:
    robot, fake = make(box=FakeComputeBox(object_width=0.04))
    with robot.connect():
        robot.move_to(CartesianTarget(0.0, 0.0, 0.02, 0.0))  # streamed down, in the loop
        moves = fake.calls.count("moveL")
        result = robot.grasp(z=0.02, carry=TcpVelocity(0.05, 0.0))
        assert result.success
        last_stop = max(k for k, call in enumerate(fake.calls) if call == "speedStop")
        assert fake.calls.index("speedL") < last_stop  # stopped before the lift
        assert fake.calls.count("moveL") == moves + 1  # the lift only: no descent of its own
        lifted = robot.state()
        assert lifted.z == pytest.approx(0.20) and lifted.tcp.x > 0.0  # carried on, then up
        assert robot.planned_motions[-3].startswith("speedL")
        assert robot.planned_motions[-2] == "gripper grip"


def test_a_blended_transfer_is_one_carry_and_a_release_only_as_wide_as_the_object() -> None:
    fake = FakeUR(FRAME)
    box = FakeComputeBox(object_width=0.05)
    gripper = RG2Gripper("box", client_factory=box)
    robot = UR5Robot("ur", gripper, FRAME, HOME, profile=RATED, execute=True, rtde=fake.modules())
    with robot.connect():
        robot.move_to(CartesianTarget(0.1, 0.05, 0.18, 0.4))
        assert robot.grasp().success
        moves, joints = fake.calls.count("moveL"), fake.calls.count("moveJ")
        robot.place_outside(home=False)  # a pipelined loop looks for its next target there
        assert fake.calls.count("moveL") == moves + 1  # straight to the drop zone
        assert fake.calls.count("moveJ") == joints  # and no return home
        assert robot.planned_motions[-1] == "gripper to 70 mm"  # 5 cm held, 2 cm more
        robot.move_to(CartesianTarget(0.0, 0.0, 0.18, 0.0))
        robot.grasp()  # the paper's grasp, fully open: the release left the fingers ajar
        assert "gripper to 110 mm" in robot.planned_motions[-6:]
