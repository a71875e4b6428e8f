"""Speed profiles: the same numbers drive the simulated arm and ur_rtde, within the caps."""

import math

import numpy as np
import pytest

from decograsp.robots.base import GRASP_Z, LIFT_Z, grasp_legs
from decograsp.robots.motion import (
    COBOT,
    CONTACT_HEIGHT,
    PENDANT,
    PROFILES,
    RATED,
    UR5_REACH,
    SpeedProfile,
)
from decograsp.robots.rg2 import RG2Gripper
from decograsp.robots.safety import CartesianTarget, SafetyLimits, TcpVelocity
from decograsp.robots.sim_ur5 import HOVER_Z, SimUR5
from decograsp.robots.ur5_rtde import UR5Robot
from decograsp.sim.world import SimWorld
from fakes.compute_box import FakeComputeBox
from fakes.ur_rtde import FakeUR

SAMPLE_S = 0.01  # the trajectory's sampling period, simulated seconds
# The UR safety system's trueness on TCP speed (UR5/CB3 manual, limiting safety functions):
# what a measured speed may exceed the cap by, as the servos catch up with a setpoint.
TCP_SPEED_TRUENESS = 0.05  # m/s


def sampled_pick(world: SimWorld, profile: SpeedProfile) -> tuple[float, float, float]:
    """A pick's motions at ``profile``: the peak TCP and joint speeds seen, and the seconds."""
    robot = SimUR5(world, profile=profile)
    samples: list[tuple[float, np.ndarray, np.ndarray]] = []
    world.observe(
        lambda: samples.append((world.time, world.tcp_position(), world.arm_joints())), SAMPLE_S
    )
    t0 = world.time
    try:
        robot.home()
        robot.move_to(CartesianTarget(0.15, -0.1, HOVER_Z, 0.6))  # to a hover, turning
        robot.grasp()  # the descent, the close, the lift
        robot.move_to(CartesianTarget(-0.2, 0.15, HOVER_Z, -0.4))  # a carry
        robot.stream(TcpVelocity(vx=profile.speed, vy=profile.speed), hold=0.3)
        world.settle(0.5)
        robot.home()
    finally:
        world.observe(None)
    t, tcp, q = (np.array(v) for v in zip(*samples, strict=True))
    dt = np.diff(t)[:, None]
    tcp_speed = np.linalg.norm(np.diff(tcp, axis=0) / dt, axis=1).max()
    joint_speed = np.abs(np.diff(q, axis=0) / dt).max()
    return float(tcp_speed), float(joint_speed), world.time - t0


@pytest.mark.parametrize("profile", [PENDANT, COBOT, RATED], ids=lambda p: p.name)
def test_a_simulated_pick_never_exceeds_its_profiles_caps(
    clean_world: SimWorld, profile: SpeedProfile
) -> None:
    tcp_speed, joint_speed, _ = sampled_pick(clean_world, profile)
    assert tcp_speed <= profile.max_speed + TCP_SPEED_TRUENESS, tcp_speed
    # a joint move's leading joint at its speed; the others, and the IK of straight
    # lines, slower than the UR5's rating
    assert joint_speed <= max(profile.joint_speed, RATED.joint_speed) * 1.02, joint_speed
    assert tcp_speed > 0.5 * profile.speed  # it does move at the profile's pace


def test_rated_is_faster_than_cobot_and_pendant_over_the_same_motions(
    clean_world: SimWorld,
) -> None:
    seconds = {p.name: sampled_pick(clean_world, p)[2] for p in (PENDANT, COBOT, RATED)}
    assert seconds["rated"] < seconds["pendant"] and seconds["rated"] < seconds["cobot"]


def test_the_profiles_are_within_the_ur5s_ratings_and_their_own_caps() -> None:
    assert set(PROFILES) == {"pendant", "cobot", "rated"}
    for p in PROFILES.values():
        assert 0 < p.contact_speed <= p.speed <= p.max_speed <= RATED.max_speed
        assert p.joint_speed <= RATED.joint_speed and p.max_yaw_rate <= RATED.max_yaw_rate
    assert COBOT.max_speed == 0.25 and COBOT.joint_speed * UR5_REACH <= 0.25  # the flange too
    assert RATED.speed == 1.0 and math.degrees(RATED.joint_speed) == pytest.approx(180, abs=0.1)


