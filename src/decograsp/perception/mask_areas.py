"""Full-mask areas M for the camera in use: the denominator of the mask ratio r = m / M.

The paper orders clutter by r = m / M, the visible mask of an instance over the mask of the
whole object seen alone. M is a property of the camera as much as of the object: twice the
distance, a quarter of the pixels; twice the resolution, four times as many. So M is
computed for the camera the frames come from, from the catalog's geometry and the pinhole
model: each class stands alone, upright at yaw 0, at the table frame's origin; each of its
primitives is convex, so its silhouette is the convex hull of its projected surface points
(:meth:`~decograsp.objects.parts.Part.hull_points`), and the object's mask is the union of
its primitives', counted at pixel centres. The simulated cell's exact camera and a real
cell's fitted calibration are both a :class:`~decograsp.cameras.model.PinholeCamera`, so one
code path serves both. ``decograsp calibrate`` writes the areas beside the calibration file
(:func:`areas_path`), and a real run reads them from there: the file is where an operator
can see, and replace, the M the clearing order is computed with. For an object the catalog
does not hold, or holds at another size, ``decograsp calibrate areas`` measures M from a
view of it alone (:func:`measure_areas`) into the same file.

(The training data's rule for which instances are labelled visible keeps the areas measured
once by rendering at 600 x 600, :mod:`decograsp.objects.reference_areas`, so datasets stay
byte-identical; the test ``test_full_mask_areas`` holds the two within a few percent.)
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from decograsp.cameras.model import PinholeCamera
from decograsp.errors import CalibrationError, ConfigError
from decograsp.geometry import convex_hull
from decograsp.objects.catalog import CATALOG
from decograsp.objects.parts import ObjectClass
from decograsp.perception.letterbox import matched_scale
from decograsp.storage import atomic_write_json

if TYPE_CHECKING:
    from decograsp.perception.segmenter import Segmenter

AREAS_VERSION = 1


def silhouette_pixels(cls: ObjectClass, camera: PinholeCamera) -> int:
    """Pixels of ``camera``'s frame (not clipped to it) covered by ``cls`` alone at the origin."""
    hulls = [convex_hull(camera.project(part.hull_points())) for part in cls.parts]
    corners = np.vstack(hulls)
    (u0, v0), (u1, v1) = np.floor(corners.min(0)), np.ceil(corners.max(0))
    us, vs = np.meshgrid(np.arange(u0, u1 + 1), np.arange(v0, v1 + 1))
    inside = np.zeros(us.shape, dtype=bool)
    for hull in hulls:
        if len(hull) < 3:
            continue
        # In pixel coordinates (v down) the hull turns the other way: inside is the side
        # every edge has the centre on.
        edges = np.roll(hull, -1, axis=0) - hull
        sides = edges[:, 0, None, None] * (vs - hull[:, 1, None, None]) - edges[
            :, 1, None, None
        ] * (us - hull[:, 0, None, None])
        inside |= np.all(sides >= 0, axis=0) | np.all(sides <= 0, axis=0)
    return int(inside.sum())


@dataclass(frozen=True)
class FullMaskAreas:
    """M of each class, in pixels of the frames of one camera.

    Attributes:
        width: Frame width of the camera, pixels.
        height: Frame height, pixels.
        pixels: Class name -> M.
    """

    width: int
    height: int
    pixels: dict[str, float]

    def of(self, class_name: str) -> float:
        """M of ``class_name``.

        Raises:
            ConfigError: a class without an area (not in the catalog, so no geometry).
        """
        try:
            return self.pixels[class_name]
        except KeyError:
            raise ConfigError(
                f"no full-mask area for {class_name!r}: only catalog classes have the geometry"
                " it is computed from (add the class to the catalog)"
            ) from None

    def as_json(self) -> dict[str, Any]:
        """The file's contents."""
        return {
            "version": AREAS_VERSION,
            "width": self.width,
            "height": self.height,
            "pixels": {k: round(v, 1) for k, v in sorted(self.pixels.items())},
        }


_COMPUTED: dict[tuple[Any, ...], FullMaskAreas] = {}  # a camera's areas, computed once


