"""The printed ArUco marker board that ties the camera to the table frame.

The board is a printed sheet of square ArUco markers laid flat on the table at a known
place: its markers' corners are the known table points the calibration fits to
(:mod:`decograsp.perception.calibration`). The same board is rendered on the simulated
table (``SceneConfig(board=...)``), which is how the calibration is tested.

Layout convention (also the printed image's): the image's columns run along the table's
+x, its rows along -y, so the sheet looks in print as it does to the overhead camera.
Markers are numbered row by row from the top-left, starting at ``first_id``; each marker's
corners are listed in ArUco's order (top-left, top-right, bottom-right, bottom-left of the
printed marker).

OpenCV is imported lazily: it comes with the ``real`` (and ``test``) extra.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from decograsp.errors import ConfigError, MissingDependency

QUIET_ZONE = 0.5  # white margin around each marker, in marker sizes (detection needs one)


def import_cv2() -> Any:
    """OpenCV, or a :class:`MissingDependency` naming what to install."""
    try:
        import cv2
    except ImportError:
        raise MissingDependency(
            "table calibration needs OpenCV: pip install 'decograsp[real]' "
            "(or opencv-python-headless>=4.10)"
        ) from None
    return cv2


@dataclass(frozen=True)
class MarkerBoard:
    """A grid of ArUco markers at a known place on the table.

    Attributes:
        dictionary: OpenCV predefined ArUco dictionary name.
        columns: Markers along the table's x.
        rows: Markers along the table's y.
        marker_size: Side of a marker's black square, metres (measure the print!).
        pitch: Distance between neighbouring marker centres along (x, y), metres.
        centre: Table-frame (x, y) of the board's centre, metres.
        first_id: Id of the top-left marker.
    """

    dictionary: str = "DICT_4X4_50"
    columns: int = 4
    rows: int = 3
    marker_size: float = 0.06
    pitch: tuple[float, float] = (0.16, 0.16)
    centre: tuple[float, float] = (0.0, 0.0)
    first_id: int = 0

    def __post_init__(self) -> None:
        if not self.dictionary.startswith("DICT_"):
            raise ConfigError(f"{self.dictionary!r} is not an OpenCV ArUco dictionary name")
        if self.columns < 1 or self.rows < 1 or self.columns * self.rows < 4:
            raise ConfigError("a marker board needs at least 4 markers")
        if not (0.005 <= self.marker_size <= 0.5):
            raise ConfigError(f"marker size {self.marker_size} m outside 5 mm..0.5 m")
        if min(self.pitch) < self.marker_size * (1 + QUIET_ZONE):
            raise ConfigError("marker pitch leaves no white margin between markers")

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> MarkerBoard:
        """A board from its JSON fields (as written by :meth:`as_json`).

        Raises:
            ConfigError: unknown fields or an impossible layout.
        """
        unknown = set(d) - set(cls.__dataclass_fields__)
        if unknown:
            raise ConfigError(f"unknown marker board fields: {', '.join(sorted(unknown))}")
        fields = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
        return cls(**fields)

    def as_json(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @property
    def ids(self) -> tuple[int, ...]:
        """Marker ids, row by row from the top-left."""
        return tuple(range(self.first_id, self.first_id + self.columns * self.rows))

    def marker_centres(self) -> dict[int, tuple[float, float]]:
        """Table-frame (x, y) of each marker's centre."""
        out = {}
        for k, marker_id in enumerate(self.ids):
            r, c = divmod(k, self.columns)
            x = self.centre[0] + (c - (self.columns - 1) / 2) * self.pitch[0]
            y = self.centre[1] + ((self.rows - 1) / 2 - r) * self.pitch[1]
            out[marker_id] = (x, y)
        return out

    def corners(self) -> dict[int, NDArray[np.float64]]:
        """Table-frame (x, y) of each marker's four corners (4, 2), in ArUco's order."""
        h = self.marker_size / 2
        offsets = np.array([[-h, h], [h, h], [h, -h], [-h, -h]])
        return {i: np.asarray(c) + offsets for i, c in self.marker_centres().items()}

    def sheet_size(self) -> tuple[float, float]:
        """(width along x, height along y) of the printed sheet, metres."""
        margin = 2 * QUIET_ZONE * self.marker_size
        return (
            (self.columns - 1) * self.pitch[0] + self.marker_size + margin,
            (self.rows - 1) * self.pitch[1] + self.marker_size + margin,
        )

    def image(self, pixels_per_metre: float = 2000.0) -> NDArray[np.uint8]:
        """The printable sheet as a grey-scale image (white paper, black markers).

        Print it at 100 % scale (2000 px/m is 50.8 px per inch), then measure the printed
        markers and pass the measured ``marker_size``: a scaled print is the commonest
        calibration error.
        """
        cv2 = import_cv2()
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        w, h = self.sheet_size()
        width, height = round(w * pixels_per_metre), round(h * pixels_per_metre)
        sheet = np.full((height, width), 255, np.uint8)
        side = round(self.marker_size * pixels_per_metre)
        x0 = self.centre[0] - w / 2
        y1 = self.centre[1] + h / 2
        for marker_id, (cx, cy) in self.marker_centres().items():
            col = round((cx - x0) * pixels_per_metre - side / 2)
            row = round((y1 - cy) * pixels_per_metre - side / 2)
            sheet[row : row + side, col : col + side] = cv2.aruco.generateImageMarker(
                dictionary, marker_id, side
            )
        return sheet
