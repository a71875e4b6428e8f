"""The template tracker follows a rendered moving object between detections."""

import math
from dataclasses import replace

import numpy as np
import pytest

from decograsp.cameras.sim import SimCamera
from decograsp.errors import PerceptionError
from decograsp.perception.detect import OracleDetector
from decograsp.perception.tracking.template import MaskTemplate, masked_ccoeff
from decograsp.sim import layouts
from decograsp.sim.world import SimWorld


def test_it_follows_a_sliding_mouse_within_a_few_millimetres(world: SimWorld) -> None:
    layout = layouts.moving(world, np.random.default_rng(3), speed=0.10, path="straight")
    layouts.apply(world, layout)
    name = layout.moving[0]
    camera = SimCamera(world)
    frame = camera.read()
    (detection,) = OracleDetector(world.class_of, camera.model).detect(frame)
    start = world.object_state(name).pose
    template = MaskTemplate(frame.rgb, detection, camera.model)
    expected, errors, drift = detection.pose, [], []
    for _ in range(20):  # 1 s at 20 frames a second: 10 cm, no detection in between
        world.step(25)
        match = template.locate(camera.read().rgb, expected, radius=0.03)
        assert match is not None
        truth = world.object_state(name).pose
        errors.append(math.hypot(match.pose.x - truth.x, match.pose.y - truth.y))
        moved = (match.pose.x - detection.pose.x, match.pose.y - detection.pose.y)
        drift.append(math.hypot(moved[0] - (truth.x - start.x), moved[1] - (truth.y - start.y)))
        expected = match.pose
    assert math.hypot(truth.x - start.x, truth.y - start.y) > 0.08  # it did move
    assert float(np.median(errors)) < 0.003  # issue 23's target, against ground truth
    assert max(drift) < 0.0015  # the patch's shift itself is sub-millimetre
    assert match.pose.theta == detection.pose.theta


def still_mouse(world: SimWorld):
    """A still mouse: the camera, its frame, the true detection and its template."""
    layouts.apply(world, layouts.moving(world, np.random.default_rng(5), speed=0.0))
    camera = SimCamera(world)
    frame = camera.read()
    (detection,) = OracleDetector(world.class_of, camera.model).detect(frame)
    return camera, frame, detection, MaskTemplate(frame.rgb, detection, camera.model)


def test_a_hidden_object_is_no_match_and_a_maskless_detection_no_template(
    world: SimWorld,
) -> None:
    camera, frame, detection, template = still_mouse(world)
    assert template.locate(frame.rgb, detection.pose, 0.03) is not None
    covered = frame.rgb.copy()
    covered[:] = frame.rgb[0, 0]  # the table's colour everywhere: as if the arm hid it
    assert template.locate(covered, detection.pose, 0.03) is None
    with pytest.raises(PerceptionError, match="mask"):
        MaskTemplate(frame.rgb, replace(detection, mask=None), camera.model)


def test_with_nothing_hidden_the_masked_correlation_is_opencvs() -> None:
    cv2 = pytest.importorskip("cv2")
    rng = np.random.default_rng(0)
    window = rng.uniform(0, 255, (40, 50)).astype(np.float32)
    patch = window[10:25, 12:30].copy()
    seen = np.ones(window.shape, dtype=bool)
    ours = masked_ccoeff(window, seen, patch)
    np.testing.assert_allclose(
        ours, cv2.matchTemplate(window, patch, cv2.TM_CCOEFF_NORMED), atol=2e-4
    )


def test_beside_the_arm_the_seen_part_of_the_object_is_still_found(world: SimWorld) -> None:
    camera, frame, detection, template = still_mouse(world)
    ((_, v),) = camera.model.project([[detection.pose.x, detection.pose.y, template.z]])
    hidden = np.zeros(frame.rgb.shape[:2], dtype=bool)
    hidden[: int(v) + 3, :] = True  # a dark arm over the top half of the object and more
    covered = frame.rgb.copy()
    covered[hidden] = (40, 40, 45)
    assert template.locate(covered, detection.pose, 0.03) is None  # seen whole: no match
    match = template.locate(covered, detection.pose, 0.03, hidden)
    assert match is not None
    p = detection.pose
    assert math.hypot(match.pose.x - p.x, match.pose.y - p.y) < 0.0015
    everything = np.ones_like(hidden)
    assert template.locate(covered, detection.pose, 0.03, everything) is None  # none seen
