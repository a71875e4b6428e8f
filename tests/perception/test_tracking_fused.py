"""The detect-then-track tracker: detections and a template fused by the motion filter."""

import math

import numpy as np
import pytest

from builders import det
from decograsp.cameras.sim import SimCamera
from decograsp.perception.detect import OracleDetector
from decograsp.perception.tracking.fused import FollowedTarget, FollowSettings
from decograsp.perception.tracking.views import View
from decograsp.sim import layouts
from decograsp.sim.world import SimWorld
from decograsp.types import Detection, ObjectPose

DETECTIONS_ONLY = FollowSettings(template=False)
NO_IMAGE = np.zeros((600, 600, 3), np.uint8)


@pytest.fixture()
def follower(world: SimWorld):
    camera = SimCamera(world).model

    def make(first: Detection, lost_frames: int = 5) -> FollowedTarget:
        return FollowedTarget(first, NO_IMAGE, 0.0, camera, lost_frames, settings=DETECTIONS_ONLY)

    return make


def test_between_late_detections_the_template_follows_a_sliding_mouse(world: SimWorld) -> None:
    layout = layouts.moving(world, np.random.default_rng(3), speed=0.08, path="straight")
    layouts.apply(world, layout)
    name = layout.moving[0]
    camera = SimCamera(world)
    detector = OracleDetector(world.class_of, camera.model)
    frame = camera.read()
    (first,) = detector.detect(frame)
    target = FollowedTarget(first, frame.rgb, frame.timestamp, camera.model)
    pending, errors = [], []
    truth = world.object_state(name).pose
    for k in range(1, 31):  # 1.5 s at 20 frames a second
        before = truth
        world.step(25)
        frame = camera.read()
        assert target.track(frame.rgb, frame.timestamp, None)
        if k % 4 == 0:  # a detection pass every 4 frames, which takes 2 frames to finish
            pending.append((frame, detector.detect(frame)))
        if pending and k % 4 == 2:
            seen, detections = pending.pop(0)
            assert target.update(detections, seen.timestamp, None, seen.rgb) is not None
        truth = world.object_state(name).pose
        now = target.predict(frame.timestamp)
        errors.append(math.hypot(now.x - truth.x, now.y - truth.y))
    assert float(np.median(errors)) < 0.003  # issue 23's target for the tracker
    true_velocity = ((truth.x - before.x) / 0.05, (truth.y - before.y) / 0.05)
    assert math.dist(target.velocity, true_velocity) < 0.015


def test_one_jumpy_view_does_not_set_a_still_target_moving(follower) -> None:
    target = follower(det("remote_control", 0.1, -0.15))
    target.update([det("remote_control", 0.1, -0.158)], 0.4)  # 8 mm off, the arm close by
    assert target.velocity == (0.0, 0.0)
    seen, hidden = target.predict(0.4), target.predict(4.4)  # hidden for 4 s: no drift
    assert (hidden.x, hidden.y) == (seen.x, seen.y) and abs(seen.y + 0.154) < 0.005


def test_a_moving_target_is_known_to_move_as_soon_as_its_views_agree(follower) -> None:
    rng = np.random.default_rng(0)
    target = follower(det("toy_mouse", 0.0, 0.0))
    moving_after = None
    for k in range(1, 11):  # 10 cm/s along x, seen at 10 Hz with 3 mm noise
        x, y = 0.01 * k + rng.normal(0, 0.003), rng.normal(0, 0.003)
        target.update([det("toy_mouse", x, y)], 0.1 * k)
        if moving_after is None and target.velocity != (0.0, 0.0):
            moving_after = k
    assert moving_after is not None and moving_after <= 5
    assert target.velocity == pytest.approx((0.1, 0.0), abs=0.015)


def test_it_takes_the_nearest_of_its_class_and_is_lost_only_away_from_the_gripper(
    follower,
) -> None:
    target = follower(det("corn", 0.0, 0.0), lost_frames=2)
    pose = target.update([det("corn", 0.004, 0.0), det("corn", 0.2, 0.0), det("apple", 0, 0)], 0.1)
    assert pose is not None and target.view is View.SEEN and 0.0 < pose.x <= 0.004
    for k in range(2, 7):  # hidden right under the gripper: never lost
        assert target.update([], 0.1 * k, gripper=ObjectPose(0.01, 0.0, 0.0)) is not None
        assert target.view is View.OCCLUDED and not target.lost
    assert target.update([], 0.7, gripper=ObjectPose(-0.2, 0.0, 0.0)) is not None
    assert target.update([], 0.8, gripper=ObjectPose(-0.2, 0.0, 0.0)) is None and target.lost
