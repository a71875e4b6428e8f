"""Inference speed of the segmenter presets, side by side on the same frames.

Both presets run on the same rendered scenes, interleaved frame by frame so that machine
noise hits both alike; the ratio is the headline. Weights: the shipped lite model if
present (``--model``), otherwise an untrained network of the same architecture (timing
does not depend on the weights except through the number of detections, so the table
says which one was used). The paper preset is always untrained here: it is not shipped.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import statistics
from pathlib import Path

import numpy as np
import torch

from decograsp.cameras.sim import SimCamera
from decograsp.objects.catalog import ObjectSet, class_names
from decograsp.perception.checkpoint import load_segmenter
from decograsp.perception.segmenter import Segmenter, build_model
from decograsp.perception.segmenter_config import preset
from decograsp.sim import layouts
from decograsp.sim.scene import SceneConfig
from decograsp.sim.world import SimWorld
from report import write_section


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    root = Path(__file__).resolve().parents[1]
    parser.add_argument("--model", type=Path, default=root / "models" / "perception")
    parser.add_argument(
        "--candidate",
        type=Path,
        default=None,
        help="A second lite model folder to time against --model on the same frames.",
    )
    parser.add_argument("--frames", type=int, default=10)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    classes = class_names(ObjectSet.world)
    shipped = (args.model / "config.json").exists()
    lite = (
        load_segmenter(args.model)
        if shipped
        else Segmenter(preset("lite", classes), build_model(preset("lite", classes)))
    )
    paper = Segmenter(preset("paper", classes), build_model(preset("paper", classes)))
    # name -> (weights, segmenter); each frame runs them all, in an order that rotates
    runs: dict[str, tuple[str, Segmenter]] = {
        "lite": ("shipped model" if shipped else "untrained", lite),
        "paper": ("untrained", paper),
    }
    if args.candidate is not None:
        runs["lite candidate"] = (str(args.candidate), load_segmenter(args.candidate))
    world = SimWorld(SceneConfig(roster=classes))
    cam = SimCamera(world, segmentation=False)
    times: dict[str, list[float]] = {name: [] for name in runs}
    names = list(runs)
    for i in range(args.frames + 1):
        layouts.apply(world, layouts.scattered(world, np.random.default_rng([77, i])))
        rgb = cam.read().rgb
        for name in names[i % len(names) :] + names[: i % len(names)]:
            seg = runs[name][1]
            seg.predict(rgb)
            if i > 0:  # the first frame warms up allocators
                times[name].append(seg.last_infer_ms)
    cam.close()
    med = {k: statistics.median(v) for k, v in times.items()}
    rows = [
        f"| {name} | {weights} | {seg.config.image_size} | {med[name]:.0f} | "
        f"{np.percentile(times[name], 90):.0f} |"
        for name, (weights, seg) in runs.items()
    ]
    ratios = [f"**paper / lite time ratio: {med['paper'] / med['lite']:.1f}x.**"]
    if args.candidate is not None:
        ratios.append(
            f"**lite candidate / lite time ratio: {med['lite candidate'] / med['lite']:.3f}x.**"
        )
    body = "\n".join(
        [
            "## Segmenter inference (`perception_speed`)",
            "",
            f"Median over {args.frames} rendered 600x600 scenes (10-13 objects), "
            f"{args.threads} CPU threads, interleaved; includes resizing to the working",
            "resolution and pasting masks back at 600x600.",
            "",
            "| preset | weights | resolution | median ms/frame | p90 ms |",
            "|---|---|---|---|---|",
            *rows,
            "",
            *ratios,
        ]
    )
    write_section("perception_speed", body)
    print(body)


if __name__ == "__main__":
    main()
