"""Measure the full top-view mask areas M that :mod:`decograsp.objects.reference_areas` stores.

Each class is rendered alone at the table centre (yaw 0, arm swung out of view) by the
simulated overhead camera at the reference size, and its ground-truth mask counted.
``scripts/measure_mask_areas.py`` writes the stored file from it.
"""

from __future__ import annotations

import numpy as np

from decograsp.cameras.sim import SimCamera
from decograsp.objects.catalog import CATALOG
from decograsp.objects.reference_areas import REFERENCE_SIZE
from decograsp.sim.scene import SceneConfig
from decograsp.sim.world import HOME_Q, Placement, SimWorld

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
