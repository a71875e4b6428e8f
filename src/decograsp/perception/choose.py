"""Choosing the target among a look's detections, once per grasp attempt.

- :func:`largest_mask_ratio` (clearing): the paper's ordering. The object with the largest
  r = m / M is the least hidden, so it goes first. Ratios within ``RATIO_TIE`` of the best
  tie; among them the higher segmenter score (within ``SCORE_TIE``) wins, then the object
  nearest the robot base (smallest y), whose grasp disturbs nothing still to be picked.
- :func:`named` (semantic grasping): the highest-scoring detection of one class; scores
  within ``SCORE_TIE`` tie, and the tie goes to the one nearest the gripper.
- :func:`preferring` turns either rule into one that first skips the detections failing a
  check (the loop's free-landing check), and falls back to all of them.
- :func:`confirmed` filters a second look (the clear view) before either rule chooses from
  it. The clear view shows a pose the segmenter rarely sees, so a detection there counts
  only if the first look saw the same class within the tracker's ``max_jump`` of it, or if
  it scores at least ``LONE_SCORE`` on its own (an object the arm hid completely).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from decograsp.perception.tracking.views import DEFAULTS
from decograsp.types import Detection, ObjectPose

RATIO_TIE = 0.05  # mask ratios this close to the best one tie
SCORE_TIE = 0.05  # segmenter scores this close to the best one tie
LONE_SCORE = 0.8  # score a detection only the second look has must reach by itself

Chooser = Callable[[Sequence[Detection]], Detection | None]
"""A choice rule: the target among a look's detections, or None (nothing to grasp)."""


def largest_mask_ratio(detections: Sequence[Detection]) -> Detection | None:
    """The paper's clutter ordering, with the tie-breaks of the module docstring.

    Args:
        detections: One look's detections.

    Returns:
        The least hidden detection, or None if there are none.
    """
    if not detections:
        return None
    best = max(d.mask_ratio for d in detections)
    tied = [d for d in detections if d.mask_ratio >= best - RATIO_TIE]
    top = max(d.score for d in tied)
    return min((d for d in tied if d.score >= top - SCORE_TIE), key=lambda d: d.pose.y)


def named(class_name: str, gripper: ObjectPose | None = None) -> Chooser:
    """A chooser of the best detection of ``class_name`` (semantic grasping).

    Args:
        class_name: The class asked for.
        gripper: Where the TCP is, to break score ties by distance; None: the highest
            score of the tied ones wins.

    Returns:
        The choice rule; it returns None when no detection is of ``class_name``.
    """

    def choose(detections: Sequence[Detection]) -> Detection | None:
        of_class = [d for d in detections if d.class_name == class_name]
        if not of_class:
            return None
        top = max(d.score for d in of_class)
        tied = [d for d in of_class if d.score >= top - SCORE_TIE]
        if gripper is None:
            return max(tied, key=lambda d: d.score)
        return min(tied, key=lambda d: math.hypot(d.pose.x - gripper.x, d.pose.y - gripper.y))

    return choose


def preferring(choose: Chooser, ok: Callable[[Detection], bool]) -> Chooser:
    """``choose`` among the detections that pass ``ok``, or among all if none does.

    ``ok`` is asked lazily, in ``choose``'s order of preference: a costly check runs only
    on the detections that would have been chosen.
    """

    def chooser(detections: Sequence[Detection]) -> Detection | None:
        left = list(detections)
        while (chosen := choose(left)) is not None:
            if ok(chosen):
                return chosen
            left = [d for d in left if d is not chosen]
        return choose(detections)

    return chooser


def confirmed(
    detections: Sequence[Detection],
    earlier: Sequence[Detection],
    lone_score: float = LONE_SCORE,
    max_jump: float = DEFAULTS.max_jump,
) -> list[Detection]:
    """The ``detections`` of a second look that ``earlier`` (the first look) confirms.

    Args:
        detections: The second look's detections.
        earlier: The first look's detections.
        lone_score: Score at which a detection counts without the first look's support.
        max_jump: Metres within which an earlier detection of the same class is the same
            object (the tracker's gate).

    Returns:
        The confirmed detections, in their original order.
    """

    def seen_before(d: Detection) -> bool:
        return any(
            e.class_name == d.class_name
            and math.hypot(e.pose.x - d.pose.x, e.pose.y - d.pose.y) <= max_jump
            for e in earlier
        )

    return [d for d in detections if d.score >= lone_score or seen_before(d)]
