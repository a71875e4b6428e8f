"""The RealSense adapter against a fake pyrealsense2 (no device)."""

import numpy as np
import pytest

from decograsp.cameras.realsense import RealSenseCamera
from decograsp.errors import CameraError, CameraTimeout, StaleFrame
from fakes.realsense import FakeRealSense

POSE = np.eye(4)


def test_frames_are_copied_counted_and_carry_the_device_intrinsics() -> None:
    rs = FakeRealSense(script=["ok", "ok"])
    with RealSenseCamera(POSE, rs_module=rs).connect() as cam:
        first = cam.read()
        value = int(first.rgb[0, 0, 0])
        second = cam.read()  # the fake reuses its buffer, like the SDK
        assert int(first.rgb[0, 0, 0]) == value != int(second.rgb[0, 0, 0])
        assert first.rgb.shape == (480, 640, 3) and second.index == 2
        assert second.timestamp > first.timestamp
        assert cam.model.intrinsics.fx == 615.0 and cam.model.intrinsics.cx == 320.0
    assert rs.stopped


@pytest.mark.parametrize(
    ("script", "error"),
    [(["timeout"], CameraTimeout), (["ok", "stale"], StaleFrame), (["zeros"], CameraError)],
)
def test_no_stale_or_blank_frames_raise_typed_errors(script, error) -> None:
    cam = RealSenseCamera(POSE, rs_module=FakeRealSense(script=list(script))).connect()
    with pytest.raises(error):
        for _ in script:
            cam.read()


def test_missing_device_and_unconnected_use_are_clear_errors() -> None:
    with pytest.raises(CameraError, match="cannot start"):
        RealSenseCamera(POSE, rs_module=FakeRealSense(connected=False)).connect()
    cam = RealSenseCamera(POSE, rs_module=FakeRealSense())
    with pytest.raises(CameraError, match="not connected"):
        cam.read()
    with pytest.raises(CameraError, match="4x4"):
        RealSenseCamera(np.full((4, 4), np.nan))


def test_missing_sdk_names_the_extra(monkeypatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "pyrealsense2", None)  # import now raises ImportError
    with pytest.raises(ImportError, match=r"decograsp\[real\]"):
        RealSenseCamera(POSE).connect()


def test_without_depth_no_depth_stream_is_opened() -> None:
    rs = FakeRealSense(script=["ok"])
    frame = RealSenseCamera(POSE, rs_module=rs).connect().read()
    assert frame.depth is None and rs.depth_size is None


def test_depth_is_aligned_to_colour_and_in_metres_with_holes_at_zero() -> None:
    rng = np.random.default_rng(3)
    metres = rng.uniform(0.3, 1.2, (480, 640))
    metres[:10] = np.nan  # holes in the source: the SDK gives 0
    metres[-10:] = 0.0
    rs = FakeRealSense(script=["ok", "ok"], depth_source=lambda: metres, depth_scale=0.00025)
    with RealSenseCamera(POSE, depth=True, rs_module=rs).connect() as cam:
        assert rs.depth_size == (848, 480)  # the depth stream keeps its own resolution
        first = cam.read()
        depth = first.depth
        assert depth is not None and depth.dtype == np.float32 and depth.shape == (480, 640)
        assert np.all(depth[:10] == 0) and np.all(depth[-10:] == 0)
        inner = slice(10, -10)
        assert np.abs(depth[inner] - metres[inner]).max() <= 0.00025 / 2 + 1e-6  # one count
        metres[:] = 0.7
        second = cam.read()  # the fake reuses its depth buffer, like the SDK
        assert np.all(second.depth[inner] == pytest.approx(0.7, abs=2e-4))
        assert np.abs(first.depth[inner] - 0.7).max() > 0.3  # the first frame was copied


def test_a_set_without_its_depth_frame_is_a_timeout() -> None:
    rs = FakeRealSense(script=["ok", "no depth"])
    cam = RealSenseCamera(POSE, depth=True, rs_module=rs).connect()
    assert cam.read().depth is not None
    with pytest.raises(CameraTimeout, match="depth"):
        cam.read()


def test_a_stalled_depth_stream_is_a_stale_frame_even_with_fresh_colour() -> None:
    rs = FakeRealSense(script=["ok", "stale depth", "ok"])
    cam = RealSenseCamera(POSE, depth=True, rs_module=rs).connect()
    assert cam.read().depth is not None
    with pytest.raises(StaleFrame, match="depth frame 1"):
        cam.read()
    assert cam.read().depth is not None  # the stream came back: reading goes on


def test_a_depth_frame_of_holes_only_is_refused() -> None:
    rs = FakeRealSense(script=["zero depth", "ok"])
    cam = RealSenseCamera(POSE, depth=True, rs_module=rs).connect()
    with pytest.raises(CameraError, match="no valid pixel"):
        cam.read()
    assert cam.read().depth.any()


def test_rendered_depth_through_the_realsense_path_rejects_a_phantom(clean_world) -> None:
    """Sim depth, quantised to 1 mm counts by the fake SDK: objects keep their height."""
    from decograsp.cameras.sim import SimCamera
    from decograsp.objects.catalog import CATALOG
    from decograsp.perception.depth import MIN_HEIGHT, mask_height
    from decograsp.sim.world import Placement

    clean_world.place([Placement("remote_control", 0.1, 0.1, 0.0)])
    clean_world.settle(0.3)
    sim = SimCamera(clean_world, width=640, height=480, depth=True)
    rendered = sim.read()
    k = sim.model.intrinsics
    rs = FakeRealSense(
        script=["ok"],
        source=lambda: rendered.rgb,
        depth_source=lambda: rendered.depth,
        intrinsics=(k.fx, k.fy, k.cx, k.cy),
    )
    with RealSenseCamera(sim.model.T_table_camera, depth=True, rs_module=rs).connect() as cam:
        frame = cam.read()
        remote = rendered.instance_ids == clean_world.object_names.index("remote_control")
        h = mask_height(remote, frame.depth, cam.model)
        assert h == pytest.approx(CATALOG["remote_control"].bounds()[2], abs=2e-3)
        bare = np.zeros_like(remote)
        bare[400:440, 100:140] = True  # bare table, clear of the arm
        assert not (bare & (rendered.instance_ids >= 0)).any()
        assert mask_height(bare, frame.depth, cam.model) < MIN_HEIGHT / 2
    sim.close()
