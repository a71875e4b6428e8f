"""LabelMe files' parts: shapes as masks, drawn the way LabelMe's exporters draw them; images.

PIL ``ImageDraw``, fill and outline: a rectangle from ``(x0, y0)`` to ``(x1, y1)`` covers
``(x1 - x0 + 1) * (y1 - y0 + 1)`` pixels. A shape that cannot be used raises :class:`Drop`
with the reason, a file :class:`Skip` (:mod:`decograsp.perception.data.labelme` records both).
"""

from __future__ import annotations

import base64
import binascii
import io
import math
import struct
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageOps

AREA_SHAPES = ("polygon", "rectangle", "circle", "mask")
NO_AREA_SHAPES = ("line", "linestrip", "point", "points")
PNG_MODES = ("1", "L", "LA", "P", "RGB", "RGBA", "I", "I;16")
IMAGE_ERRORS = (
    OSError,
    SyntaxError,
    ValueError,
    EOFError,
    struct.error,
    Image.DecompressionBombError,
)


class Skip(Exception):
    """A whole LabelMe file cannot be used."""


class Drop(Exception):
    """One shape cannot be used."""


def b64decode(text: str) -> bytes:
    """Decode base64, tolerating whitespace and a ``data:...;base64,`` prefix."""
    if text.startswith("data:") and "," in text:
        text = text.split(",", 1)[1]
    return base64.b64decode("".join(text.split()), validate=True)


def shape_points(shape: dict[str, Any]) -> list[tuple[float, float]]:
    """A shape's ``points`` as finite (x, y) pairs."""
    pts = shape.get("points")
    if not isinstance(pts, list):
        raise Drop("'points' is missing or not a list")
    out: list[tuple[float, float]] = []
    for p in pts:
        if (
            not isinstance(p, list | tuple)
            or len(p) != 2
            or not all(isinstance(c, int | float) and not isinstance(c, bool) for c in p)
        ):
            raise Drop(f"point {p!r} is not an [x, y] pair of numbers")
        x, y = float(p[0]), float(p[1])
        if not (math.isfinite(x) and math.isfinite(y)):
            raise Drop(f"non-finite coordinate in point {p!r}")
        out.append((x, y))
    return out


def polygon_area(pts: list[tuple[float, float]]) -> float:
    """The shoelace area of a polygon, pixels."""
    xs = np.array([p[0] for p in pts])
    ys = np.array([p[1] for p in pts])
    return 0.5 * abs(float(np.dot(xs, np.roll(ys, -1)) - np.dot(ys, np.roll(xs, -1))))


def decode_mask_png(shape: dict[str, Any]) -> NDArray[np.bool_]:
    """The bool patch of a ``mask`` shape (its base64 PNG; alpha or grey > 0 is in)."""
    text = shape.get("mask")
    if not isinstance(text, str) or not text:
        raise Drop("mask shape has no base64 'mask'")
    try:
        with Image.open(io.BytesIO(b64decode(text))) as im:
            im.load()
            if im.mode in ("RGBA", "LA", "PA") or (im.mode == "P" and "transparency" in im.info):
                arr = np.asarray(im.convert("RGBA"))[..., 3] > 0
            else:
                arr = np.asarray(im.convert("L")) > 0
    except (binascii.Error, *IMAGE_ERRORS) as e:
        raise Drop(f"'mask' is not a readable base64 image: {e}") from None
    return arr


