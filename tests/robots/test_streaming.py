"""Streamed TCP velocity: the safety bound, the controller's ramp, and the simulated arm."""

import math

import numpy as np
import pytest

from decograsp.errors import SafetyViolation
from decograsp.robots.base import HOVER_Z
from decograsp.robots.safety import CartesianTarget, SafetyLimits, TcpVelocity
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.robots.streaming import VelocityRamp
from decograsp.sim import layouts
from decograsp.types import ObjectPose

LIMITS = SafetyLimits()
MIDDLE = CartesianTarget(0.0, 0.0, 0.18, 0.0)
BOX = ObjectPose(0.0, -0.2, 0.0)


def bound(v: TcpVelocity, at: CartesianTarget = MIDDLE, hold: float = 0.3):
    return LIMITS.clamp_velocity(at, v, hold, speed=0.25, acceleration=0.5)


def test_a_command_inside_the_caps_and_far_from_the_bounds_is_kept() -> None:
    v = TcpVelocity(0.05, -0.03, -0.02, 0.4)
    assert bound(v) == (v, ())


def test_speed_and_yaw_rate_are_capped_keeping_the_direction() -> None:
    v, flags = bound(TcpVelocity(0.3, 0.4, 0.0, -9.0))
    assert math.hypot(v.vx, v.vy) == pytest.approx(0.25)
    assert v.vy / v.vx == pytest.approx(0.4 / 0.3)
    assert v.vyaw == -LIMITS.max_yaw_rate
    assert flags == ("speed", "yaw_rate")


def test_at_the_workspace_edge_the_outward_component_stops_and_the_tcp_slides_along() -> None:
    edge = CartesianTarget(LIMITS.workspace_x[1], 0.0, 0.18, 0.0)
    v, flags = bound(TcpVelocity(0.1, 0.05), edge)
    assert (v.vx, v.vy, flags) == (0.0, 0.05, ("workspace",))
    assert bound(TcpVelocity(-0.1, 0.0), edge)[0].vx == -0.1  # back inside: kept


def test_near_a_bound_the_command_is_slow_enough_to_brake_before_it() -> None:
    room = 0.01
    at = CartesianTarget(0.0, 0.0, LIMITS.min_z + room, 0.0)
    v, flags = bound(TcpVelocity(vz=-0.2), at, hold=0.3)
    travel = abs(v.vz) * 0.3 + v.vz**2 / (2 * 0.5)  # for the hold, then braking
    assert flags == ("workspace",) and travel == pytest.approx(room)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_a_non_finite_command_is_rejected(bad: float) -> None:
    with pytest.raises(SafetyViolation, match="non-finite"):
        bound(TcpVelocity(bad, 0.0))
    with pytest.raises(SafetyViolation):
        bound(TcpVelocity(0.01, 0.0), hold=bad)


def test_the_ramp_accelerates_at_its_cap_cruises_and_brakes_after_its_deadline() -> None:
    ramp = VelocityRamp(MIDDLE, acceleration=0.5)
    ramp.send(TcpVelocity(0.05, 0.0), until=0.5)
    dt, t, speeds = 0.008, 0.0, []
    while t < 1.0:
        ramp.advance(t, dt)
        speeds.append(ramp.velocity.vx)
        t += dt
    assert speeds[0] == pytest.approx(0.5 * dt)  # one control period of acceleration
    assert max(speeds) == pytest.approx(0.05)
    assert speeds[int(0.4 / dt)] == pytest.approx(0.05)  # cruising
    assert speeds[-1] == 0.0 and not ramp.moving  # braked after 0.5 s, at rest well before 1 s
    assert 0.05 * 0.4 < ramp.setpoint.x < 0.05 * 0.6


def test_the_simulated_arm_keeps_a_streamed_velocity_while_the_world_runs(robot: SimUR5) -> None:
    world = robot.world
    robot.move_to_hover(ObjectPose(0.0, 0.0, 0.0))
    x0 = robot.state().tcp.x
    for _ in range(10):  # a loop commanding at 10 Hz for 1 s
        robot.stream(TcpVelocity(0.05, 0.0))
        world.settle(0.1)
    state = robot.state()
    # 1 s at 5 cm/s, less about half the 0.1 s ramp and the joint servos' lag
    assert state.tcp.x - x0 == pytest.approx(0.05, abs=0.006)
    assert state.z == pytest.approx(HOVER_Z, abs=0.002) and abs(state.tcp.y) < 0.002
    world.settle(1.0)  # no command: it stops after the hold (and the brake)
    stopped = robot.state().tcp.x
    world.settle(0.5)
    assert robot.state().tcp.x == pytest.approx(stopped, abs=2e-4)
    assert stopped - state.tcp.x < 0.05 * 0.3 + 0.006


def test_a_blocking_move_brakes_the_stream_first(robot: SimUR5) -> None:
    robot.move_to_hover(ObjectPose(0.0, 0.0, 0.0))
    robot.stream(TcpVelocity(0.0, 0.05, 0.0, 0.5))
    robot.world.settle(0.3)
    report = robot.move_to(CartesianTarget(0.05, 0.05, HOVER_Z, 0.0))
    assert report.pos_error < 0.002
    robot.world.settle(0.5)  # nothing streams any more
    assert robot.state().tcp.y == pytest.approx(0.05, abs=0.002)
    assert robot.world.controller is None


def test_a_stream_pressing_on_an_object_keeps_its_setpoint_inside_the_bounds(
    robot: SimUR5,
) -> None:
    # The fingers land on the box and stop; the controller's setpoint must not sink on
    # through it (the loop's descent kept commanding down) and drag the arm after it.
    world = robot.world
    layouts.apply(
        world,
        layouts.single(world, np.random.default_rng(0), class_name="pudding_box", pose=BOX),
    )
    robot.move_to_hover(BOX)
    for _ in range(40):  # 4 s at 10 Hz, down and sideways at 5 cm/s
        robot.stream(TcpVelocity(0.0, -0.05, -0.1))
        world.settle(0.1)
        ramp = robot._ramp
        assert ramp is not None
        setpoint, tcp = ramp.setpoint, robot.current_target()
        assert setpoint.z >= LIMITS.min_z - 1e-9
        assert setpoint.y >= LIMITS.workspace_y[0] - 1e-9
        assert tcp.y >= LIMITS.workspace_y[0] - 0.01
