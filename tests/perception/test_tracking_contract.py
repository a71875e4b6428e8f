"""The Tracker protocol, held by both trackers: the same sequences, the same answers.

Each test runs on the paper's loop's tracker (a detection pass on every frame) and on the
camera-rate loop's (detections fused with a template by the Kalman filter), both built by
:func:`make_tracker` as the loop builds them. The detections carry no mask, so the
template tracker has no template and follows the detections alone.
"""

import math

import numpy as np
import pytest

from builders import det
from decograsp.cameras.model import PinholeCamera
from decograsp.perception.tracking.base import Tracker, TrackerKind, make_tracker
from decograsp.perception.tracking.views import View
from decograsp.types import CameraIntrinsics, Detection, Frame, ObjectPose

IMAGE = np.zeros((600, 600, 3), np.uint8)
# Straight down from 1 m: camera x along the table's x, camera y against the table's y.
CAMERA = PinholeCamera(
    CameraIntrinsics(600, 600, 700.0, 700.0, 299.5, 299.5),
    np.array([[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, 1.0], [0, 0, 0, 1.0]]),
)


@pytest.fixture(params=list(TrackerKind))
def track(request):
    def make(first: Detection, lost_frames: int = 3, velocity=None) -> Tracker:
        frame = Frame(IMAGE, 0.0, 0)
        return make_tracker(request.param, first, frame, CAMERA, lost_frames, velocity)

    return make


def slide(tracker: Tracker, speed: float, frames: int, dt: float = 0.1) -> None:
    for k in range(1, frames + 1):
        tracker.update([det("toy_mouse", speed * dt * k, 0.0)], dt * k, None, IMAGE)


def test_both_trackers_hold_the_protocol(track) -> None:
    tracker = track(det("corn", 0.0, 0.0))
    assert isinstance(tracker, Tracker)
    assert tracker.class_name == "corn" and tracker.view is View.SEEN
    assert tracker.missed == 0 and not tracker.lost and tracker.last_time == 0.0


def test_the_target_seen_again_is_followed_and_others_are_ignored(track) -> None:
    tracker = track(det("corn", 0.0, 0.0))
    others = [det("corn", 0.3, 0.0), det("apple", 0.012, 0.0)]
    pose = tracker.update([det("corn", 0.01, 0.0), *others], 0.1, None, IMAGE)
    assert pose is not None and math.isclose(pose.x, 0.01, abs_tol=0.006)
    assert tracker.view is View.SEEN and tracker.last_time == 0.1


def test_a_target_missed_lost_frames_times_in_a_row_is_lost(track) -> None:
    tracker = track(det("corn", 0.0, 0.0), lost_frames=3)
    for k in (1, 2):
        assert tracker.update([], 0.1 * k, None, IMAGE) is not None  # predicted meanwhile
    assert tracker.update([], 0.3, None, IMAGE) is None and tracker.lost
    assert tracker.view is View.MISSED and tracker.missed == 3


def test_a_target_right_under_the_gripper_is_hidden_not_lost(track) -> None:
    tracker = track(det("corn", 0.1, 0.1), lost_frames=2)
    under = ObjectPose(0.11, 0.1, 0.0)
    for k in range(1, 6):
        assert tracker.update([], 0.1 * k, under, IMAGE) is not None
        assert tracker.occluded and not tracker.lost


def test_a_still_target_seen_with_noise_is_not_set_moving(track) -> None:
    tracker = track(det("remote_control", 0.1, -0.15))
    noise = [0.002, -0.001, 0.0015, -0.002, 0.0005]
    for k, dy in enumerate(noise, 1):
        tracker.update([det("remote_control", 0.1, -0.15 + dy)], 0.4 * k, None, IMAGE)
    assert tracker.velocity == (0.0, 0.0)
    still = tracker.predict(10.0)
    assert math.hypot(still.x - 0.1, still.y + 0.15) < 0.005


def test_a_moving_target_gets_its_velocity_and_is_predicted_ahead(track) -> None:
    tracker = track(det("toy_mouse", 0.0, 0.0))
    slide(tracker, 0.1, frames=10)  # 10 cm/s along x for 1 s
    vx, vy = tracker.velocity
    assert vx == pytest.approx(0.1, abs=0.01) and abs(vy) < 0.005 and tracker.measured
    assert tracker.predict(1.5).x == pytest.approx(0.15, abs=0.01)


def test_a_frame_with_no_detection_pass_is_tracked_only_by_a_template(track) -> None:
    tracker = track(det("corn", 0.0, 0.0))
    found = tracker.track(IMAGE, 0.05, None)
    assert found is False  # no mask, no template: nothing to find the target by
    assert tracker.predict(0.05).x == pytest.approx(0.0, abs=1e-9)


def test_the_kind_builds_its_tracker() -> None:
    from decograsp.perception.tracking.fused import FollowedTarget
    from decograsp.perception.tracking.gated import TargetTracker

    first, frame = det("corn", 0.0, 0.0), Frame(IMAGE, 0.0, 0)
    assert isinstance(make_tracker(TrackerKind.detections, first, frame, CAMERA), TargetTracker)
    assert isinstance(make_tracker(TrackerKind.template, first, frame, CAMERA), FollowedTarget)