def rasterise(shape: dict[str, Any], width: int, height: int) -> NDArray[np.bool_]:
    """The (H, W) bool mask of one shape; raises :class:`Drop` with the reason."""
    kind = shape.get("shape_type")
    kind = "polygon" if kind is None else kind  # LabelMe's default
    if kind in NO_AREA_SHAPES:
        raise Drop(f"shape_type {kind!r} has no area")
    if kind not in AREA_SHAPES:
        raise Drop(f"unsupported shape_type {kind!r}")
    pts = shape_points(shape)
    canvas = Image.new("L", (width, height), 0)
    draw = ImageDraw.Draw(canvas)
    if kind == "polygon":
        if len(pts) < 3:
            raise Drop(f"polygon needs at least 3 points, got {len(pts)}")
        if polygon_area(pts) <= 0:
            raise Drop("polygon has zero area")
        draw.polygon(pts, fill=1, outline=1)
    elif kind == "rectangle":
        if len(pts) != 2:
            raise Drop(f"rectangle needs 2 corner points, got {len(pts)}")
        (xa, ya), (xb, yb) = pts
        if xa == xb or ya == yb:
            raise Drop("rectangle has zero area")
        draw.rectangle([min(xa, xb), min(ya, yb), max(xa, xb), max(ya, yb)], fill=1, outline=1)
    elif kind == "circle":
        if len(pts) != 2:
            raise Drop(f"circle needs a centre and a point on it, got {len(pts)} points")
        (cx, cy), (px, py) = pts
        r = math.hypot(px - cx, py - cy)
        if r <= 0:
            raise Drop("circle has zero radius")
        draw.ellipse([cx - r, cy - r, cx + r, cy + r], fill=1, outline=1)
    else:  # mask
        if len(pts) != 2:
            raise Drop(f"mask needs 2 bbox points, got {len(pts)}")
        patch = decode_mask_png(shape)
        x0 = round(min(pts[0][0], pts[1][0]))
        y0 = round(min(pts[0][1], pts[1][1]))
        bw = round(max(pts[0][0], pts[1][0])) - x0 + 1
        bh = round(max(pts[0][1], pts[1][1])) - y0 + 1
        ph, pw = patch.shape
        if abs(pw - bw) > 1 or abs(ph - bh) > 1:
            raise Drop(f"mask image is {pw}x{ph} px but its bbox is {bw}x{bh} px")
        full = np.zeros((height, width), dtype=bool)
        xs, ys = max(x0, 0), max(y0, 0)
        xe, ye = min(x0 + pw, width), min(y0 + ph, height)
        if xe > xs and ye > ys:
            full[ys:ye, xs:xe] = patch[ys - y0 : ye - y0, xs - x0 : xe - x0]
        return full
    return np.asarray(canvas) > 0


def image_file(json_path: Path, image_path: str) -> Path:
    """Where ``imagePath`` points, with Windows separators and absolute paths handled."""
    norm = image_path.replace("\\", "/")
    candidate = json_path.parent / norm
    if candidate.is_file():
        return candidate
    if PureWindowsPath(image_path).is_absolute() or PurePosixPath(norm).is_absolute():
        # Made on another machine: LabelMe keeps the image next to its JSON file.
        beside = json_path.parent / PurePosixPath(norm).name
        if beside.is_file():
            return beside
    return candidate


def load_image(data: dict[str, Any], json_path: Path) -> Image.Image:
    """A LabelMe file's image (embedded or beside it), upright as LabelMe shows it."""
    image_data = data.get("imageData")
    image_path = data["imagePath"]
    if image_data is not None:
        if not isinstance(image_data, str):
            raise Skip("'imageData' is neither base64 text nor null")
        try:
            blob = b64decode(image_data)
        except (binascii.Error, ValueError):
            raise Skip("'imageData' is not valid base64") from None
        where = "embedded imageData"
    else:
        if not isinstance(image_path, str) or not image_path.strip():
            raise Skip("no imageData and no imagePath")
        path = image_file(json_path, image_path)
        if not path.is_file():
            raise Skip(f"image not found: {image_path!r} (looked for {path})")
        try:
            blob = path.read_bytes()
        except OSError as e:
            raise Skip(f"cannot read image {image_path!r}: {e.strerror or e}") from None
        where = f"image {image_path!r}"
    try:
        opened = Image.open(io.BytesIO(blob))
        opened.load()  # decodes the pixels: catches truncated and corrupt files
        # LabelMe shows (and so annotates) images turned upright by their EXIF orientation.
        return ImageOps.exif_transpose(opened)
    except IMAGE_ERRORS as e:
        raise Skip(f"{where} is unreadable or truncated: {e}") from None


def png_ready(image: Image.Image) -> Image.Image:
    """``image`` in a mode PNG can store."""
    if image.mode in PNG_MODES:
        return image
    has_alpha = "A" in image.getbands() or "transparency" in image.info
    return image.convert("RGBA" if has_alpha else "RGB")
