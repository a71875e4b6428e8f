"""The paper's loop's tracker (tracking.gated) and the stages it shares (tracking.views).

Several tests pin a failure the loop once had; their docstrings tell the story, and
docs/experiments.md ("Tracking: what each rule is for") lists the rules.
"""

import dataclasses
import math

import pytest

from builders import det
from decograsp.perception.tracking.gated import TargetTracker
from decograsp.perception.tracking.views import (
    DEFAULTS,
    MIN_VISIBLE,
    TrackerSettings,
    View,
    continuous_theta,
    footprint_reach,
    gate,
)
from decograsp.types import ObjectPose

MAX_JUMP = DEFAULTS.max_jump
HERE = ObjectPose(0.0, 0.0, 0.0)


def at(x: float, y: float = 0.0) -> ObjectPose:
    return ObjectPose(x, y, 0.0)


# --- settings ----------------------------------------------------------------------------


def test_settings_are_frozen_and_the_loops_threshold_is_theirs() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        DEFAULTS.max_jump = 0.1  # type: ignore[misc]
    assert MIN_VISIBLE == DEFAULTS.min_visible == TrackerSettings().min_visible


def test_the_tracker_reads_its_settings() -> None:
    far = det("corn", 2 * MAX_JUMP, 0.0)
    assert TargetTracker(det("corn", 0.0, 0.0), 0.0, lost_frames=1).update([far], 0.1) is None
    wide = TrackerSettings(max_jump=3 * MAX_JUMP)
    pose = TargetTracker(det("corn", 0.0, 0.0), 0.0, settings=wide).update([far], 0.1)
    assert pose is not None and (pose.x, pose.y) == (far.pose.x, far.pose.y)
    eager = TrackerSettings(significance=0.0)  # reaches the velocity stage too
    slow = TargetTracker(det("toy_mouse", 0.0, 0.0), 0.0, settings=eager)
    slow.update([det("toy_mouse", 0.001, 0.0)], 0.5)  # 2 mm/s: believed at once
    assert slow.velocity[0] > 0.0
    assert TargetTracker(det("corn", 0.0, 0.0), 0.0, settings=wide).reach == pytest.approx(0.116)
    sharp = TrackerSettings(wrap_hold=0.0)  # and the angle stage: every crossing wraps
    tr = TargetTracker(det("corn", 0.0, 0.0, theta=math.pi / 2 - 0.01), 0.0, settings=sharp)
    pose = tr.update([det("corn", 0.0, 0.0, theta=-math.pi / 2 + 0.01)], 0.1)
    assert pose is not None and pose.theta == pytest.approx(-math.pi / 2 + 0.01)


def test_the_default_settings_are_the_numbers_the_docs_quote() -> None:
    """docs/experiments.md (Definitions; Tracking: what each rule is for) quotes these."""
    scalars = {f.name: getattr(DEFAULTS, f.name) for f in dataclasses.fields(DEFAULTS)}
    noise = scalars.pop("noise")
    assert scalars == pytest.approx(
        {
            "max_jump": 0.06,
            "min_visible": 0.85,
            "under_gripper": 0.05,
            "clean_view": 0.95,
            "max_speed": 0.15,
            "max_radius": 0.25,
            "default_reach": 0.05,
            "wrap_hold": math.pi / 18,
            "detection_sigma": 0.005,
            "significance": 3.0,
        }
    )
    assert dataclasses.astuple(noise) == pytest.approx((0.02, 0.005, 0.1, 3.5))


# --- gate ----------------------------------------------------------------------------


def test_gate_takes_the_nearest_of_the_class_within_the_radius() -> None:
    near, nearer = det("corn", 0.03, 0.0), det("corn", 0.0, 0.02)
    assert gate([near, det("apple", 0.0, 0.0), nearer], "corn", HERE, MAX_JUMP) is nearer
    assert gate([near, nearer], "corn", HERE, 0.01) is None
    assert gate([det("apple", 0.0, 0.0)], "corn", HERE, MAX_JUMP) is None
    assert gate([], "corn", HERE, MAX_JUMP) is None


