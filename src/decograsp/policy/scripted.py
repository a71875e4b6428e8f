"""The scripted controller: straight to the target, align the jaws, then hold still.

It reads the same observation as the policy and answers with the same actions, so the
same environment and the same evaluation score it. Holding still makes the paper's
trigger fire after ``TRIGGER_STEPS`` steps. It moves each step by the whole remaining
error (clipped to the action bounds), which makes it the shortest-path reference for
path efficiency.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from decograsp.geometry import wrap_half_turn
from decograsp.policy.action import MAX_STEP_XY, MAX_STEP_YAW, GraspTrigger
from decograsp.policy.observation import ANGLE_SCALE, POSITION_SCALE


def relative_action(obs: NDArray[np.float32]) -> NDArray[np.float64]:
    """The unclipped action that would cancel the whole pose error in one step."""
    o = np.asarray(obs, dtype=np.float64)
    dx = (o[0] - o[3]) * POSITION_SCALE
    dy = (o[1] - o[4]) * POSITION_SCALE
    dtheta = wrap_half_turn((o[2] - o[5]) * ANGLE_SCALE)
    return np.array([dx / MAX_STEP_XY, dy / MAX_STEP_XY, dtheta / MAX_STEP_YAW])


class ScriptedController:
    """Deterministic reference controller with the policy's ``predict`` signature."""

    def predict(
        self, obs: NDArray[np.float32], deterministic: bool = True
    ) -> tuple[NDArray[np.float32], None]:
        """Action for one observation (``deterministic`` is accepted for symmetry)."""
        return np.clip(relative_action(obs), -1.0, 1.0).astype(np.float32), None


def optimal_steps(obs: NDArray[np.float32], trigger_steps: int) -> int:
    """Fewest control steps from ``obs`` to a grasp, on an ideal arm.

    Each step moves by the whole remaining error clipped to the action bounds (a straight
    line at full speed); the count ends when the trigger fires, i.e. after
    ``trigger_steps`` consecutive actions under ``EPSILON`` (the env's
    :class:`~decograsp.policy.action.GraspTrigger`) - the last moves of the
    approach can already be among them.
    """
    remaining = relative_action(obs)
    trigger = GraspTrigger(steps=trigger_steps)
    steps = 0
    while True:
        action = np.clip(remaining, -1.0, 1.0)
        remaining = remaining - action
        steps += 1
        if trigger.update(action):
            return steps
