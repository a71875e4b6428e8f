import math

import pytest

from decograsp.perception.tracking import (
    LONE_SCORE,
    MAX_JUMP,
    TargetTracker,
    confirmed,
    largest_mask_ratio,
    named,
)
from decograsp.types import Detection, ObjectPose


def det(
    cls: str,
    x: float,
    y: float,
    ratio: float = 1.0,
    score: float = 0.9,
    pixels: int = 1000,
    theta: float = 0.3,
    ambiguous: bool = False,
) -> Detection:
    return Detection(cls, score, ObjectPose(x, y, theta), ratio, ambiguous, pixels, False)


def test_largest_mask_ratio_orders_clutter_and_breaks_ties_documentedly() -> None:
    buried, free = det("corn", 0.0, 0.1, ratio=0.4), det("apple", 0.1, 0.1, ratio=0.95)
    assert largest_mask_ratio([buried, free]) is free
    near_base = det("lemon", 0.0, -0.2, ratio=0.93)
    assert largest_mask_ratio([buried, free, near_base]) is near_base  # tie -> smallest y
    unsure = det("lemon", 0.0, -0.25, ratio=0.97, score=0.6)
    assert largest_mask_ratio([free, unsure]) is free  # tie -> higher score first
    assert largest_mask_ratio([]) is None


def test_a_second_look_is_believed_where_the_first_confirms_it() -> None:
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


def test_named_chooser_picks_the_class_nearest_the_gripper() -> None:
    a, b = det("corn", 0.2, 0.0), det("corn", -0.1, 0.0)
    choose = named("corn", gripper=ObjectPose(-0.12, 0.0, 0.0))
    assert choose([a, b, det("apple", -0.12, 0.0)]) is b
    assert named("banana")([a, b]) is None


def test_tracker_follows_the_nearest_of_its_class_and_ignores_others() -> None:
    tr = TargetTracker(det("corn", 0.0, 0.0), 0.0)
    pose = tr.update([det("corn", 0.01, 0.0), det("corn", 0.2, 0.0), det("apple", 0.0, 0.0)], 0.1)
    assert pose is not None and math.isclose(pose.x, 0.01)
    # A jump beyond MAX_JUMP is another object: not a match.
    far = tr.update([det("corn", 0.01 + 2 * MAX_JUMP, 0.0)], 0.2)
    assert far is not None and tr.missed == 1 and math.isclose(far.x, tr.predict(0.2).x)


def test_occluded_target_keeps_the_prediction_and_is_lost_after_n_frames() -> None:
    tr = TargetTracker(det("corn", 0.0, 0.0, pixels=1000), 0.0, lost_frames=3)
    for k in range(1, 6):
        pose = tr.update([det("corn", 0.03, 0.0, pixels=300)], 0.1 * k)  # arm covers 70%
        assert tr.occluded and pose is not None and math.isclose(pose.x, 0.0)
    assert not tr.lost  # partly hidden is not lost
    for k in range(6, 8):
        assert tr.update([], 0.1 * k) is not None  # gone: predicted for a while
    assert tr.update([], 0.8) is None and tr.lost
    again = tr.update([det("corn", 0.0, 0.0)], 0.9)  # re-detected
    assert again is not None and not tr.lost


def test_tracker_estimates_the_velocity_of_a_moving_target() -> None:
    tr = TargetTracker(det("toy_mouse", 0.0, 0.0), 0.0)
    for k in range(1, 8):
        tr.update([det("toy_mouse", 0.01 * k, 0.0)], 0.1 * k)  # 10 cm/s along x
    assert abs(tr.vx - 0.1) < 0.01 and abs(tr.vy) < 1e-9
    assert math.isclose(tr.predict(0.9).x, 0.07 + 0.2 * tr.vx)


def test_the_first_velocity_measurement_is_not_smoothed_in_from_zero() -> None:
    # The arm often allows only a few clean views before the grasp.
    tr = TargetTracker(det("toy_mouse", 0.0, 0.0), 0.0)
    tr.update([det("toy_mouse", 0.008, 0.0)], 0.1)
    tr.update([det("toy_mouse", 0.016, 0.0)], 0.2)  # the second agreeing one: it moves
    assert tr.velocity == pytest.approx((0.08, 0.0))
    tr.update([det("toy_mouse", 0.02, 0.0)], 0.3)  # later ones are smoothed
    assert tr.velocity == pytest.approx((0.06, 0.0))


def test_one_jumpy_view_does_not_set_a_still_target_moving() -> None:
    # A still remote control seen 8 mm off once (the arm close by) measured 1.1 cm/s;
    # hidden for 4 s by a disturbance, its prediction drifted 5 cm and the grasp missed.
    tr = TargetTracker(det("remote_control", 0.1, -0.15), 0.0)
    tr.update([det("remote_control", 0.1, -0.158)], 0.4)
    assert tr.velocity == (0.0, 0.0)
    still = tr.predict(4.4)
    assert (still.x, still.y) == (0.1, -0.158)
    # Two fast measurements that disagree in direction are noise too.
    tr.update([det("remote_control", 0.108, -0.158)], 0.8)
    assert tr.velocity == (0.0, 0.0)


