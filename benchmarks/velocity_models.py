"""The paper's loop's motion model, chosen on dev: aimed grasps of a sliding mouse, per model.

The paper's loop sees its target about once a second (a detection pass, then a blocking
move), so its motion filter's acceleration noise decides whether a slow target's velocity
ever stands out of its uncertainty, and with it whether the aimed grasp leads the target.
Each model runs the same sliding-mouse scenes (``layouts.moving``, rng seeds from
``--first-seed``, none of the unit tests' 0-9) with true masks, the scripted controller and
a simulated clock of fixed latency, so the outcome depends on the tracker alone and is
deterministic: no timing is measured, and two cores may run it beside other work.

    python benchmarks/velocity_models.py --accels 0.005,0.02 --speeds 0.02,0.05
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

import decograsp.perception.tracking.gated as gated
from decograsp.cameras.sim import SimCamera
from decograsp.loop.clock import SimulatedClock
from decograsp.loop.config import LoopConfig
from decograsp.loop.system import GraspingSystem
from decograsp.perception.detect import OracleDetector
from decograsp.perception.tracking.kalman import FilterNoise
from decograsp.policy.scripted import ScriptedController
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim import layouts
from decograsp.sim.world import SimWorld
from decograsp.storage import atomic_write_json
from report import write_section

RAW = Path(__file__).resolve().parent / "results" / "velocity_models.json"
RULES = {True: "aimed", False: "the paper's rule"}


def grasped(world: SimWorld, seed: int, speed: float, latency: float, aim: bool) -> bool:
    """One aimed (or paper's-rule) grasp of the mouse sliding at ``speed``."""
    world.reset()
    layouts.apply(world, layouts.moving(world, np.random.default_rng(seed), speed=speed))
    camera = SimCamera(world)
    system = GraspingSystem(
        camera,
        OracleDetector(world.class_of, camera.model),
        ScriptedController(),
        SimUR5(world),
        clock=SimulatedClock(world.settle, latency),
        config=LoopConfig(aim=aim),
    )
    with camera:
        return system.grasp().success


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--accels", default="0.005,0.02", help="acceleration noises, m/s^2")
    parser.add_argument("--speeds", default="0.02,0.05", help="mouse speeds, m/s")
    parser.add_argument("--first-seed", type=int, default=100)
    parser.add_argument("--scenes", type=int, default=30)
    parser.add_argument("--latency", type=float, default=0.1, help="seconds a look costs")
    args = parser.parse_args()
    accels = [float(a) for a in args.accels.split(",")]
    speeds = [float(v) for v in args.speeds.split(",")]
    seeds = range(args.first_seed, args.first_seed + args.scenes)
    world = SimWorld()
    rows: list[dict[str, object]] = []
    shipped = gated.SPARSE_VIEWS
    # Each model under test becomes the tracker's default; the paper's rule (no aim) with
    # the shipped model is the floor the aimed grasp is measured against.
    runs = [(accel, True) for accel in accels] + [(shipped.noise.accel, False)]
    for speed in speeds:
        for accel, aim in runs:
            gated.SPARSE_VIEWS = replace(shipped, noise=FilterNoise(accel=accel))
            hits = [grasped(world, s, speed, args.latency, aim) for s in seeds]
            rows.append(
                {
                    "speed": speed,
                    "accel": accel,
                    "aim": aim,
                    "grasped": sum(hits),
                    "of": len(hits),
                    "per_scene": [int(h) for h in hits],
                }
            )
            rule = RULES[aim]
            print(f"{speed * 100:g} cm/s, accel {accel:g}, {rule}: {sum(hits)}/{len(hits)}")
    gated.SPARSE_VIEWS = shipped
    atomic_write_json(RAW, {"options": vars(args), "rows": rows})
    table = "\n".join(
        f"| {r['speed'] * 100:g} cm/s | {RULES[bool(r['aim'])]} | {r['accel']:g}"
        f"{' (shipped)' if r['accel'] == shipped.noise.accel else ''} | {r['grasped']}/{r['of']} |"
        for r in rows
    )
    write_section(
        "velocity_models",
        "## The paper's loop's motion model (`velocity_models`)\n\n"
        f"Grasps of a sliding mouse, scenes {seeds.start}-{seeds.stop - 1} of "
        f"`layouts.moving`, true masks, the scripted controller, {args.latency:g} s per look "
        "(simulated), per acceleration noise of the paper's loop's motion filter, and the "
        "paper's rule (the grasp straight down, no aim) with the shipped one. "
        f"Raw: `{RAW.relative_to(RAW.parents[2])}`.\n\n"
        "| mouse speed | grasp | acceleration noise, m/s^2 | grasped |\n|---|---|---|---|\n"
        f"{table}",
    )


if __name__ == "__main__":
    main()
