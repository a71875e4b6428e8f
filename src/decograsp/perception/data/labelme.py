"""Import LabelMe annotations into a decograsp dataset (see :mod:`decograsp.perception.data.coco`).

A LabelMe folder holds one JSON file per image (in any depth of subfolders). Each file names
its image by ``imagePath`` (relative to the JSON file) and may embed it as base64
``imageData``; its ``shapes`` are drawn outlines with a ``label`` each. The import turns them
into a dataset with a *fixed* class list, so category ids are the same across every dataset
made with that list.

Shapes are rasterised the way LabelMe's own exporters do it (PIL ``ImageDraw``, fill and
outline), so a rectangle from ``(x0, y0)`` to ``(x1, y1)`` covers ``(x1 - x0 + 1) * (y1 - y0 +
1)`` pixels. Shapes with the same ``label`` and the same non-null ``group_id`` make one
instance (the union of their masks), as LabelMe's instance export does.

Nothing is dropped silently: a file that cannot be used is *skipped* with a reason, a shape
that cannot be used is *dropped* with a reason, and both lists are in the returned
:class:`ImportReport` and in ``import_report.json`` next to the dataset.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np
from numpy.typing import NDArray

from decograsp.errors import ConfigError
from decograsp.perception.data import coco
from decograsp.perception.data.labelme_shapes import (
    Drop,
    Skip,
    load_image,
    png_ready,
    rasterise,
)
from decograsp.storage import atomic_write_image, atomic_write_json

REPORT = "import_report.json"
BACKGROUND_NAMES = ("__background__", "_background_")


@dataclass(frozen=True)
class ImportReport:
    """What an import wrote and what it left out, and why.

    Attributes:
        images_written: Images converted into the dataset (with or without instances).
        instances_written: Annotations (instances) written.
        skipped: ``(file, reason)`` for each LabelMe file left out as a whole; ``file`` is
            relative to the source folder, with ``/`` separators.
        dropped_shapes: ``(file, label, reason)`` for each shape (or grouped instance) left
            out of an otherwise converted file.

    """

    images_written: int
    instances_written: int
    skipped: list[tuple[str, str]] = field(default_factory=list)
    dropped_shapes: list[tuple[str, str, str]] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """The report as written to ``import_report.json``."""
        return {
            "images_written": self.images_written,
            "instances_written": self.instances_written,
            "skipped": [{"file": f, "reason": r} for f, r in self.skipped],
            "dropped_shapes": [
                {"file": f, "label": lab, "reason": r} for f, lab, r in self.dropped_shapes
            ],
        }

    def summary(self) -> str:
        """One line for a terminal."""
        return (
            f"{self.images_written} images, {self.instances_written} instances; "
            f"{len(self.skipped)} files skipped, {len(self.dropped_shapes)} shapes dropped"
        )


def read_class_list(path: Path) -> tuple[str, ...]:
    """Read a class list file: one class name per line, in category-id order.

    Blank lines and lines starting with ``#`` are ignored (a ``#`` later in a line is part of
    the name). Surrounding whitespace is stripped. A first class named ``__background__`` or
    ``_background_`` (as LabelMe's own ``labels.txt`` has) is dropped: the background is
    always the implicit category id 0.

    Raises:
        ConfigError: if the file cannot be read, is not UTF-8, lists no class, lists a class
            twice or names the background anywhere but first.

    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except FileNotFoundError:
        raise ConfigError(f"class list {path} does not exist") from None
    except UnicodeDecodeError as e:
        raise ConfigError(
            f"class list {path} is not UTF-8 text ({e.reason} at byte {e.start})"
        ) from None
    except OSError as e:
        raise ConfigError(f"cannot read class list {path}: {e.strerror or e}") from None
    names: list[str] = []
    lines: list[int] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        name = raw.strip()
        if not name or name.startswith("#"):
            continue
        if name in BACKGROUND_NAMES:
            if names:
                raise ConfigError(
                    f"{path}:{lineno}: {name!r} may only be the first class (it is dropped: the"
                    " background is always category id 0)"
                )
            lines.append(lineno)
            names.append(name)
            continue
        if name in names:
            first = lines[names.index(name)]
            raise ConfigError(
                f"{path}:{lineno}: class {name!r} is listed twice (first on line {first})"
            )
        lines.append(lineno)
        names.append(name)
    if names and names[0] in BACKGROUND_NAMES:
        names.pop(0)
    if not names:
        raise ConfigError(f"class list {path} names no class (one class name per line)")
    return tuple(names)


def _check_classes(classes: Sequence[str]) -> tuple[str, ...]:
    if isinstance(classes, str):
        raise ConfigError(f"classes must be a list of names, not the string {classes!r}")
    names = tuple(classes)
    if not names:
        raise ConfigError("the class list is empty")
    seen: set[str] = set()
    for name in names:
        if not isinstance(name, str) or not name.strip() or name != name.strip():
            raise ConfigError(f"invalid class name {name!r}: a non-empty, unpadded string")
        if name in BACKGROUND_NAMES:
            raise ConfigError(f"class {name!r} is the implicit background (id 0); leave it out")
        if name in seen:
            raise ConfigError(f"class {name!r} is listed twice")
        seen.add(name)
    return names


def _find_json_files(src: Path, exclude: Path | None) -> list[Path]:
    """All ``*.json`` files under ``src`` (not following directory links), sorted by path."""
    found: list[tuple[str, Path]] = []
    for dirpath, dirnames, filenames in os.walk(src):
        here = Path(dirpath)
        if exclude is not None:
            dirnames[:] = [d for d in dirnames if (here / d).resolve() != exclude]
        for name in filenames:
            if name.lower().endswith(".json"):
                path = here / name
                found.append((path.relative_to(src).as_posix(), path))
    return [p for _, p in sorted(found)]


def _load_json(path: Path) -> dict[str, Any]:
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise Skip(f"cannot read file: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise Skip(f"not UTF-8 text ({e.reason} at byte {e.start})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise Skip(f"invalid JSON: {e.msg} at line {e.lineno} column {e.colno}") from None
    except RecursionError:
        raise Skip("invalid JSON: nested too deeply") from None
    if not isinstance(data, dict):
        raise Skip(f"not a LabelMe file: top level is a {type(data).__name__}, not an object")
    missing = [k for k in ("shapes", "imagePath", "imageHeight", "imageWidth") if k not in data]
    if missing:
        raise Skip(f"not a LabelMe file: missing key(s) {', '.join(map(repr, missing))}")
    if not isinstance(data["shapes"], list):
        raise Skip("'shapes' is not a list")
    for key in ("imageHeight", "imageWidth"):
        value = data[key]
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
            raise Skip(f"{key!r} is {value!r}, not a positive integer")
    return data


def _unique_name(rel: str, used: set[str]) -> str:
    """``sub/dir/x.json`` -> ``sub__dir__x``, made unique (case-insensitively) in ``used``."""
    base = "__".join(PurePosixPath(rel).with_suffix("").parts)
    name, n = base, 1
    while name.lower() in used:
        n += 1
        name = f"{base}-{n}"
    used.add(name.lower())
    return name


def _label_text(shape: Any) -> str:
    label = shape.get("label") if isinstance(shape, dict) else None
    return label if isinstance(label, str) else repr(label)


def _instances(
    shapes: list[Any],
    class_ids: dict[str, int],
    width: int,
    height: int,
    drop: list[tuple[str, str]],
) -> list[tuple[int, NDArray[np.bool_]]]:
    """``(category id, mask)`` per instance, in order of first shape; appends to ``drop``."""
    groups: dict[tuple[Any, ...], tuple[str, NDArray[np.bool_]]] = {}
    for index, shape in enumerate(shapes):
        label = _label_text(shape)
        if not isinstance(shape, dict):
            drop.append((label, f"shape #{index} is not an object"))
            continue
        if not isinstance(shape.get("label"), str):
            drop.append((label, f"shape #{index} has no string 'label'"))
            continue
        if label not in class_ids:
            drop.append((label, f"unknown label {label!r}"))
            continue
        gid = shape.get("group_id")
        if gid is not None and (isinstance(gid, bool) or not isinstance(gid, int | float | str)):
            drop.append((label, f"group_id {gid!r} is not a number or string"))
            continue
        try:
            mask = rasterise(shape, width, height)
        except Drop as e:
            drop.append((label, str(e)))
            continue
        key: tuple[Any, ...] = (label, "group", gid) if gid is not None else (label, "shape", index)
        if key in groups:
            groups[key][1][...] |= mask
        else:
            groups[key] = (label, mask)
    out: list[tuple[int, NDArray[np.bool_]]] = []
    for key, (label, mask) in groups.items():
        if not mask.any():
            what = f"group_id {key[2]!r}" if key[1] == "group" else f"shape #{key[2]}"
            drop.append((label, f"empty mask after rasterising ({what}: outside the image?)"))
            continue
        out.append((class_ids[label], mask))
    return out


def import_labelme(src: Path, classes: Sequence[str], out: Path) -> ImportReport:
    """Convert a folder of LabelMe JSON files into a dataset folder at ``out``.

    Files are found recursively and processed in sorted path order, so the same input gives
    the same dataset. Each converted image is written as ``out/images/<name>.png`` where
    ``<name>`` is the JSON file's path relative to ``src`` with ``__`` for the separators
    (made unique). Images without any usable instance are still written (as negatives).

    Args:
        src: The LabelMe folder.
        classes: The fixed class list; ``classes[k]`` gets category id ``k + 1``. Shapes with
            any other label are dropped (and reported).
        out: The dataset folder to create; it must not already hold a dataset.

    Returns:
        The report, also written to ``out/import_report.json``.

    Raises:
        ConfigError: if the class list is invalid, ``src`` is missing or has no ``.json``
            file, ``out`` already holds a dataset, or no file at all could be converted
            (the report with every reason is still written).

    """
    names = _check_classes(classes)
    src, out = Path(src), Path(out)
    if not src.is_dir():
        raise ConfigError(f"LabelMe folder {src} does not exist or is not a folder")
    if out.exists() and not out.is_dir():
        raise ConfigError(f"output {out} exists and is not a folder")
    if (out / coco.ANNOTATIONS).exists():
        raise ConfigError(
            f"{out} already holds a dataset ({coco.ANNOTATIONS}); refusing to overwrite it:"
            " choose a new output folder or remove the old dataset first"
        )
    out_resolved = out.resolve()
    if out_resolved == src.resolve():
        raise ConfigError(f"output folder {out} must not be the LabelMe folder itself")
    files = _find_json_files(src, out_resolved)
    if not files:
        raise ConfigError(f"LabelMe folder {src} contains no .json files (searched recursively)")

    class_ids = {name: k + 1 for k, name in enumerate(names)}
    images: list[dict[str, Any]] = []
    annotations: list[dict[str, Any]] = []
    skipped: list[tuple[str, str]] = []
    dropped: list[tuple[str, str, str]] = []
    versions: set[str] = set()
    used_names: set[str] = set()
    for path in files:
        rel = path.relative_to(src).as_posix()
        try:
            data = _load_json(path)
            image = load_image(data, path)
            h, w = data["imageHeight"], data["imageWidth"]
            if image.size != (w, h):
                raise Skip(
                    f"imageWidth x imageHeight {w}x{h} disagree with the image's "
                    f"{image.width}x{image.height}"
                )
        except Skip as e:
            skipped.append((rel, str(e)))
            continue
        if isinstance(data.get("version"), str):
            versions.add(data["version"])
        file_drops: list[tuple[str, str]] = []
        instances = _instances(data["shapes"], class_ids, w, h, file_drops)
        dropped.extend((rel, label, reason) for label, reason in file_drops)

        image_id = len(images) + 1
        file_name = f"{coco.IMAGES}/{_unique_name(rel, used_names)}.png"
        atomic_write_image(out / file_name, png_ready(image))
        images.append(
            {"id": image_id, "file_name": file_name, "width": w, "height": h, "labelme_file": rel}
        )
        for category_id, mask in instances:
            annotations.append(coco.annotation(len(annotations) + 1, image_id, category_id, mask))

    report = ImportReport(len(images), len(annotations), skipped, dropped)
    atomic_write_json(out / REPORT, report.to_json())
    if not images:
        first = "; ".join(f"{f}: {r}" for f, r in skipped[:3])
        raise ConfigError(
            f"no LabelMe file in {src} could be converted ({len(skipped)} skipped, e.g. {first});"
            f" every reason is in {out / REPORT}"
        )
    info = {
        "source": "labelme",
        "labelme_folder": str(src),
        "labelme_versions": sorted(versions),
        "files_found": len(files),
        "files_skipped": len(skipped),
        "shapes_dropped": len(dropped),
        "report": REPORT,
    }
    coco.write_dataset(out, names, images, annotations, info=info)
    return report
