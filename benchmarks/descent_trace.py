"""Frame by frame, the camera-rate loop's descent onto a moving target: estimate, truth, jaws.

A diagnostic, not a score. For chosen trials of the moving experiment (the scene plan of
``decograsp experiment moving --trials N --speeds ...``) the loop runs with
``--tracker template``; every frame of the tracked descent
(:func:`~decograsp.policy.action.track_down`) prints the TCP height, the mouse's true
position in the jaws' frame (mm along the closing axis, across it), the estimate's error
and velocity, and whether the mouse is still driven (a finger's touch stops its slide);
then where the mouse was when the jaws began and ended closing. The world runs on by the
measured compute, so a trial replayed is not the run it came from: run alone, and read
the mechanisms, not the outcomes.

    python benchmarks/descent_trace.py --split dev --seed 3 --trials-per-speed 10 \\
        --speeds 0.05,0.08 --controller scripted 11 16 17 8
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import math
from dataclasses import replace

from decograsp.experiments.settings import RunSettings
from decograsp.experiments.sim_cell import SimCell
from decograsp.experiments.specs import SPECS
from decograsp.geometry import wrap_half_turn
from decograsp.loop.config import LoopConfig, PerceptionKind
from decograsp.perception.tracking.base import TrackerKind
from decograsp.policy.action import ControllerKind
from decograsp.splits import Split
from decograsp.types import ObjectPose


def in_jaws(obj: ObjectPose, tcp: ObjectPose) -> tuple[float, float]:
    """The object's centre in the jaws' frame, mm: along the closing axis, across it."""
    dx, dy = obj.x - tcp.x, obj.y - tcp.y
    c, s = math.cos(tcp.theta), math.sin(tcp.theta)
    return round(1000 * (c * dx + s * dy), 1), round(1000 * (-s * dx + c * dy), 1)


def trace(cell: SimCell, trial: int, speed: float) -> None:
    """Run one trial and print its descent."""
    cell.start(trial, cell.backgrounds[0], speed)
    world, robot = cell.world, cell.robot
    name = world.driven_object
    system = cell.system(lambda: None)
    rows: list[str] = []
    where = system._where  # the descent's per-frame view of the target (loop.system)

    def traced(target):  # type: ignore[no-untyped-def]
        seen = where(target)
        truth, state = world.object_state(name).pose, robot.state()
        est = (
            "not seen"
            if seen is None
            else (
                f"est-truth {1000 * (seen[0].x - truth.x):.0f},{1000 * (seen[0].y - truth.y):.0f}"
                f" mm v {100 * seen[1][0]:.1f},{100 * seen[1][1]:.1f} cm/s"
            )
        )
        rows.append(
            f"  t {world.time:5.2f} z {state.z:.3f} truth in jaws {in_jaws(truth, state.tcp)} "
            f"{est} driven {world.driven_object is not None}"
        )
        return seen

    close = robot.close_gripper

    def traced_close() -> None:
        for when in ("close from", "closed at"):
            truth, state = world.object_state(name).pose, robot.state()
            yaw = math.degrees(wrap_half_turn(truth.theta - state.tcp.theta))
            rows.append(
                f"  {when} t {world.time:5.2f}: truth in jaws {in_jaws(truth, state.tcp)}, "
                f"yaw off {yaw:.0f} deg, width {world.gripper_width():.3f} m"
            )
            if when == "close from":
                close()

    system._where = traced  # type: ignore[method-assign]
    robot.close_gripper = traced_close  # type: ignore[method-assign]
    attempt = system.grasp()
    print(f"trial {trial}, {100 * speed:.0f} cm/s: {attempt.outcome} after {attempt.steps} steps")
    print("\n".join(rows))
    cell.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("trials", type=int, nargs="+", help="trial indices of the run's plan")
    parser.add_argument("--split", type=Split, default=Split.dev)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--trials-per-speed", type=int, default=10)
    parser.add_argument("--speeds", default="0.05,0.08", help="m/s, as the run's --speeds")
    parser.add_argument("--controller", type=ControllerKind, default=ControllerKind.policy)
    parser.add_argument("--perception", type=PerceptionKind, default=PerceptionKind.maskrcnn)
    args = parser.parse_args()
    speeds = tuple(float(v) for v in args.speeds.split(","))
    spec = replace(SPECS["moving"], speeds=speeds)
    settings = RunSettings(
        trials=args.trials_per_speed,
        seed=args.seed,
        split=args.split,
        loop=LoopConfig(
            perception=args.perception, controller=args.controller, tracker=TrackerKind.template
        ),
    )
    cell = SimCell(spec, settings)
    for trial in args.trials:
        trace(cell, trial, speeds[trial // args.trials_per_speed])


if __name__ == "__main__":
    main()
