"""Object catalog: the household classes of the simulated world, built from primitives.

Each class is a rigid composition of MuJoCo primitives in its *resting pose* on the table,
expressed in the object frame:

- origin on the table top, below the centre of the object's top-view footprint
  (so the lowest point of the object is at z = 0);
- local x along the object's main (longest) top-view axis, which is what PCA on its mask
  recovers; local y across it, the direction the gripper closes on;
- sizes are MuJoCo half-sizes: box ``(hx, hy, hz)``, cylinder and capsule ``(radius,
  half_length)`` along the part's local z, ellipsoid ``(rx, ry, rz)``, sphere ``(r,)``.

Dimensions and masses follow the real objects (YCB object set where the paper used YCB;
typical retail items otherwise). The ``train`` set is the paper's 7 policy-training classes;
the ``world`` set is the 21 classes the policy never sees, used for perception and the
evaluation experiments (it contains the paper's test objects: corn, red pepper, toy mouse).

The classes are data, as model collections keep their models (mujoco_menagerie's MJCF
files): ``classes/train.toml`` and ``classes/world.toml`` beside this module, read by
:func:`load_classes`, which states the format.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from decograsp.errors import ConfigError
from decograsp.objects.parts import ALONG_X, ObjectClass, ObjectSet, Part, Shape, lying, rgb, turned
from decograsp.objects.reference_areas import full_mask_area

__all__ = [
    "CATALOG",
    "CATALOG_COLUMNS",
    "ObjectClass",
    "ObjectSet",
    "Part",
    "Shape",
    "catalog_rows",
    "class_names",
    "classes_in",
    "get_class",
]

CLASSES_DIR = Path(__file__).with_name("classes")


def load_classes(path: Path, object_set: ObjectSet) -> tuple[ObjectClass, ...]:
    """The classes of one catalog file (TOML), in its order.

    Each ``[[class]]`` has ``name``, ``mass`` (kg), ``rgb`` (0-255), ``source``, optionally
    ``symmetric``, and its primitives as ``[[class.part]]``: ``shape``, ``size`` (MuJoCo
    half-sizes, m), optionally ``pos`` (m), ``rgb`` and ``euler``: ``"along_x"``, ``{ lying
    = DEG }``, ``{ turned = DEG }`` or ``[x, y, z]`` radians (upright when absent).

    Raises:
        ConfigError: a file that is not TOML or a class that misses a field.
    """
    try:
        entries = tomllib.loads(path.read_text())["class"]
        return tuple(_class(e, object_set) for e in entries)
    except (tomllib.TOMLDecodeError, KeyError, TypeError, ValueError) as e:
        raise ConfigError(f"{path}: not a catalog file ({type(e).__name__}: {e})") from None


def _class(entry: Mapping[str, Any], object_set: ObjectSet) -> ObjectClass:
    return ObjectClass(
        name=entry["name"],
        set=object_set,
        parts=tuple(_part(p) for p in entry["part"]),
        mass=float(entry["mass"]),
        rgba=rgb(*entry["rgb"]),
        source=entry["source"],
        symmetric=bool(entry.get("symmetric", False)),
    )


def _part(entry: Mapping[str, Any]) -> Part:
    euler = entry.get("euler", (0.0, 0.0, 0.0))
    if euler == "along_x":
        euler = ALONG_X
    elif isinstance(euler, Mapping):
        ((how, deg),) = euler.items()
        euler = {"lying": lying, "turned": turned}[how](deg)
    colour = entry.get("rgb")
    return Part(
        shape=entry["shape"],
        size=tuple(float(v) for v in entry["size"]),
        pos=tuple(float(v) for v in entry.get("pos", (0.0, 0.0, 0.0))),  # type: ignore[arg-type]
        euler=tuple(float(v) for v in euler),  # type: ignore[arg-type]
        rgba=None if colour is None else rgb(*colour),
    )


_CLASSES: tuple[ObjectClass, ...] = load_classes(
    CLASSES_DIR / "train.toml", ObjectSet.train
) + load_classes(CLASSES_DIR / "world.toml", ObjectSet.world)

CATALOG: dict[str, ObjectClass] = {c.name: c for c in _CLASSES}


def get_class(name: str) -> ObjectClass:
    """Return the catalog class called ``name``.

    Raises:
        ConfigError: if there is no such class; the message lists the known ones.

    """
    try:
        return CATALOG[name]
    except KeyError:
        known = ", ".join(sorted(CATALOG))
        raise ConfigError(f"unknown object class {name!r}; known classes: {known}") from None


def classes_in(object_set: ObjectSet) -> tuple[ObjectClass, ...]:
    """All classes of one set, in catalog order."""
    if object_set not in tuple(ObjectSet):
        raise ConfigError(f"unknown object set {object_set!r}; use 'train' or 'world'")
    return tuple(c for c in _CLASSES if c.set == object_set)


def class_names(object_set: ObjectSet) -> tuple[str, ...]:
    """The names of one set's classes, in catalog order (the segmenter's label order)."""
    return tuple(c.name for c in classes_in(object_set))


CATALOG_COLUMNS = (
    "class",
    "set",
    "L x W x H (mm)",
    "mass (kg)",
    "M (px, 600x600)",
    "round/square",
    "modelled on",
)


def catalog_rows(object_set: ObjectSet | None = None) -> list[tuple[str, ...]]:
    """The catalog as text, one row of :data:`CATALOG_COLUMNS` per class (None: every set)."""
    rows = []
    for c in _CLASSES:
        if object_set is not None and c.set != object_set:
            continue
        hx, hy, top = c.bounds()
        size = f"{2000 * hx:.0f} x {2000 * hy:.0f} x {1000 * top:.0f}"
        mask = f"{full_mask_area(c.name):.0f}"
        rows.append(
            (c.name, c.set, size, f"{c.mass:.3f}", mask, "yes" if c.symmetric else "", c.source)
        )
    return rows
