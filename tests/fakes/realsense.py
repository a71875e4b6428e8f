"""A fake ``pyrealsense2`` module: the calls the adapter makes, with their documented results.

``try_wait_for_frames(timeout_ms)`` returns ``(ok, frames)``; ``get_color_frame()`` is
falsy when the set has no colour frame; frames carry a frame number, a timestamp in ms and
a buffer that the SDK reuses (so the fake overwrites it after each read, to catch an
adapter that does not copy). ``pipeline.start`` fails with RuntimeError when no device is
connected. The script of frames to deliver is a list of ``"ok" | "timeout" | "stale" |
"zeros"``. ``source`` (optional) supplies the pixels of "ok" frames (a scene rendered by
the simulator), and ``intrinsics`` the device's calibration for the stream.

Depth, as the SDK gives it: ``config.enable_stream(rs.stream.depth, w, h, rs.format.z16,
fps)`` adds Z16 depth frames (uint16 counts of the device's depth unit,
``profile.get_device().first_depth_sensor().get_depth_scale()``, 0 = hole) at the depth
stream's own resolution; only ``rs.align(rs.stream.color).process(frames)`` gives a frame
set whose depth frame is at the colour resolution, pixel for pixel. ``depth_source``
supplies the aligned depth in metres (NaN or 0: hole; e.g. a simulated depth render); the
unaligned frame is it resampled to the depth resolution (not a reprojection, but the shape
and the counts are what an adapter that forgets to align would get). The script event
``"no depth"`` delivers a set whose depth frame is missing (falsy), ``"stale depth"`` a new
colour frame with the previous depth frame (same depth frame number: the depth stream
stalled) and ``"zero depth"`` a depth frame of holes only (a covered or saturated sensor).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np


@dataclass
class _Intrinsics:
    width: int
    height: int
    fx: float = 615.0
    fy: float = 615.0
    ppx: float = 320.0
    ppy: float = 240.0


class _ColorFrame:
    def __init__(self, buffer: np.ndarray, number: int, ms: float) -> None:
        self.buffer, self.number, self.ms = buffer, number, ms

    def __bool__(self) -> bool:
        return True

    def get_frame_number(self) -> int:
        return self.number

    def get_timestamp(self) -> float:
        return self.ms

    def get_data(self) -> np.ndarray:
        return self.buffer


class _DepthFrame:
    def __init__(self, buffer: np.ndarray | None, number: int = 0) -> None:
        self.buffer, self.number = buffer, number

    def __bool__(self) -> bool:
        return self.buffer is not None

    def get_data(self) -> np.ndarray:
        assert self.buffer is not None
        return self.buffer

    def get_frame_number(self) -> int:
        return self.number


class _Frames:
    def __init__(
        self,
        color: _ColorFrame | None,
        depth: _DepthFrame | None = None,
        aligned: _DepthFrame | None = None,
    ) -> None:
        self.color, self.depth, self.aligned = color, depth, aligned

    def get_color_frame(self) -> _ColorFrame | None:
        return self.color

    def get_depth_frame(self) -> _DepthFrame:
        return self.depth or _DepthFrame(None)


class _Align:
    """``rs.align(to)``: ``process`` gives the set with depth in the ``to`` stream's pixels."""

    def __init__(self, to: str) -> None:
        assert to == "color", "the adapter aligns depth to colour"

    def process(self, frames: _Frames) -> _Frames:
        return _Frames(frames.color, frames.aligned)


class _Config:
    def __init__(self) -> None:
        self.streams: dict[str, tuple] = {}

    def enable_stream(self, stream: str, *args: object) -> None:
        self.streams[stream] = args

    def enable_device(self, serial: str) -> None:
        pass


@dataclass
class FakeRealSense:
    script: list[str] = field(default_factory=lambda: ["ok"] * 10)
    connected: bool = True
    width: int = 640
    height: int = 480
    source: Callable[[], np.ndarray] | None = None
    intrinsics: tuple[float, float, float, float] = (615.0, 615.0, 320.0, 240.0)
    depth_source: Callable[[], np.ndarray] | None = None
    depth_scale: float = 0.001  # metres per Z16 count (D4xx default)

    def __post_init__(self) -> None:
        self.stream = SimpleNamespace(color="color", depth="depth")
        self.format = SimpleNamespace(rgb8="rgb8", z16="z16")
        self.started = self.stopped = False
        self.buffer = np.zeros((self.height, self.width, 3), np.uint8)
        self.number = 0
        self.depth_size: tuple[int, int] | None = None  # (width, height) once enabled
        self.depth_number = 0
        self.align = _Align

    # module-level factories of pyrealsense2
    def config(self) -> _Config:
        return _Config()

    def pipeline(self) -> FakeRealSense:
        return self

    # rs.pipeline methods
    def start(self, config: _Config) -> SimpleNamespace:
        if not self.connected:
            raise RuntimeError("No device connected")
        self.started = True
        if "depth" in config.streams:
            w, h, fmt, _ = config.streams["depth"]
            assert fmt == "z16"
            self.depth_size = (int(w), int(h))
            self.depth_buffer = np.zeros((h, w), np.uint16)
            self.aligned_buffer = np.zeros((self.height, self.width), np.uint16)
        intr = _Intrinsics(self.width, self.height, *self.intrinsics)
        stream = SimpleNamespace(
            as_video_stream_profile=lambda: SimpleNamespace(get_intrinsics=lambda: intr)
        )
        sensor = SimpleNamespace(get_depth_scale=lambda: self.depth_scale)
        device = SimpleNamespace(first_depth_sensor=lambda: sensor)
        return SimpleNamespace(get_stream=lambda kind: stream, get_device=lambda: device)

    def stop(self) -> None:
        self.stopped = True

    def try_wait_for_frames(self, timeout_ms: int) -> tuple[bool, _Frames]:
        event = self.script.pop(0) if self.script else "timeout"
        if event == "timeout":
            return False, _Frames(None)
        if event != "stale":
            self.number += 1
        if event == "zeros":
            self.buffer[:] = 0
        elif self.source is not None:
            self.buffer[:] = self.source()
        else:
            self.buffer[:] = (self.number * 37) % 200 + 20
        frame = _ColorFrame(self.buffer, self.number, 1000.0 * self.number / 30)
        if self.depth_size is None or event == "no depth":
            return True, _Frames(frame)
        if event != "stale depth":
            self.depth_number += 1
            self._fill_depth(zeros=event == "zero depth")
        n = self.depth_number
        return True, _Frames(
            frame, _DepthFrame(self.depth_buffer, n), _DepthFrame(self.aligned_buffer, n)
        )

    def _fill_depth(self, zeros: bool = False) -> None:
        """Z16 counts of the aligned metres into the reused buffers (NaN and 0: hole)."""
        if zeros:
            metres = np.zeros((self.height, self.width))
        elif self.depth_source is not None:
            metres = np.asarray(self.depth_source(), dtype=np.float64)
        else:
            metres = np.full((self.height, self.width), 0.5 + 0.01 * self.number)
        counts = np.where(np.isfinite(metres) & (metres > 0), metres / self.depth_scale, 0)
        self.aligned_buffer[:] = np.rint(counts).astype(np.uint16)
        w, h = self.depth_size
        rows = np.arange(h) * self.height // h
        cols = np.arange(w) * self.width // w
        self.depth_buffer[:] = self.aligned_buffer[np.ix_(rows, cols)]
