"""Latency of one control step of the vision loop, stage by stage.

On fresh scattered scenes of 10-13 objects (the arm at home), one control step is timed
in its parts, interleaved frame by frame: rendering the frame (simulation only - a real
camera delivers it), Mask R-CNN inference, pose extraction (mask upsampling, PCA,
calibration, mask ratio for every instance), tracking, and the policy's forward pass.
"Loop" is what the issue's target counts: perception + policy, without the render.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
import torch

import decograsp  # noqa: F401  (sets the GL backend before mujoco loads)
from decograsp.cameras.sim import SimCamera
from decograsp.perception.checkpoint import load_segmenter
from decograsp.perception.detect import detections_from_masks
from decograsp.perception.tracking import TargetTracker, largest_mask_ratio
from decograsp.policy.checkpoint import load_policy
from decograsp.policy.observation import build_observation
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim import layouts
from decograsp.sim.scene import SceneConfig
from decograsp.sim.world import SimWorld
from report import write_section

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    seg = load_segmenter(ROOT / "models" / "perception")
    policy = load_policy(ROOT / "models" / "policy")
    world = SimWorld(SceneConfig())
    robot = SimUR5(world)
    camera = SimCamera(world, segmentation=False)
    stages: dict[str, list[float]] = {
        k: [] for k in ("render", "segment", "poses", "track", "policy", "loop")
    }
    for i in range(args.frames + 1):
        layouts.apply(world, layouts.scattered(world, np.random.default_rng([91, i])))
        t0 = time.perf_counter()
        frame = camera.read()
        t1 = time.perf_counter()
        instances = seg.predict(frame.rgb)
        t2 = time.perf_counter()
        dets = detections_from_masks(
            ((d.class_name, d.score, d.mask) for d in instances), camera.model
        )
        t3 = time.perf_counter()
        target = largest_mask_ratio(dets)
        pose = TargetTracker(target, 0.0).update(dets, 0.1) if target else None
        t4 = time.perf_counter()
        if pose is not None:
            policy.predict(build_observation(pose, robot.state().tcp))
        t5 = time.perf_counter()
        if i == 0:
            continue  # warm-up
        for k, v in zip(
            stages, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t5 - t1), strict=True
        ):
            stages[k].append(1000 * v)
    rows = [
        f"| {k} | {statistics.median(v):.1f} | {np.percentile(v, 90):.1f} |"
        for k, v in stages.items()
    ]
    write_section(
        "loop_latency",
        "\n".join(
            [
                "## Vision-loop latency per control step (`loop_latency`)",
                "",
                f"{args.frames} scattered scenes (10-13 objects, white table, 600x600 frames), "
                f"shipped models, torch with {args.threads} threads. `loop` = segment + poses + "
                "track + "
                "policy (the render stands in for the camera and is not counted).",
                "",
                "| stage | median ms | p90 ms |",
                "|---|---|---|",
                *rows,
            ]
        ),
    )


if __name__ == "__main__":
    main()