def test_the_search_radius_doubles_for_a_cut_first_view_and_grows_for_a_mover() -> None:
    """A target chosen in a view the arm already cut may be off by a few centimetres."""
    still = TargetTracker(det("corn", 0.0, 0.0), 0.0)
    assert still.search_radius(3.0) == MAX_JUMP  # a still target: however long it hides
    cut = TargetTracker(det("corn", 0.0, 0.0, ratio=0.6), 0.0)
    assert not cut.trusted and cut.search_radius(0.1) == 2 * MAX_JUMP
    assert cut.update([det("corn", 0.1, 0.0, pixels=1700)], 0.1) is not None
    assert cut.trusted and cut.search_radius(0.2) == MAX_JUMP
    mover = TargetTracker(det("toy_mouse", 0.0, 0.0), 0.0, velocity=(0.05, 0.0))
    assert mover.search_radius(1.0) == pytest.approx(MAX_JUMP + 2 * 0.05 * 1.0)
    assert mover.search_radius(10.0) == DEFAULTS.max_radius


# --- classify ------------------------------------------------------------------------


def test_classify_names_each_kind_of_view() -> None:
    tr = TargetTracker(det("corn", 0.0, 0.0, pixels=1000), 0.0)
    assert tr.classify(det("corn", 0.0, 0.0, pixels=900), [], HERE, None) is View.SEEN
    assert tr.classify(det("corn", 0.0, 0.0, pixels=800), [], HERE, None) is View.OCCLUDED
    assert tr.classify(None, [], HERE, at(0.04)) is View.OCCLUDED  # right under the TCP
    assert tr.classify(None, [], HERE, at(0.06)) is View.MISSED
    assert tr.classify(None, [det("lemon", 0.05, 0.0)], HERE, None) is View.PARTIAL
    assert tr.classify(None, [det("lemon", 0.07, 0.0)], HERE, None) is View.MISSED


def test_the_reference_area_is_the_largest_seen() -> None:
    tr = TargetTracker(det("corn", 0.0, 0.0, pixels=500), 0.0)
    assert tr.update([det("corn", 0.0, 0.0, pixels=1000)], 0.1) is not None
    assert tr.best_pixels == 1000
    tr.update([det("corn", 0.0, 0.0, pixels=800)], 0.2)  # 80 % of the largest: cut
    assert tr.view is View.OCCLUDED


def test_footprint_reach_is_half_the_longest_side_at_most_max_jump() -> None:
    assert footprint_reach("apple") == pytest.approx(0.038)  # 7.6 cm across
    assert footprint_reach("corn") == MAX_JUMP  # 23 cm long, capped
    assert footprint_reach("no_such_class") == DEFAULTS.default_reach
    assert footprint_reach("no_such_class", TrackerSettings(default_reach=0.03)) == 0.03


# --- velocity ---------------------------------------------------------------------


def test_only_clean_views_measure_the_velocity() -> None:
    """The centre of a mask the arm cuts is biased: a still object would seem to move."""
    tr = TargetTracker(det("corn", 0.0, 0.0, pixels=1000), 0.0)
    tr.update([det("corn", 0.03, 0.0, pixels=900)], 0.5)  # seen, but cut: 90 % of the best
    assert tr.view is View.SEEN and not tr.measured  # the filter took only the first view
    tr.update([det("corn", 0.0, 0.0, pixels=1000)], 1.0)
    assert tr.measured and tr.velocity == (0.0, 0.0)


def test_a_cut_first_view_starts_no_velocity_until_a_clean_one() -> None:
    tr = TargetTracker(det("corn", 0.0, 0.0, ratio=0.8), 0.0)
    assert tr.filter is None and tr.velocity == (0.0, 0.0) and not tr.measured
    tr.update([det("corn", 0.0, 0.0, pixels=1250)], 0.1)  # the full area: clean
    assert tr.filter is not None


def test_continuous_theta_holds_small_crossings_of_the_wrap_only() -> None:
    near = math.pi / 2 - 0.01
    held = math.pi / 2 - 1e-6
    assert continuous_theta(-math.pi / 2 + 0.01, near) == pytest.approx(held)
    assert continuous_theta(-math.pi / 2 + 0.3, near) == pytest.approx(-math.pi / 2 + 0.3)
    assert continuous_theta(-math.pi / 2 + 0.3, near, math.radians(20)) == pytest.approx(held)
    assert continuous_theta(0.2, 0.1) == pytest.approx(0.2)


# --- whole sequences -----------------------------------------------------------------


