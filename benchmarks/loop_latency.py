"""Latency of one control step of the vision loop, stage by stage.

On fresh scattered scenes of 10-13 objects (the arm at home), one control step is timed
in its parts: rendering the frame (simulation only - a real camera delivers it), Mask
R-CNN inference, pose extraction (PCA, calibration, mask ratio for every instance),
tracking, and the policy's forward pass. "Loop" is what the latency target counts:
perception + policy, without the render.

Two pose routes run side by side on every frame, interleaved:

- ``working-res`` (what :class:`~decograsp.perception.detect.SegmenterDetector` does): PCA
  on the masks at the network's working resolution, mapped to image pixels;
- ``full-res``: masks resized to the 600x600 frame first, then PCA (the route used for
  the COCO metrics).

Their table-frame centres and angles are compared instance by instance, so the speed-up's
cost in accuracy is measured too. The opt-in arm filter (``--arm-filter``: the arm's
silhouette rendered by its kinematic twin, then each mask's share on it) is timed on the
same detections as its own row, outside ``loop``; so are the frame the default loop reads
(colour and depth, with the D435 noise model) and the landing check of the choice with the
grasp's plan, on by default (:mod:`decograsp.loop.landing`). The camera-rate loop of
``--tracker template`` is timed on the same frames too: its per-frame stage is following
the target (the template matched around the prediction, fused by the motion filter:
:class:`~decograsp.perception.tracking.fused.FollowedTarget`), Mask R-CNN running beside it;
its control rate is one over that stage plus the policy.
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
from decograsp.cameras.depth_noise import D435
from decograsp.cameras.sim import SimCamera
from decograsp.geometry import wrap_half_turn
from decograsp.loop.landing import LandingPlanner
from decograsp.perception.arm_filter import ArmFilter
from decograsp.perception.arm_silhouette import ArmSilhouette
from decograsp.perception.checkpoint import load_segmenter
from decograsp.perception.choose import largest_mask_ratio, preferring
from decograsp.perception.detect import detections_from_masks
from decograsp.perception.tracking.fused import FollowedTarget
from decograsp.perception.tracking.gated import TargetTracker
from decograsp.policy.checkpoint import load_policy
from decograsp.policy.observation import build_observation
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim import layouts
from decograsp.sim.scene import SceneConfig
from decograsp.sim.world import SimWorld
from report import write_section

ROOT = Path(__file__).resolve().parents[1]


def _pose_gap(a: list, b: list) -> tuple[list[float], list[float]]:
    """Centre (mm) and angle (deg) differences of the same instances in two detection lists."""
    centre, angle = [], []
    for da, db in zip(a, b, strict=True):
        centre.append(1000 * float(np.hypot(da.pose.x - db.pose.x, da.pose.y - db.pose.y)))
        if not da.ambiguous:
            angle.append(float(np.degrees(abs(wrap_half_turn(da.pose.theta - db.pose.theta)))))
    return centre, angle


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
    full_route: dict[str, list[float]] = {"segment": [], "poses": [], "loop": []}
    arm_filter = ArmFilter(ArmSilhouette(camera.model))
    arm_ms: list[float] = []
    depth_camera = SimCamera(world, segmentation=False, depth=True, depth_noise=D435)
    planner = LandingPlanner(camera.model, robot.jaws)
    plan_ms: list[float] = []
    depth_render_ms: list[float] = []
    follow_ms: list[float] = []
    camera_rate: list[float] = []  # follow + policy
    centre_gap: list[float] = []
    angle_gap: list[float] = []
    for i in range(args.frames + 1):
        layouts.apply(world, layouts.scattered(world, np.random.default_rng([91, i])))
        t0 = time.perf_counter()
        frame = camera.read()
        t1 = time.perf_counter()
        instances = seg.predict(frame.rgb, full_masks=False)
        t2 = time.perf_counter()
        scale = instances[0].scale if instances else (1.0, 1.0)
        dets = detections_from_masks(
            ((d.class_name, d.score, d.mask) for d in instances), camera.model, scale
        )
        t3 = time.perf_counter()
        target = largest_mask_ratio(dets)
        pose = TargetTracker(target, 0.0).update(dets, 0.1) if target else None
        t4 = time.perf_counter()
        if pose is not None:
            policy.predict(build_observation(pose, robot.state().tcp))
        t5 = time.perf_counter()
        full = seg.predict(frame.rgb, full_masks=True)
        t6 = time.perf_counter()
        full_dets = detections_from_masks(
            ((d.class_name, d.score, d.mask) for d in full), camera.model
        )
        t7 = time.perf_counter()
        arm_filter(dets, robot.state())
        t8 = time.perf_counter()
        depth = depth_camera.read().depth  # the default loop's frame: colour and depth
        t9 = time.perf_counter()
        if target is not None:  # the choice's landing check, then the grasp's plan
            preferring(largest_mask_ratio, lambda d, z=depth: planner.is_free(d, z))(dets)
            planner.plan(target.pose, target, depth)
        t10 = time.perf_counter()
        if target is not None:  # the camera-rate loop's stage, on the next frame's time
            followed = FollowedTarget(target, frame.rgb, 0.0, camera.model)
            t11 = time.perf_counter()
            followed.track(frame.rgb, 0.033, robot.state().tcp)
            followed.predict(0.033)
            if i > 0:
                follow_ms.append(1000 * (time.perf_counter() - t11))
                camera_rate.append(follow_ms[-1] + 1000 * (t5 - t4))
        if i == 0:
            continue  # warm-up
        arm_ms.append(1000 * (t8 - t7))
        depth_render_ms.append(1000 * (t9 - t8))
        plan_ms.append(1000 * (t10 - t9))
        for k, v in zip(
            stages, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t5 - t1), strict=True
        ):
            stages[k].append(1000 * v)
        rest = (t5 - t3) * 1000  # tracking and policy are the same in both routes
        full_route["segment"].append(1000 * (t6 - t5))
        full_route["poses"].append(1000 * (t7 - t6))
        full_route["loop"].append(1000 * (t7 - t5) + rest)
        if len(dets) == len(full_dets):  # same network output; only the pose route differs
            c, a = _pose_gap(dets, full_dets)
            centre_gap += c
            angle_gap += a

    def cells(v: list[float]) -> str:
        return f"{statistics.median(v):.1f} | {np.percentile(v, 90):.1f}"

    rows = [
        f"| {k} | {cells(v)} | {cells(full_route[k]) if k in full_route else '- | -'} |"
        for k, v in stages.items()
    ]
    rows.append(f"| arm filter (opt-in, not in loop) | {cells(arm_ms)} | - | - |")
    rows.append(
        f"| render, colour + depth with D435 noise (the default frame) | {cells(depth_render_ms)}"
        " | - | - |"
    )
    rows.append(f"| landing choice + grasp plan (once per attempt) | {cells(plan_ms)} | - | - |")
    rows.append(
        f"| follow: template + filter (`--tracker template`) | {cells(follow_ms)} | - | - |"
    )
    rows.append(f"| camera-rate loop: follow + policy | {cells(camera_rate)} | - | - |")
    ratio = statistics.median(full_route["loop"]) / statistics.median(stages["loop"])
    write_section(
        "loop_latency",
        "\n".join(
            [
                "## Vision-loop latency per control step (`loop_latency`)",
                "",
                f"{args.frames} scattered scenes (10-13 objects, white table, 600x600 frames), "
                f"shipped models, torch with {args.threads} threads. `loop` = segment + poses + "
                "track + policy (the render stands in for the camera and is not counted). "
                "The two pose routes run on the same frames, interleaved.",
                "",
                "| stage | working-res masks: median ms | p90 ms | full-res masks: median ms "
                "| p90 ms |",
                "|---|---|---|---|---|",
                *rows,
                "",
                f"Loop, full-res over working-res: **{ratio:.2f}x**. Pose difference between "
                f"the routes over {len(centre_gap)} instances: centre median "
                f"{statistics.median(centre_gap):.2f} mm (p90 {np.percentile(centre_gap, 90):.2f}),"
                f" angle median {statistics.median(angle_gap):.2f} deg "
                f"(p90 {np.percentile(angle_gap, 90):.2f}, unambiguous instances).",
                "",
                f"Control rate: **{1000 / statistics.median(stages['loop']):.1f} Hz** with a "
                "Mask R-CNN pass in every step; the camera-rate loop's own compute would allow "
                f"{1000 / statistics.median(camera_rate):.0f} Hz, so the camera sets its rate "
                "(30 fps on a D435; here, the render).",
            ]
        ),
    )


if __name__ == "__main__":
    main()
