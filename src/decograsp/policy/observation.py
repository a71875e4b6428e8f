"""The one observation builder of the policy, for privileged and perceived poses alike.

The paper's state is s = (x, y, theta, x_r, y_r, theta_r): the target object's planar
pose and the end effector's, in the table frame. The training environment feeds it the
simulator's ground truth; the vision loop feeds it the perceived pose. Both call
:func:`build_observation`, so the policy cannot tell them apart by construction.

**Angles.** An object's PCA axis and the RG2's jaws are both the same after a half turn,
so each angle is only defined modulo pi. The object's is taken in [-pi/2, pi/2); the
jaws' as the representative nearest the object's, ``theta + wrap(theta_r - theta)`` in
[theta - pi/2, theta + pi/2), so that ``theta - theta_r`` *is* the jaws' yaw error, the
short way round. Taking both in [-pi/2, pi/2) instead puts a jump in
``theta - theta_r`` wherever the error wraps: the MLP then learns the linear map, which
turns the jaws the long way round from a quarter of the start poses, and some seeds never
learn to turn at all (docs/policy.md).

Normalisation (so that every entry is of order 1): positions are divided by
``POSITION_SCALE`` (0.3 m, about the workspace half-width), angles by pi/2 (the object's
in [-1, 1), the jaws' in [-2, 2)).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from decograsp.geometry import wrap_half_turn
from decograsp.types import ObjectPose

POSITION_SCALE = 0.3  # m
ANGLE_SCALE = math.pi / 2  # rad
OBS_LOW = np.array([-2.0, -2.0, -1.0, -2.0, -2.0, -2.0], dtype=np.float32)
OBS_HIGH = -OBS_LOW


def build_observation(target: ObjectPose, tcp: ObjectPose) -> NDArray[np.float32]:
    """``s = (x, y, theta, x_r, y_r, theta_r)``, normalised, float32 (6,).

    Raises:
        ValueError: if a pose is not finite (a NaN must never reach the policy).
    """
    target = ObjectPose(target.x, target.y, wrap_half_turn(target.theta))
    values = (target.x, target.y, target.theta, tcp.x, tcp.y, tcp.theta)
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"non-finite pose in observation: target {target}, tcp {tcp}")
    obs = np.array(
        [
            target.x / POSITION_SCALE,
            target.y / POSITION_SCALE,
            target.theta / ANGLE_SCALE,
            tcp.x / POSITION_SCALE,
            tcp.y / POSITION_SCALE,
            (target.theta + wrap_half_turn(tcp.theta - target.theta)) / ANGLE_SCALE,
        ],
        dtype=np.float32,
    )
    return np.clip(obs, OBS_LOW, OBS_HIGH)