def test_tracker_follows_the_nearest_of_its_class_and_ignores_others() -> None:
    tr = TargetTracker(det("corn", 0.0, 0.0), 0.0)
    pose = tr.update([det("corn", 0.01, 0.0), det("corn", 0.2, 0.0), det("apple", 0.0, 0.0)], 0.1)
    assert pose is not None and math.isclose(pose.x, 0.01) and tr.view is View.SEEN
    # A jump beyond MAX_JUMP is another object: not a match.
    far = tr.update([det("corn", 0.01 + 2 * MAX_JUMP, 0.0)], 0.2)
    assert far is not None and tr.missed == 1 and math.isclose(far.x, tr.predict(0.2).x)
    assert tr.view is View.MISSED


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
    vx, vy = tr.velocity
    assert abs(vx - 0.1) < 0.01 and abs(vy) < 1e-9
    assert math.isclose(tr.predict(0.9).x, 0.07 + 0.2 * vx)


def test_one_jumpy_view_does_not_set_a_still_target_moving() -> None:
    """A still remote control seen 8 mm off once (the arm close by) measured 1.1 cm/s.

    Hidden for 4 s by a disturbance, its prediction drifted 5 cm and the grasp missed;
    motion now needs a velocity that stands out of its own uncertainty.
    """
    tr = TargetTracker(det("remote_control", 0.1, -0.15), 0.0)
    tr.update([det("remote_control", 0.1, -0.158)], 0.4)
    assert tr.velocity == (0.0, 0.0)
    still = tr.predict(4.4)
    assert (still.x, still.y) == (0.1, -0.158)
    # A second jump the other way is noise too.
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
        assert pose is not None and not tr.lost and tr.view is View.OCCLUDED
    assert tr.update([], 0.6, gripper=ObjectPose(-0.1, 0.1, 0.0)) is not None
    assert tr.update([], 0.7, gripper=ObjectPose(-0.1, 0.1, 0.0)) is None


def test_another_label_inside_the_targets_footprint_is_a_partial_sighting() -> None:
    """The visible end of a half-hidden corn labelled as something else keeps the track.

    It stays at the predicted pose; a detection beyond the reach does not keep it.
    """
    tr = TargetTracker(det("corn", 0.0, 0.0), 0.0, lost_frames=2)
    for k in range(1, 5):
        pose = tr.update([det("lemon", 0.05, 0.02, pixels=300)], 0.1 * k)
        assert pose == ObjectPose(0.0, 0.0, 0.3) and tr.occluded and not tr.lost
        assert tr.view is View.PARTIAL
    far = TargetTracker(det("corn", 0.0, 0.0), 0.0, lost_frames=2)
    far.update([det("lemon", MAX_JUMP + 0.01, 0.0)], 0.1)
    assert far.update([det("lemon", MAX_JUMP + 0.01, 0.0)], 0.2) is None and far.lost
    small = TargetTracker(det("apple", 0.0, 0.0), 0.0, lost_frames=1)  # 7.6 cm across
    assert small.update([det("lemon", 0.05, 0.0)], 0.1) is None  # outside an apple


def test_an_angle_near_the_wrap_keeps_its_side_until_it_really_turns() -> None:
    """A lemon at -89 deg was never grasped in 60 steps.

    Pixel noise flipped its reading between the two ends of [-pi/2, pi/2), which the
    policy saw as a half-turn jump and chased back and forth.
    """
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


def test_a_target_that_turns_gets_its_new_velocity_not_a_blend_of_both() -> None:
    """A sliding toy mouse bounced off an edge and the smoothed velocity lagged behind.

    Blending the old course in for several views carried the gripper along it, behind
    the mouse. Here: 5 cm/s along +x, then a bounce at t = 2 s, and back: the second view
    of the new course restarts the filter from the two, and the third makes it sure.
    """
    tr = TargetTracker(det("toy_mouse", 0.0, 0.0), 0.0)
    _slide(tr, [0.025, 0.05, 0.075, 0.1], 0.5)
    assert tr.velocity[0] == pytest.approx(0.05, abs=0.005)
    _slide(tr, [0.075, 0.05], 2.5)  # 5 cm from where it was expected, and on back
    assert tr.filter is not None and tr.filter.restarts == 1
    assert tr.velocity[0] <= 0.0  # the old course dropped, not blended in
    _slide(tr, [0.025], 3.5)  # a third view of the new course: its velocity is believed
    assert tr.velocity[0] == pytest.approx(-0.05, abs=0.005)


def test_a_hidden_target_that_turned_is_found_again_beyond_max_jump() -> None:
    """The mouse turned while the arm hid it and was seen again beyond the 6 cm gate."""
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
    assert tr.predict(1.0).x == pytest.approx(0.05) and tr.measured
    fresh = TargetTracker(det("toy_mouse", 0.0, 0.0), 0.0)
    assert fresh.predict(1.0).x == 0.0 and not fresh.measured
