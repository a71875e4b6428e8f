"""Measure the full top-view mask areas M that :mod:`decograsp.objects.mask_area` stores.

Each class is rendered alone at the table centre (yaw 0, arm swung out of view) by the
simulated overhead camera at the reference size, and its ground-truth mask counted::

    python -m decograsp.perception.data.mask_areas
"""

from __future__ import annotations

import numpy as np

from decograsp.cameras.sim import SimCamera
from decograsp.objects.catalog import CATALOG
from decograsp.objects.mask_area import AREAS_FILE, REFERENCE_SIZE
from decograsp.sim.scene import SceneConfig
from decograsp.sim.world import HOME_Q, Placement, SimWorld
from decograsp.storage import atomic_write_json

# Shoulder pan turned by 1.2 rad: the arm leaves the camera's view for the measurement.
OUT_OF_VIEW_Q = HOME_Q + np.array([1.2, 0.0, 0.0, 0.0, 0.0, 0.0])


def measure_full_mask_areas(classes: tuple[str, ...] | None = None) -> dict[str, int]:
    """Render each class alone and count its mask pixels at the reference size."""
    names = tuple(CATALOG) if classes is None else classes
    world = SimWorld(SceneConfig(width=REFERENCE_SIZE[0], height=REFERENCE_SIZE[1], roster=names))
    areas = {}
    with SimCamera(world) as cam:
        for k, name in enumerate(world.object_names):
            world.reset(OUT_OF_VIEW_Q)
            world.place([Placement(name, 0.0, 0.0, 0.0)])
            world.settle(0.3)
            frame = cam.read()
            assert frame.instance_ids is not None
            areas[world.class_of(name)] = int((frame.instance_ids == k).sum())
    return areas


def main() -> None:
    """Measure every catalog class and write the areas file."""
    areas = measure_full_mask_areas()
    atomic_write_json(AREAS_FILE, {"pixels_at_600x600": areas, "camera": "overhead, 1.0 m"})
    print(f"wrote {AREAS_FILE} ({len(areas)} classes)")


if __name__ == "__main__":
    main()