def test_round_objects_keep_the_jaw_course_instead_of_an_arbitrary_angle() -> None:
    tr = TargetTracker(det("apple", 0.0, 0.0, theta=0.4), 0.0)
    pose = tr.update([det("apple", 0.0, 0.0, theta=-1.2, ambiguous=True)], 0.1)
    assert pose is not None and pose.theta == 0.4


def test_a_target_hidden_right_under_the_gripper_is_not_lost() -> None:
    tr = TargetTracker(det("corn", 0.1, 0.1), 0.0, lost_frames=2)
    for k in range(1, 6):
        pose = tr.update([], 0.1 * k, gripper=ObjectPose(0.11, 0.1, 0.0))
        assert pose is not None and not tr.lost
    assert tr.update([], 0.6, gripper=ObjectPose(-0.1, 0.1, 0.0)) is not None
    assert tr.update([], 0.7, gripper=ObjectPose(-0.1, 0.1, 0.0)) is None


def test_another_label_inside_the_targets_footprint_is_a_partial_sighting() -> None:
    # The visible end of a half-hidden corn labelled as something else keeps the track, at
    # the predicted pose; a detection beyond the reach does not.
    tr = TargetTracker(det("corn", 0.0, 0.0), 0.0, lost_frames=2)
    for k in range(1, 5):
        pose = tr.update([det("lemon", 0.05, 0.02, pixels=300)], 0.1 * k)
        assert pose == ObjectPose(0.0, 0.0, 0.3) and tr.occluded and not tr.lost
    far = TargetTracker(det("corn", 0.0, 0.0), 0.0, lost_frames=2)
    far.update([det("lemon", MAX_JUMP + 0.01, 0.0)], 0.1)
    assert far.update([det("lemon", MAX_JUMP + 0.01, 0.0)], 0.2) is None and far.lost
    small = TargetTracker(det("apple", 0.0, 0.0), 0.0, lost_frames=1)  # 7.6 cm across
    assert small.update([det("lemon", 0.05, 0.0)], 0.1) is None  # outside an apple


def test_an_angle_near_the_wrap_keeps_its_side_until_it_really_turns() -> None:
    near = math.pi / 2 - 0.01  # lying at about 89 deg
    tr = TargetTracker(det("corn", 0.0, 0.0, theta=near), 0.0)
    for k, reading in enumerate((-math.pi / 2 + 0.01, near, -math.pi / 2 + 0.05), 1):
        pose = tr.update([det("corn", 0.0, 0.0, theta=reading)], 0.1 * k)
        assert pose is not None and pose.theta > math.pi / 2 - 0.05  # noise: same side
    turned = tr.update([det("corn", 0.0, 0.0, theta=-math.pi / 2 + 0.4)], 0.5)
    assert turned is not None and turned.theta == pytest.approx(-math.pi / 2 + 0.4)


def _slide(tr: TargetTracker, xs: list[float], t0: float, dt: float = 0.5) -> None:
    for k, x in enumerate(xs):
        tr.update([det("toy_mouse", x, 0.0)], t0 + dt * k)


def test_a_target_that_turns_gets_its_new_velocity_at_once() -> None:
    # 5 cm/s along +x, then it bounces off an edge at t = 2 s and comes back.
    tr = TargetTracker(det("toy_mouse", 0.0, 0.0), 0.0)
    _slide(tr, [0.025, 0.05, 0.075, 0.1], 0.5)
    assert tr.vx == pytest.approx(0.05)
    _slide(tr, [0.075], 2.5)  # 5 cm from where it was expected
    assert tr.vx == pytest.approx(-0.05)  # not a blend of the two courses


def test_a_hidden_target_that_turned_is_found_again_beyond_max_jump() -> None:
    tr = TargetTracker(det("toy_mouse", 0.0, 0.0), 0.0)
    _slide(tr, [0.025, 0.05], 0.5)  # 5 cm/s
    under = ObjectPose(0.06, 0.0, 0.0)
    for t in (1.5, 2.0):  # hidden under the arm: it turns meanwhile
        assert tr.update([], t, gripper=under) is not None and tr.occluded
    back = 0.05 - 0.05 * 1.0  # 1 s back the other way
    assert abs(tr.predict(2.5).x - back) > MAX_JUMP  # farther than a still target's search
    pose = tr.update([det("toy_mouse", back, 0.0)], 2.5)
    assert pose is not None and pose.x == pytest.approx(back) and not tr.occluded


def test_a_still_target_is_not_searched_for_farther_the_longer_it_hides() -> None:
    tr = TargetTracker(det("corn", 0.0, 0.0), 0.0, lost_frames=1)
    tr.update([det("corn", 0.0, 0.0)], 0.5)
    for t in (1.0, 2.0, 3.0):
        tr.update([], t, gripper=ObjectPose(0.0, 0.0, 0.0))
    assert tr.update([det("corn", MAX_JUMP + 0.01, 0.0)], 4.0) is None and tr.lost


def test_a_velocity_handed_on_moves_the_prediction_from_the_start() -> None:
    tr = TargetTracker(det("toy_mouse", 0.0, 0.0), 0.0, velocity=(0.05, 0.0))
    assert tr.predict(1.0).x == pytest.approx(0.05)
    assert TargetTracker(det("toy_mouse", 0.0, 0.0), 0.0).predict(1.0).x == 0.0
