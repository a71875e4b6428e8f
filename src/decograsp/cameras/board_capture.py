"""One image of the marker board, from a photo, a RealSense or the simulated camera.

What ``decograsp calibrate`` fits (:mod:`decograsp.perception.board_calibration`). The simulator
and the RealSense SDK are imported only for their own source.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from decograsp.cameras.model import PinholeCamera
from decograsp.objects.board import MarkerBoard
from decograsp.types import CameraIntrinsics


@dataclass(frozen=True)
class ImageSource:
    """An undistorted photo of the board and the intrinsics of the camera that took it."""

    image: Path
    intrinsics: CameraIntrinsics


@dataclass(frozen=True)
class RealSenseSource:
    """A RealSense capture (``serial`` None: the first camera found)."""

    serial: str | None = None


@dataclass(frozen=True)
class SimSource:
    """The simulated overhead camera, over a table with the board lying on it."""


CalibrationSource = ImageSource | RealSenseSource | SimSource


@dataclass(frozen=True)
class Capture:
    """One image of the board and the intrinsics of its camera.

    Attributes:
        rgb: The image, (H, W, 3) uint8.
        intrinsics: The camera's intrinsics.
        truth: The exact camera, where the source knows it (the simulator), else None.
    """

    rgb: NDArray[np.uint8]
    intrinsics: CameraIntrinsics
    truth: PinholeCamera | None = None


def capture(source: CalibrationSource, board: MarkerBoard) -> Capture:
    """Take one image of ``board`` from ``source``.

    Raises:
        ConfigError: an unreadable image.
        CameraError, MissingDependency: no RealSense, or no SDK for it.
    """
    if isinstance(source, SimSource):
        os.environ.setdefault("MUJOCO_GL", "egl")
        from decograsp.cameras.sim import SimCamera
        from decograsp.sim.scene import SceneConfig
        from decograsp.sim.world import SimWorld

        world = SimWorld(SceneConfig(board=board, roster=("corn",)))
        with SimCamera(world, segmentation=False) as camera:
            return Capture(camera.read().rgb, camera.model.intrinsics, camera.model)
    if isinstance(source, RealSenseSource):
        from decograsp.cameras.realsense import RealSenseCamera

        with RealSenseCamera(np.eye(4), serial=source.serial).connect() as camera:
            return Capture(camera.read().rgb, camera.model.intrinsics)
    from decograsp.inputs import read_rgb

    return Capture(read_rgb(source.image), source.intrinsics)