@pytest.mark.parametrize("profile", [PENDANT, COBOT, RATED], ids=lambda p: p.name)
def test_the_real_adapter_sends_the_profiles_numbers_to_ur_rtde(profile: SpeedProfile) -> None:
    from decograsp.robots.units import BaseFromTable

    frame = BaseFromTable.planar(0.42, 0.0, 0.0, math.pi / 2)
    fake = FakeUR(frame)
    gripper = RG2Gripper("box", client_factory=FakeComputeBox(object_width=0.05))
    home = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
    robot = UR5Robot("ur", gripper, frame, home, profile=profile, rtde=fake.modules(), execute=True)
    with robot.connect():
        robot.move_to(CartesianTarget(0.1, 0.05, 0.18, 0.4))
        robot.grasp()
        robot.stream(TcpVelocity(vx=0.05))
        robot.home()
    acc = profile.acceleration
    assert ("moveL", profile.speed, acc) in fake.sent  # a move
    assert ("moveL", profile.contact_speed, acc) in fake.sent  # the grasp's descent
    assert ("speedL", acc) in fake.sent
    assert ("moveJ", profile.joint_speed, profile.joint_acceleration) in fake.sent
    assert robot.limits == SafetyLimits.of(profile)


def test_a_cell_files_speed_caps_the_profile_the_adapter_runs() -> None:
    capped = RATED.capped(0.3)
    assert (capped.speed, capped.max_speed, capped.contact_speed) == (0.3, 0.3, 0.1)
    assert capped.joint_speed == RATED.joint_speed  # the cap is the TCP's
    assert RATED.capped(None) is RATED and PENDANT.capped(0.9) is PENDANT


def test_a_grasp_is_gentle_only_for_its_last_centimetres() -> None:
    here = CartesianTarget(0.1, 0.0, HOVER_Z, 0.0)
    low = CartesianTarget(0.1, 0.0, GRASP_Z, 0.0)
    assert grasp_legs(here, low, PENDANT) == [(low, PENDANT.contact_speed)]  # all the way
    near, speed = grasp_legs(here, low, RATED)[0]
    assert near.z == pytest.approx(GRASP_Z + CONTACT_HEIGHT) and speed == RATED.speed
    assert grasp_legs(here, low, RATED)[1] == (low, RATED.contact_speed)
    lift = grasp_legs(low, low, RATED, lift=True)
    assert [s for _, s in lift] == [RATED.contact_speed, RATED.speed] and lift[1][0].z == LIFT_Z
    close = CartesianTarget(0.1, 0.0, GRASP_Z + 0.01, 0.0)  # already within the contact zone
    assert grasp_legs(close, low, RATED) == [(low, RATED.contact_speed)]


def test_the_descent_turns_gentle_above_what_depth_says_a_finger_could_touch() -> None:
    here = CartesianTarget(0.1, 0.0, HOVER_Z, 0.0)
    low = CartesianTarget(0.1, 0.0, 0.06, 0.0)  # a tall object, grasped at its middle
    contact = 0.12  # its top, the pads' reach and a margin
    (near, fast), (end, gentle) = grasp_legs(here, low, RATED, contact=contact)
    assert near.z == pytest.approx(contact) and (fast, gentle) == (RATED.speed, RATED.contact_speed)
    assert end == low
    # Never less gentle than the profile's last 3 cm, whatever depth says.
    near, _ = grasp_legs(here, low, RATED, contact=low.z + 0.005)[0]
    assert near.z == pytest.approx(low.z + CONTACT_HEIGHT)
    assert grasp_legs(here, low, PENDANT, contact=contact) == [(low, PENDANT.contact_speed)]


def test_a_simulated_grasp_meets_the_table_at_the_contact_speed(clean_world: SimWorld) -> None:
    robot = SimUR5(clean_world, profile=RATED)
    robot.move_to(CartesianTarget(0.05, 0.05, HOVER_Z, 0.0))
    samples: list[tuple[float, float]] = []
    clean_world.observe(lambda: samples.append((clean_world.time, clean_world.tcp_position()[2])))
    try:
        robot.grasp()
    finally:
        clean_world.observe(None)
    t, z = np.array(samples).T
    vz = np.abs(np.diff(z) / np.diff(t))
    low = z[:-1] < GRASP_Z + CONTACT_HEIGHT - 0.005
    assert vz[~low].max() > 3 * RATED.contact_speed  # fast above the contact zone
    assert vz[low].max() <= RATED.contact_speed * 1.1  # gentle in it


@pytest.mark.parametrize("name", ["pendant", "rated"])
def test_the_loops_profile_is_the_simulated_cells_arm(name: str) -> None:
    from decograsp.experiments.settings import RunSettings
    from decograsp.experiments.sim_cell import SimCell
    from decograsp.experiments.specs import get
    from decograsp.loop.config import LoopConfig, PerceptionKind

    loop = LoopConfig(perception=PerceptionKind.oracle, speed_profile=name)
    cell = SimCell(get("transfer"), RunSettings(trials=1, seed=0, loop=loop))
    cell.start(0, "white", None)
    assert cell.robot.profile == PROFILES[name] and cell.robot.limits == SafetyLimits.of(
        PROFILES[name]
    )
