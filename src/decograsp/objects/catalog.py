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
"""

from __future__ import annotations

from decograsp.errors import ConfigError
from decograsp.objects.parts import ObjectClass, ObjectSet, Part, Shape
from decograsp.objects.reference_areas import full_mask_area
from decograsp.objects.train_classes import TRAIN_CLASSES
from decograsp.objects.world_classes import WORLD_CLASSES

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

_CLASSES: tuple[ObjectClass, ...] = TRAIN_CLASSES + WORLD_CLASSES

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
