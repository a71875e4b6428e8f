"""The segmenter on one table at three frame sizes: the letterbox, plain and camera-matched.

Each dev-split scene (``scattered``, white table) is rendered at 600 x 600, 640 x 480 and
1280 x 720 by two kinds of camera at the same place:

- *same lens*: the 600 x 600 camera's vertical field of view (36 degrees), so wider frames
  see more table. Plainly letterboxed (the longer side fills the input), each object covers
  fewer of the network's input pixels (0.75x at 640 x 480, 0.56x at 1280 x 720); matched to
  the camera (:func:`~decograsp.perception.letterbox.matched_scale`, what the loop does),
  objects keep their trained size and the input grows instead;
- *same field*: a lens whose longer side spans what the 600 x 600 camera sees, plainly
  letterboxed, so objects keep the size they had in training.

For each, the ground-truth objects wholly in the frame (an object cut by the frame's edge is
not the same object at another size) found by the shipped model at mask IoU >= 0.9 and at
>= 0.5 with the right class (each object takes its best-overlapping detection).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import math
from pathlib import Path

import numpy as np
import torch

from decograsp.cameras.sim import SimCamera
from decograsp.perception.checkpoint import load_segmenter
from decograsp.perception.letterbox import matched_scale
from decograsp.sim import layouts
from decograsp.sim.scene import CAMERA_FOVY_DEG, SceneConfig
from decograsp.sim.world import SimWorld
from decograsp.splits import job_seed
from report import write_section

SIZES = ((600, 600), (640, 480), (1280, 720))


FRAMINGS = ("same lens, plain", "same lens, matched", "same field, plain")


def fovy_for(framing: str, w: int, h: int) -> float:
    """Vertical field of view (degrees) of the camera of ``framing`` at ``w`` x ``h``."""
    if framing.startswith("same lens"):
        return CAMERA_FOVY_DEG
    half = math.tan(math.radians(CAMERA_FOVY_DEG) / 2) * h / max(w, h)
    return math.degrees(2 * math.atan(half))


def found(seg, frame, world, scale: float | None) -> tuple[int, int, int]:
    """``(objects, found at IoU >= 0.9 with their class, at >= 0.5 with their class)``."""
    preds = seg.predict(frame.rgb, scale=scale)
    ids = frame.instance_ids
    n = high = low = 0
    for k in np.unique(ids[ids >= 0]):
        truth = ids == k
        edge = truth[0].any() or truth[-1].any() or truth[:, 0].any() or truth[:, -1].any()
        if edge:  # cut by the frame: not the same object at another frame size
            continue
        n += 1
        best = max(
            (((truth & p.mask).sum() / (truth | p.mask).sum(), p.class_name) for p in preds),
            default=(0.0, ""),
        )
        right = best[1] == world.class_of(frame.instance_names[k])
        high += right and best[0] >= 0.9
        low += right and best[0] >= 0.5
    return n, high, low


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    root = Path(__file__).resolve().parents[1]
    parser.add_argument("--model", type=Path, default=root / "models" / "perception")
    parser.add_argument("--scenes", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0, help="dev-split seed of the scenes")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args()
    torch.set_num_threads(1)
    seg = load_segmenter(args.model)
    world = SimWorld(SceneConfig(width=1280, height=720, roster=seg.config.classes))
    totals: dict[tuple[str, tuple[int, int]], list[int]] = {}
    for i in range(args.scenes):
        rng = np.random.default_rng(job_seed("dev", args.seed, i))
        layouts.apply(world, layouts.make_layout("scattered", world, rng))
        for framing in FRAMINGS:
            for w, h in SIZES:
                with SimCamera(world, w, h) as cam:
                    world.model.cam_fovy[cam.cam_id] = fovy_for(framing, w, h)
                    frame, model = cam.read(), cam.model
                    world.model.cam_fovy[cam.cam_id] = CAMERA_FOVY_DEG
                size = seg.config.image_size
                scale = matched_scale(model, size) if framing.endswith("matched") else None
                row = totals.setdefault((framing, (w, h)), [0, 0, 0])
                for j, v in enumerate(found(seg, frame, world, scale)):
                    row[j] += v
    lines = [
        "## The segmenter at three frame sizes (`frame_sizes`)",
        "",
        f"Shipped segmenter, {args.scenes} dev scenes (`scattered`, white, seed {args.seed});"
        " objects wholly in view found with their class:",
        "",
        "| camera, letterbox | frame | objects | IoU >= 0.9 | IoU >= 0.5 |",
        "|---|---|---|---|---|",
    ]
    for (framing, (w, h)), (n, high, low) in totals.items():
        share = f"{high} ({high / n:.0%}) | {low} ({low / n:.0%})"
        lines.append(f"| {framing} | {w} x {h} | {n} | {share} |")
    text = "\n".join(lines)
    print(text)
    if not args.no_write:
        write_section("frame_sizes", text)


if __name__ == "__main__":
    main()
