"""Intel RealSense colour (and optionally depth) camera on pyrealsense2 (the ``real`` extra).

Colour stream (RGB8); with ``depth=True`` also the depth stream (Z16), aligned to the colour
image by the SDK (``rs.align(rs.stream.color)``: depth reprojected into the colour camera,
so that pixel (u, v) of both is the same ray and the colour intrinsics hold for both) and
scaled to metres by the device's depth unit (``get_depth_scale``); holes stay 0.

Every read has a deadline (``try_wait_for_frames``): no frame in time (or, with depth, a
set without its depth frame) raises :class:`~decograsp.errors.CameraTimeout`; the same
frame number twice (colour or depth) raises :class:`~decograsp.errors.StaleFrame`; an
all-zero image or a depth frame without one valid pixel (a sensor that has not started or
a covered lens) raises :class:`~decograsp.errors.CameraError`. The loop moves nothing on
any of them. Pixels are copied out of the SDK's buffers before they are reused.

The camera's pose on the table comes from ``decograsp calibrate`` (``T_table_camera``);
the intrinsics from the device. Frames are not undistorted here: the RealSense colour
stream's distortion is small (Brown-Conrady, near zero on D4xx), which the calibration's
reprojection error reports.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from decograsp.cameras.base import Camera
from decograsp.cameras.model import PinholeCamera
from decograsp.errors import CameraError, CameraTimeout, MissingDependency, StaleFrame
from decograsp.types import CameraIntrinsics, Frame


def _import_rs() -> Any:
    try:
        import pyrealsense2 as rs
    except ImportError:
        raise MissingDependency(
            "the RealSense adapter needs pyrealsense2 (and the system's libusb-1.0-0): "
            "pip install 'decograsp[real]'"
        ) from None
    return rs


class RealSenseCamera(Camera):
    """A RealSense colour stream. Nothing is opened until :meth:`connect`.

    Args:
        T_table_camera: 4x4 camera pose in the table frame, from the calibration file.
        width: Stream width, pixels.
        height: Stream height, pixels.
        fps: Frame rate.
        timeout_ms: Deadline of one read.
        serial: Device serial number (None: the first camera found).
        depth: Also stream depth, aligned to colour, into :attr:`Frame.depth`.
        depth_width: Depth stream width, pixels (848x480 is the D4xx's best depth mode).
        depth_height: Depth stream height, pixels.
        rs_module: The pyrealsense2 module (tests pass a fake).
    """

    def __init__(
        self,
        T_table_camera: NDArray[np.float64],
        width: int = 640,
        height: int = 480,
        fps: int = 30,
        timeout_ms: int = 1000,
        serial: str | None = None,
        depth: bool = False,
        depth_width: int = 848,
        depth_height: int = 480,
        rs_module: Any = None,
    ) -> None:
        self.T_table_camera = np.asarray(T_table_camera, dtype=np.float64)
        if self.T_table_camera.shape != (4, 4) or not np.all(np.isfinite(self.T_table_camera)):
            raise CameraError("T_table_camera must be a finite 4x4 transform")
        self.width, self.height, self.fps, self.timeout_ms = width, height, fps, timeout_ms
        self.serial = serial
        self.depth, self.depth_width, self.depth_height = depth, depth_width, depth_height
        self._rs = rs_module
        self._align: Any = None
        self._depth_scale = 0.0
        self._pipeline: Any = None
        self._model: PinholeCamera | None = None
        self._last_number: int | None = None
        self._last_depth_number: int | None = None
        self._index = 0

    def connect(self) -> RealSenseCamera:
        """Start the colour (and depth) stream and read the intrinsics and depth unit."""
        rs = self._rs or _import_rs()
        self._rs = rs
        config = rs.config()
        if self.serial:
            config.enable_device(self.serial)
        config.enable_stream(rs.stream.color, self.width, self.height, rs.format.rgb8, self.fps)
        if self.depth:
            config.enable_stream(
                rs.stream.depth, self.depth_width, self.depth_height, rs.format.z16, self.fps
            )
        pipeline = rs.pipeline()
        try:
            profile = pipeline.start(config)
        except RuntimeError as e:
            raise CameraError(f"cannot start the RealSense colour stream: {e}") from None
        if self.depth:
            self._depth_scale = float(profile.get_device().first_depth_sensor().get_depth_scale())
            if not self._depth_scale > 0:
                pipeline.stop()
                raise CameraError(f"the device reports a depth unit of {self._depth_scale} m")
            self._align = rs.align(rs.stream.color)
        intr = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
        self._model = PinholeCamera(
            CameraIntrinsics(intr.width, intr.height, intr.fx, intr.fy, intr.ppx, intr.ppy),
            self.T_table_camera,
        )
        self._pipeline = pipeline
        return self

    @property
    def model(self) -> PinholeCamera:
        """Device intrinsics and the calibrated pose."""
        if self._model is None:
            raise CameraError("camera not connected: call connect() first")
        return self._model

    def read(self) -> Frame:
        """One colour frame within ``timeout_ms`` (see the module docstring for faults)."""
        if self._pipeline is None:
            raise CameraError("camera not connected: call connect() first")
        ok, frames = self._pipeline.try_wait_for_frames(self.timeout_ms)
        if ok and self._align is not None:
            frames = self._align.process(frames)
        color = frames.get_color_frame() if ok else None
        if not color:
            raise CameraTimeout(f"no colour frame within {self.timeout_ms} ms")
        number = int(color.get_frame_number())
        if number == self._last_number:
            raise StaleFrame(f"frame {number} delivered twice: the stream has stalled")
        self._last_number = number
        rgb = np.array(np.asanyarray(color.get_data()), dtype=np.uint8, copy=True)
        if rgb.shape != (self.height, self.width, 3):
            raise CameraError(f"unexpected frame shape {rgb.shape}")
        if not rgb.any():
            raise CameraError(f"frame {number} is all zeros (sensor not ready or covered)")
        depth = self._read_depth(frames) if self._align is not None else None
        self._index += 1
        return Frame(
            rgb=rgb,
            timestamp=float(color.get_timestamp()) / 1000.0,
            index=self._index,
            depth=depth,
        )

    def _read_depth(self, frames: Any) -> NDArray[np.float32]:
        """The aligned depth of a frame set in metres (a new array; 0 = hole)."""
        frame = frames.get_depth_frame()
        if not frame:
            raise CameraTimeout("no depth frame with the colour frame")
        number = int(frame.get_frame_number())
        if number == self._last_depth_number:
            raise StaleFrame(f"depth frame {number} delivered twice: the depth stream has stalled")
        self._last_depth_number = number
        # astype makes the copy out of the SDK's buffer.
        depth = np.asanyarray(frame.get_data()).astype(np.float32) * np.float32(self._depth_scale)
        if depth.shape != (self.height, self.width):
            raise CameraError(f"depth {depth.shape} is not aligned to the colour image")
        if not depth.any():
            raise CameraError(f"depth frame {number} has no valid pixel (covered or saturated)")
        return depth

    def close(self) -> None:
        """Stop the stream."""
        if self._pipeline is not None:
            self._pipeline.stop()
            self._pipeline = None
