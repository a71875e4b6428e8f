"""Calibrating a camera to the table from one view of the marker board: capture, fit, save.

The fit itself is :func:`~decograsp.perception.calibration.calibrate_image`; this module
gets the image from one of three sources (a photo with its intrinsics, a RealSense, or the
simulated camera), writes the calibration file, and, for the simulator, measures the fit
against the exact camera. ``decograsp calibrate`` is a thin command over
:func:`calibrate_from`. OpenCV and the RealSense SDK are imported only when used.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from decograsp.cameras.model import PinholeCamera
from decograsp.objects.board import MarkerBoard
from decograsp.perception.board import BoardObservation
from decograsp.perception.calibration import MAX_REPROJECTION_PX, CalibrationReport
from decograsp.types import CameraIntrinsics

TRUTH_HEIGHTS: tuple[float, float] = (0.0, 0.05)  # m: planes a simulator fit is checked on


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


@dataclass(frozen=True)
class CalibrationResult:
    """A calibration written to ``path``, with what the command reports about it.

    Attributes:
        path: The calibration file written.
        camera: The fitted camera.
        report: The fit's checks (reprojection, conditioning, back-projection).
        seen: The markers found.
        board: The board fitted on.
        truth_mm: Simulator only: the largest distance (mm) over the image between the
            fitted and the exact pixel -> table mapping, at the table and 5 cm above it
            (:data:`TRUTH_HEIGHTS`); None for a real camera.
    """

    path: Path
    camera: PinholeCamera
    report: CalibrationReport
    seen: BoardObservation
    board: MarkerBoard
    truth_mm: tuple[float, float] | None = None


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
    from decograsp.storage import read_rgb

    return Capture(read_rgb(source.image), source.intrinsics)


def calibrate_from(
    source: CalibrationSource,
    board: MarkerBoard,
    out: Path,
    max_reprojection_px: float = MAX_REPROJECTION_PX,
) -> CalibrationResult:
    """Capture the board from ``source``, fit the camera to it and write ``out``.

    Raises:
        CalibrationError: a fit that cannot be trusted (nothing is written then).
        ConfigError, CameraError, MissingDependency: see :func:`capture`.
    """
    from decograsp.perception.calibration import (
        calibrate_image,
        mapping_difference_mm,
        save_calibration,
    )

    shot = capture(source, board)
    camera, report, seen = calibrate_image(shot.rgb, board, shot.intrinsics, max_reprojection_px)
    save_calibration(out, camera, report, board.as_json())
    truth_mm = None
    if shot.truth is not None:
        k, (low, high) = shot.intrinsics, TRUTH_HEIGHTS
        truth_mm = (
            mapping_difference_mm(camera, shot.truth, k.width, k.height, low),
            mapping_difference_mm(camera, shot.truth, k.width, k.height, high),
        )
    return CalibrationResult(out, camera, report, seen, board, truth_mm)


def write_board(path: Path, board: MarkerBoard) -> tuple[float, float]:
    """Write the printable board (PNG, 2 px/mm); return the sheet's size (m) to print at."""
    from PIL import Image

    from decograsp.storage import atomic_write_image

    atomic_write_image(path, Image.fromarray(board.image()))
    return board.sheet_size()
