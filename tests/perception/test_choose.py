"""The choice rules of decograsp.perception.choose."""

from builders import det
from decograsp.perception.choose import (
    LONE_SCORE,
    RATIO_TIE,
    SCORE_TIE,
    confirmed,
    largest_mask_ratio,
    named,
)
from decograsp.perception.tracking.views import DEFAULTS
from decograsp.types import ObjectPose

MAX_JUMP = DEFAULTS.max_jump


def test_largest_mask_ratio_orders_clutter_and_breaks_ties_documentedly() -> None:
    buried, free = det("corn", 0.0, 0.1, ratio=0.4), det("apple", 0.1, 0.1, ratio=0.95)
    assert largest_mask_ratio([buried, free]) is free
    near_base = det("lemon", 0.0, -0.2, ratio=0.93)
    assert largest_mask_ratio([buried, free, near_base]) is near_base  # tie -> smallest y
    unsure = det("lemon", 0.0, -0.25, ratio=0.97, score=0.6)
    assert largest_mask_ratio([free, unsure]) is free  # tie -> higher score first
    assert largest_mask_ratio([]) is None


def test_ratios_and_scores_tie_only_within_their_margins() -> None:
    best = det("apple", 0.1, 0.1, ratio=0.95)
    behind = det("lemon", 0.0, -0.2, ratio=0.95 - RATIO_TIE - 0.01)  # nearer the base
    assert largest_mask_ratio([best, behind]) is best
    weaker = det("lemon", 0.0, -0.2, ratio=0.95, score=0.9 - SCORE_TIE - 0.01)
    assert largest_mask_ratio([best, weaker]) is best
    close = det("lemon", 0.0, -0.2, ratio=0.95, score=0.9 - SCORE_TIE + 0.01)
    assert largest_mask_ratio([best, close]) is close  # a score tie: nearer the base


def test_a_second_look_is_believed_where_the_first_confirms_it() -> None:
    """The clear view once showed a phantom milk carton at score 0.54 on a bare table.

    Chosen for its larger mask ratio, it was never seen again from the hover height and
    was lost three times: a whole trial spent on nothing (docs/experiments.md).
    """
    first = [det("lemon", 0.0, -0.23, ratio=0.6), det("apple", 0.2, 0.1)]
    second = [
        det("lemon", 0.01, -0.235, ratio=1.0, score=0.6),  # the same lemon, now whole
        det("apple", 0.2 + MAX_JUMP + 0.01, 0.1, score=0.6),  # too far from the first apple
        det("banana", 0.1, 0.0, score=0.6),  # only the second look has it, weakly
        det("soap_bar", 0.0, -0.22, score=LONE_SCORE),  # hidden before, confident now
    ]
    kept = confirmed(second, first)
    assert [d.class_name for d in kept] == ["lemon", "soap_bar"]
    assert confirmed(second, []) == [second[3]]
    phantom = det("milk_carton", 0.0, 0.0, score=0.54)
    assert confirmed([phantom], [det("screwdriver", 0.0, -0.2, ratio=0.83)]) == []
    assert confirmed([phantom], [det("screwdriver", 0.0, 0.0)]) == []  # there, but not it


def test_the_same_object_radius_of_a_second_look_can_be_set() -> None:
    first, moved = [det("apple", 0.2, 0.1)], det("apple", 0.2 + MAX_JUMP + 0.01, 0.1, score=0.6)
    assert confirmed([moved], first) == []
    assert confirmed([moved], first, max_jump=MAX_JUMP + 0.02) == [moved]
    assert confirmed([moved], [], lone_score=0.6) == [moved]


def test_named_chooser_picks_the_class_nearest_the_gripper() -> None:
    a, b = det("corn", 0.2, 0.0), det("corn", -0.1, 0.0)
    choose = named("corn", gripper=ObjectPose(-0.12, 0.0, 0.0))
    assert choose([a, b, det("apple", -0.12, 0.0)]) is b
    assert named("banana")([a, b]) is None


def test_named_chooser_without_a_gripper_takes_the_highest_score() -> None:
    a, b = det("corn", 0.2, 0.0, score=0.88), det("corn", -0.1, 0.0, score=0.9)
    assert named("corn")([a, b]) is b
    far = det("corn", 0.3, 0.0, score=0.99)  # beyond the score tie: wins however far
    assert named("corn", gripper=ObjectPose(-0.1, 0.0, 0.0))([a, b, far]) is far
