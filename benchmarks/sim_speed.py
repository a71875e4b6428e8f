"""Speed of the simulated cell: physics overhead, rendering, IK.

Physics: our guarded ``SimWorld.step`` against a bare ``mujoco.mj_step`` loop on the same
model and state, interleaved in rounds so that machine noise hits both alike; the ratio
is the cost of the divergence guard and the moving-object drive.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported (no display here)

import copy
import math
import statistics
import time

import mujoco
import numpy as np

from decograsp.cameras.sim import SimCamera
from decograsp.robots.base import GRASP_Z
from decograsp.robots.safety import CartesianTarget
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim import layouts
from decograsp.sim.ik import down_quat
from decograsp.sim.scene import SceneConfig
from decograsp.sim.world import HOME_Q, SimWorld
from report import write_section

STEPS = 2000
ROUNDS = 5


def physics(world: SimWorld, layout: layouts.Layout) -> tuple[float, float]:
    """Median steps/s of (SimWorld.step, bare mj_step) over interleaved rounds.

    Both start from the same settled state (a copy of the MjData); the order alternates
    between rounds so that neither always runs on a warmer cache.
    """
    ours, bare = [], []
    for k in range(ROUNDS):
        layouts.apply(world, layout)
        snapshot = copy.copy(world.data)

        def run_ours() -> float:
            t = time.perf_counter()
            world.step(STEPS)
            return STEPS / (time.perf_counter() - t)

        def run_bare(m: mujoco.MjModel = world.model, d: mujoco.MjData = snapshot) -> float:
            t = time.perf_counter()
            for _ in range(STEPS):
                mujoco.mj_step(m, d)
            return STEPS / (time.perf_counter() - t)

        if k % 2:
            bare.append(run_bare())
            ours.append(run_ours())
        else:
            ours.append(run_ours())
            bare.append(run_bare())
    return statistics.median(ours), statistics.median(bare)


def render_ms(world: SimWorld, size: int, segmentation: bool) -> float:
    cam = SimCamera(world, width=size, height=size, segmentation=segmentation)
    cam.read()  # the first frame builds the GL context
    times = []
    for _ in range(20):
        t = time.perf_counter()
        cam.read()
        times.append(time.perf_counter() - t)
    cam.close()
    return 1000 * statistics.median(times)


def ik_ms(world: SimWorld) -> tuple[float, float]:
    robot = SimUR5(world)
    rng = np.random.default_rng(0)
    times, iters = [], []
    for _ in range(200):
        target = CartesianTarget(
            *rng.uniform(-0.28, 0.28, 2),
            rng.uniform(GRASP_Z, 0.3),
            rng.uniform(-math.pi / 2, math.pi / 2),
        )
        pos = np.array([target.x, target.y, target.z])
        t = time.perf_counter()
        res = robot.ik.solve(pos, down_quat(target.yaw), HOME_Q)
        times.append(time.perf_counter() - t)
        iters.append(res.iterations)
    return 1000 * statistics.median(times), statistics.median(iters)


def main() -> None:
    world = SimWorld(SceneConfig())
    rng = np.random.default_rng(0)
    cases = {
        "single object (policy training)": layouts.single(world, rng, class_name="corn"),
        "scattered, 12 objects": layouts.scattered(world, rng, n_objects=12),
        "dense cluster, 8 objects": layouts.cluster(world, rng, n_objects=8),
    }
    rows = []
    for label, layout in cases.items():
        ours, bare = physics(world, layout)
        rows.append(
            f"| {label} | {ours:,.0f} | {bare:,.0f} | {bare / ours:.3f} | "
            f"{ours * world.model.opt.timestep:.1f}x |"
        )
        print(rows[-1])
    renders = []
    for size in (600, 320):
        for seg in (False, True):
            ms = render_ms(world, size, seg)
            renders.append(
                f"| {size}x{size} | {'RGB + instance ids' if seg else 'RGB'} | {ms:.1f} |"
            )
            print(renders[-1])
    ik, iters = ik_ms(world)
    body = "\n".join(
        [
            "## Simulated cell (`sim_speed`)",
            "",
            "Physics steps per second (2 ms steps) through `SimWorld.step` (divergence guard,",
            "drive, observers) against a bare `mj_step` loop on the same model and state,",
            f"median of {ROUNDS} interleaved rounds of {STEPS} steps.",
            "",
            "| scene | SimWorld.step steps/s | bare mj_step steps/s | overhead ratio | "
            "faster than real time |",
            "|---|---|---|---|---|",
            *rows,
            "",
            "Overhead camera render, median of 20 frames (MuJoCo on EGL; CPU llvmpipe here):",
            "",
            "| size | output | ms/frame |",
            "|---|---|---|",
            *renders,
            "",
            f"IK (damped least squares, full 6-D pose, from the home pose): median {ik:.2f} ms "
            f"and {iters:.0f} iterations over 200 random workspace targets.",
        ]
    )
    write_section("sim_speed", body)


if __name__ == "__main__":
    main()
