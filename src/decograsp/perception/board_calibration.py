"""Calibrating a camera to the table from one image of the marker board: fit, save, check.

The image comes from :func:`decograsp.cameras.board_capture.capture` (a photo, a RealSense
or the simulated camera); the fit itself is
:func:`~decograsp.perception.calibration.calibrate_image`. This module writes the
calibration file and, where the exact camera is known (the simulator), measures the fit
against it. ``decograsp calibrate`` is a thin command over the two.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from decograsp.cameras.board_capture import Capture
from decograsp.cameras.model import PinholeCamera
from decograsp.objects.board import MarkerBoard
from decograsp.perception.board import BoardObservation
from decograsp.perception.calibration import MAX_REPROJECTION_PX, CalibrationReport

TRUTH_HEIGHTS: tuple[float, float] = (0.0, 0.05)  # m: planes a simulator fit is checked on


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


def calibrate_from(
    shot: Capture,
    board: MarkerBoard,
    out: Path,
    max_reprojection_px: float = MAX_REPROJECTION_PX,
) -> CalibrationResult:
    """Fit the camera to ``board`` in one image of it; write ``out`` and its areas file.

    The areas file (:func:`~decograsp.perception.mask_areas.areas_path`) holds the catalog's
    full-mask areas M for the fitted camera, beside the calibration.

    Raises:
        CalibrationError: a fit that cannot be trusted (nothing is written then).
    """
    from decograsp.perception.calibration import (
        calibrate_image,
        mapping_difference_mm,
        save_calibration,
    )
    from decograsp.perception.mask_areas import areas_for, areas_path, save_areas

    camera, report, seen = calibrate_image(shot.rgb, board, shot.intrinsics, max_reprojection_px)
    save_calibration(out, camera, report, board.as_json())
    save_areas(areas_path(out), areas_for(camera))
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
