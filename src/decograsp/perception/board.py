"""Finding the ArUco marker board in an image (the board itself: :mod:`decograsp.objects.board`).

OpenCV is imported lazily: it comes with the ``real`` (and ``test``) extra.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from decograsp.errors import ConfigError
from decograsp.objects.board import MarkerBoard, import_cv2


@dataclass(frozen=True)
class BoardObservation:
    """Marker corners found in one image, paired with their table positions.

    Attributes:
        pixels: Corner pixels (N, 2), sub-pixel refined.
        table: The same corners' table-frame (x, y) (N, 2), metres.
        ids: The board's marker ids found (each gives 4 corners).
        foreign_ids: Markers found that are not on this board (ignored).
    """

    pixels: NDArray[np.float64]
    table: NDArray[np.float64]
    ids: tuple[int, ...]
    foreign_ids: tuple[int, ...]


def find_board(rgb: NDArray[np.uint8], board: MarkerBoard) -> BoardObservation:
    """Detect the board's markers in an RGB image (H, W, 3) uint8."""
    cv2 = import_cv2()
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ConfigError(f"expected an (H, W, 3) uint8 image, got {rgb.shape} {rgb.dtype}")
    dictionary = board.aruco_dictionary()
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    detector = cv2.aruco.ArucoDetector(dictionary, params)
    gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    found, ids, _ = detector.detectMarkers(gray)
    known = board.corners()
    pixels, table, mine, foreign = [], [], [], []
    for quad, marker_id in zip(found, [] if ids is None else ids.ravel(), strict=True):
        marker_id = int(marker_id)
        if marker_id not in known:
            foreign.append(marker_id)
            continue
        mine.append(marker_id)
        pixels.append(np.asarray(quad, dtype=np.float64).reshape(4, 2))
        table.append(known[marker_id])
    return BoardObservation(
        pixels=np.concatenate(pixels) if pixels else np.zeros((0, 2)),
        table=np.concatenate(table) if table else np.zeros((0, 2)),
        ids=tuple(sorted(mine)),
        foreign_ids=tuple(sorted(foreign)),
    )
