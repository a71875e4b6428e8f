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
