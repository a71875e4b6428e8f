"""Joint paths tracked by the simulated UR5's (and RG2's) position servos, under full physics.

:class:`~decograsp.robots.sim_ur5.SimUR5` plans a motion as joint waypoints (its IK) and a
timing profile (:mod:`decograsp.robots.motion`); here the servo targets are moved along
them one physics step at a time, so that contacts and servo lag are simulated.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from decograsp.robots.motion import Trapezoid
from decograsp.sim.world import SimWorld


def follow_path(
    world: SimWorld,
    waypoints: list[NDArray[np.float64]],
    duration: float,
    profile: Trapezoid | None,
) -> None:
    """Drive the servo targets through equally spaced ``waypoints`` in ``duration`` s.

    The path fraction at each physics step is ``profile``'s (None: constant speed);
    between waypoints the joint targets are interpolated linearly.
    """
    path = np.asarray(waypoints)
    segments = len(path) - 1
    steps = max(1, round(duration / world.model.opt.timestep))
    for k in range(1, steps + 1):
        s = k / steps if profile is None else profile.progress(k / steps)
        j = min(int(s * segments), segments - 1)
        f = s * segments - j
        world.data.ctrl[world.arm_act] = path[j] + (path[j + 1] - path[j]) * f
        world.step()


def settle_arm(
    world: SimWorld, q_goal: NDArray[np.float64], tol: float = 2e-4, max_time: float = 0.3
) -> None:
    """Step until the joints are within ``tol`` of ``q_goal`` (at most ``max_time``)."""
    for _ in range(round(max_time / world.model.opt.timestep)):
        if np.abs(world.arm_joints() - q_goal).max() < tol:
            break
        world.step()


def ramp_fingers(
    world: SimWorld, half: float, speed: float, hold: float, as_rated: bool = False
) -> None:
    """Drive the fingers to the half-opening ``half`` at ``speed`` m/s, then hold.

    The physics then runs ``hold`` seconds more (a grip's force builds up, a released
    object falls clear). ``as_rated``: like the RG2's own controller, an opening starts
    from where the fingers are (a grip leaves their target inside them), and a closing
    ends once the fingers, stopped by an object, press with the actuator's whole force;
    otherwise the target ramps through its whole travel.
    """
    act = world.gripper_act
    start = float(world.data.ctrl[act])
    if as_rated and half > start:
        start = max(start, world.gripper_width() / 2)
    gap = full_force_gap(world) if as_rated and half < start else None  # a rated closing
    steps = max(1, round(abs(half - start) / speed / world.model.opt.timestep))
    for k in range(1, steps + 1):
        world.data.ctrl[act] = start + (half - start) * (k / steps)
        world.step()
        if gap is not None and world.gripper_width() / 2 - world.data.ctrl[act] > gap:
            world.data.ctrl[act] = half  # the force is capped: the same grip, at once
            break
    world.settle(hold)


def full_force_gap(world: SimWorld) -> float:
    """How far the fingers' target must lie inside them for the actuator's whole force, m."""
    act = world.gripper_act
    kp = float(world.model.actuator_gainprm[act, 0])
    return float(world.model.actuator_forcerange[act, 1]) / kp
