"""The action scaling and the grasp trigger the env and the loop share (policy/action.py)."""

import math

import numpy as np
import pytest

from decograsp.policy.action import (
    EPSILON,
    MAX_STEP_XY,
    MAX_STEP_YAW,
    TRIGGER_STEPS,
    GraspTrigger,
    clip_action,
    scale_action,
)


def test_actions_are_clipped_and_scaled_to_metres_and_radians() -> None:
    a = clip_action([2.0, -0.5, -3.0])
    assert a.tolist() == [1.0, -0.5, -1.0]
    assert scale_action(a) == pytest.approx((MAX_STEP_XY, -0.5 * MAX_STEP_XY, -MAX_STEP_YAW))
    assert pytest.approx(math.radians(20)) == MAX_STEP_YAW


def test_the_trigger_fires_on_consecutive_small_actions_only() -> None:
    small = np.full(3, 0.9 * EPSILON / math.sqrt(3))
    big = np.array([EPSILON, 0.0, 0.0])  # exactly at the threshold: not small
    trigger = GraspTrigger()
    fired = [trigger.update(a) for a in (small, big, *[small] * TRIGGER_STEPS)]
    assert fired == [False, False] + [False] * (TRIGGER_STEPS - 1) + [True]
    trigger.reset()
    assert TRIGGER_STEPS > 1 and not trigger.update(small)  # counting starts again