def areas_for(camera: PinholeCamera, classes: Iterable[str] | None = None) -> FullMaskAreas:
    """M of every catalog class (or of ``classes``) for ``camera``, from the geometry.

    Raises:
        ConfigError: a class not in the catalog.
    """
    names = tuple(CATALOG) if classes is None else tuple(classes)
    unknown = [n for n in names if n not in CATALOG]
    if unknown:
        raise ConfigError(f"no geometry for {', '.join(unknown)}: not catalog classes")
    key = (camera.intrinsics, camera.T_table_camera.tobytes(), names)
    if key not in _COMPUTED:
        k = camera.intrinsics
        pixels = {n: float(silhouette_pixels(CATALOG[n], camera)) for n in names}
        _COMPUTED[key] = FullMaskAreas(k.width, k.height, pixels)
    return _COMPUTED[key]


def areas_path(calibration: str | Path) -> Path:
    """Where ``decograsp calibrate`` writes the areas of a calibration file's camera."""
    p = Path(calibration)
    return p.with_name(f"{p.stem}.areas.json")


def save_areas(path: str | Path, areas: FullMaskAreas) -> Path:
    """Write ``areas`` atomically."""
    return atomic_write_json(path, areas.as_json())


def load_areas(path: str | Path, camera: PinholeCamera) -> FullMaskAreas:
    """Read an areas file and check it is for ``camera``'s frame size.

    Raises:
        CalibrationError: a missing or malformed file, or one for another frame size.
    """
    path = Path(path)
    try:
        d = json.loads(path.read_text())
        if d.get("version") != AREAS_VERSION:
            raise CalibrationError(f"{path}: areas version {d.get('version')!r}")
        stored = FullMaskAreas(
            int(d["width"]), int(d["height"]), {str(k): float(v) for k, v in d["pixels"].items()}
        )
    except FileNotFoundError:
        raise CalibrationError(f"{path}: no such areas file (run decograsp calibrate)") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError, AttributeError) as e:
        raise CalibrationError(f"{path}: not a valid areas file ({e})") from None
    k = camera.intrinsics
    if (stored.width, stored.height) != (k.width, k.height):
        raise CalibrationError(
            f"{path} is for {stored.width}x{stored.height} frames, the camera gives"
            f" {k.width}x{k.height}: calibrate again, which rewrites both"
        )
    return stored


def measure_areas(
    segmenter: Segmenter, camera: PinholeCamera, views: dict[str, NDArray[np.uint8]]
) -> dict[str, float]:
    """M of each class from a frame of it alone (``views``: class -> RGB frame of ``camera``).

    The segmenter's best detection of the class in its view, its mask counted in frame
    pixels: how an object the catalog does not hold (or holds at another size) gets its M.

    Raises:
        ConfigError: a class the model does not know, a frame of another size than the
            camera's, or a view in which the class is not found.
    """
    k, size = camera.intrinsics, segmenter.config.image_size
    scale = matched_scale(camera, size)
    out = {}
    for name, rgb in views.items():
        if name not in segmenter.config.classes:
            raise ConfigError(f"view of {name!r}: not a class of the model")
        if rgb.shape[:2] != (k.height, k.width):
            raise ConfigError(
                f"view of {name!r} is {rgb.shape[1]}x{rgb.shape[0]} px, the camera's frames"
                f" {k.width}x{k.height}"
            )
        found = [i for i in segmenter.predict(rgb, scale=scale) if i.class_name == name]
        if not found:
            raise ConfigError(f"no {name} found in its view: is it alone, in view, and lit?")
        best = max(found, key=lambda i: i.score)
        out[name] = float(np.count_nonzero(best.mask))
    return out


def update_areas(
    calibration: str | Path,
    camera: PinholeCamera,
    segmenter: Segmenter,
    views: dict[str, NDArray[np.uint8]],
) -> tuple[Path, dict[str, float], FullMaskAreas]:
    """Measure ``views`` of ``camera`` into the areas file beside its ``calibration`` file.

    The other classes keep their areas (the file's, else the catalog's geometry). Returns
    the file, the areas measured (:func:`measure_areas`), and the areas known before.
    """
    measured = measure_areas(segmenter, camera, views)
    path = areas_path(calibration)
    known = load_areas(path, camera) if path.exists() else areas_for(camera)
    k = camera.intrinsics
    save_areas(path, FullMaskAreas(k.width, k.height, {**known.pixels, **measured}))
    return path, measured, known
