"""Reliability of the simulated grasp itself: every class, many yaws, aligned and beside.

The acceptance bar of the cell: from an aligned pose the grasp succeeds on >= 95% of
(class, yaw) trials, and never when the gripper is placed beside the object.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import math
import time

import numpy as np

from decograsp.experiments.grasp_trials import aligned_grasp
from decograsp.objects.catalog import CATALOG
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim.layouts import footprint_half_extents
from decograsp.sim.world import SimWorld
from report import write_section


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--yaws", type=int, default=10, help="random yaws per class")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    robot = SimUR5(SimWorld())
    rng = np.random.default_rng(args.seed)
    rows, total, beside_ok = [], [], 0
    t0 = time.perf_counter()
    for name, cls in CATALOG.items():
        widths, ok = [], 0
        for yaw in rng.uniform(-math.pi, math.pi, args.yaws):
            r = aligned_grasp(robot, name, float(yaw))
            good = r.success and r.object_name == name
            ok += good
            total.append(good)
            widths.append(r.finger_width * 1000)
        _, hy = footprint_half_extents(cls)
        yaw = float(rng.uniform(-math.pi, math.pi))
        d = hy + 0.075
        beside = aligned_grasp(robot, name, yaw, (-math.sin(yaw) * d, math.cos(yaw) * d))
        beside_ok += beside.success
        rows.append(
            f"| {name} | {cls.set} | {ok}/{args.yaws} | {np.median(widths):.1f} | "
            f"{'success (bad)' if beside.success else 'fail (good)'} |"
        )
        print(rows[-1], flush=True)
    wall = time.perf_counter() - t0
    rate = float(np.mean(total))
    body = "\n".join(
        [
            "## Grasp reliability of the cell (`grasp_reliability`)",
            "",
            f"Each class alone on the table at {args.yaws} random yaws (seed {args.seed}); the",
            "TCP hovers over the ground-truth pose, then the routine descends to the fixed grasp",
            "height, closes (40 N), lifts 0.18 m. Success = lifted and not fully closed.",
            "Then once per class with the gripper beside the object (minor-axis half width",
            "+ 75 mm), where the routine must fail.",
            "",
            f"**Aligned: {sum(total)}/{len(total)} = {rate:.1%} success. Beside: "
            f"{beside_ok}/{len(CATALOG)} successes.** Wall time {wall:.0f} s.",
            "",
            "| class | set | aligned successes | median closed width (mm) | beside |",
            "|---|---|---|---|---|",
            *rows,
        ]
    )
    write_section("grasp_reliability", body)


if __name__ == "__main__":
    main()
