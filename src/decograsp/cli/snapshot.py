"""`scene`'s picture: the overhead render of a simulated scene beside its ground-truth labels."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from decograsp.cameras.sim import SimCamera
from decograsp.perception.overlay import draw_instances
from decograsp.sim import layouts
from decograsp.sim.paths import PathKind
from decograsp.sim.scene import SceneConfig
from decograsp.sim.world import SimWorld
from decograsp.storage import atomic_write_image


def lay_out(
    background: str,
    width: int,
    height: int,
    kind: layouts.LayoutKind,
    seed: int,
    n_objects: int | None,
    speed: float,
    path: PathKind,
) -> tuple[SimWorld, layouts.Layout]:
    """A world of that table and image size, with a layout of ``kind`` from ``seed`` set."""
    world = SimWorld(SceneConfig(background=background, width=width, height=height))
    options = layouts.layout_options(kind, n_objects, speed, path)
    layout = layouts.make_layout(kind, world, np.random.default_rng(seed), **options)
    layouts.apply(world, layout)
    return world, layout


def ground_truth_panel(world: SimWorld, camera: SimCamera | None = None) -> Image.Image:
    """Render ``world`` and return ``[RGB | RGB with instance masks and class labels]``."""
    cam = camera or SimCamera(world)
    frame = cam.read()
    assert frame.instance_ids is not None
    ids = [k for k in np.unique(frame.instance_ids) if k >= 0]
    masks = [frame.instance_ids == k for k in ids]
    labels = [world.class_of(frame.instance_names[k]) for k in ids]
    overlay = draw_instances(frame.rgb, masks, labels)
    h, w = frame.rgb.shape[:2]
    panel = Image.new("RGB", (2 * w, h))
    panel.paste(Image.fromarray(frame.rgb), (0, 0))
    panel.paste(overlay, (w, 0))
    if camera is None:
        cam.close()
    return panel


def render_scene_png(world: SimWorld, out: str | Path) -> int:
    """Write the ground-truth panel of ``world`` to ``out``; return the objects on the table."""
    atomic_write_image(out, ground_truth_panel(world))
    return len(world.objects_on_table())
