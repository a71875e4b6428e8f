"""The policy's action, as the training env and the vision loop both execute it.

An action ``a = (dx, dy, dtheta)`` in [-1, 1]^3 moves the TCP by ``a * (MAX_STEP_XY,
MAX_STEP_XY, MAX_STEP_YAW)`` in one control step (:func:`scale_action`). The grasp is
triggered by the paper's rule: ``|a| < EPSILON`` for ``TRIGGER_STEPS`` consecutive steps
(:class:`GraspTrigger`). The env (:mod:`decograsp.policy.env`) and the loop
(:mod:`decograsp.loop.system`) use these, so the policy acts in the loop exactly as it
was trained.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

MAX_STEP_XY = 0.03  # m per control step at |action| = 1
MAX_STEP_YAW = math.radians(20.0)  # rad per control step at |action| = 1 (the safety cap)
EPSILON = 0.25  # action-norm threshold of the grasp trigger
TRIGGER_STEPS = 2  # consecutive small actions that trigger the grasp


class Controller(Protocol):
    """Anything with SB3's ``predict`` signature: the PPO policy, the scripted controller."""

    def predict(
        self, observation: NDArray[np.float32], deterministic: bool = True
    ) -> tuple[NDArray[np.float32], Any]:
        """Action for one observation."""
        ...


def clip_action(action: ArrayLike) -> NDArray[np.float64]:
    """The action as float64, clipped to the action space [-1, 1]^3."""
    return np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)


def scale_action(action: NDArray[np.float64]) -> tuple[float, float, float]:
    """``(dx, dy, dyaw)`` in metres and radians of a clipped action."""
    return (action[0] * MAX_STEP_XY, action[1] * MAX_STEP_XY, action[2] * MAX_STEP_YAW)


class GraspTrigger:
    """The paper's grasp trigger: ``steps`` consecutive actions of norm under ``epsilon``.

    Args:
        epsilon: Action-norm threshold.
        steps: Consecutive small actions that fire it.
    """

    def __init__(self, epsilon: float = EPSILON, steps: int = TRIGGER_STEPS) -> None:
        self.epsilon, self.steps = epsilon, steps
        self.small = 0  # small actions in a row so far

    def update(self, action: NDArray[np.float64]) -> bool:
        """Count one executed action; whether the grasp fires now."""
        self.small = self.small + 1 if float(np.linalg.norm(action)) < self.epsilon else 0
        return self.small >= self.steps

    def reset(self) -> None:
        """Forget the count (a new episode or target)."""
        self.small = 0
