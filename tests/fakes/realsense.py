"""A fake ``pyrealsense2`` module: the calls the adapter makes, with their documented results.

``try_wait_for_frames(timeout_ms)`` returns ``(ok, frames)``; ``get_color_frame()`` is
falsy when the set has no colour frame; frames carry a frame number, a timestamp in ms and
a buffer that the SDK reuses (so the fake overwrites it after each read, to catch an
adapter that does not copy). ``pipeline.start`` fails with RuntimeError when no device is
connected. The script of frames to deliver is a list of ``"ok" | "timeout" | "stale" |
"zeros"``. ``source`` (optional) supplies the pixels of "ok" frames (a scene rendered by
the simulator), and ``intrinsics`` the device's calibration for the stream.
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


class _Frames:
    def __init__(self, color: _ColorFrame | None) -> None:
        self.color = color

    def get_color_frame(self) -> _ColorFrame | None:
        return self.color


@dataclass
class FakeRealSense:
    script: list[str] = field(default_factory=lambda: ["ok"] * 10)
    connected: bool = True
    width: int = 640
    height: int = 480
    source: Callable[[], np.ndarray] | None = None
    intrinsics: tuple[float, float, float, float] = (615.0, 615.0, 320.0, 240.0)

    def __post_init__(self) -> None:
        self.stream = SimpleNamespace(color="color")
        self.format = SimpleNamespace(rgb8="rgb8")
        self.started = self.stopped = False
        self.buffer = np.zeros((self.height, self.width, 3), np.uint8)
        self.number = 0

    # module-level factories of pyrealsense2
    def config(self) -> SimpleNamespace:
        return SimpleNamespace(enable_stream=lambda *a: None, enable_device=lambda s: None)

    def pipeline(self) -> FakeRealSense:
        return self

    # rs.pipeline methods
    def start(self, config: object) -> SimpleNamespace:
        if not self.connected:
            raise RuntimeError("No device connected")
        self.started = True
        intr = _Intrinsics(self.width, self.height, *self.intrinsics)
        stream = SimpleNamespace(
            as_video_stream_profile=lambda: SimpleNamespace(get_intrinsics=lambda: intr)
        )
        return SimpleNamespace(get_stream=lambda kind: stream)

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
        return True, _Frames(frame)
