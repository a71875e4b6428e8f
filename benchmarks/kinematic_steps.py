"""Grasp-v0 with its approach stepped kinematically, against full physics, on the same episodes.

``GraspEnv(kinematic=True)`` puts the arm at each step's end through the IK at once, with
no physics stepped at the hover height; the grasp stays physical. This checks that the
shortcut changes nothing the policy sees or scores, and measures what it saves: the
shipped policy and the scripted controller each run the same dev episodes in both
environments, interleaved by controller; per episode the steps, the outcome and the
trigger's offset are compared, and the wall times give the ratio. Then one short
training run each way (``policy train``'s code, the same seed and settings, one after the
other): early episodes are long approaches, so training gains more than evaluation.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

from decograsp.policy.action import ControllerKind
from decograsp.policy.checkpoint import load_controller
from decograsp.policy.env import GraspEnv
from decograsp.policy.evaluate import evaluate
from decograsp.policy.train import PolicyTrainConfig, train_policy
from decograsp.storage import SHIPPED_POLICY
from report import write_section


def compare(physical: dict[str, Any], kinematic: dict[str, Any]) -> dict[str, float]:
    """How far the two evaluations' episodes agree."""
    pairs = list(zip(physical["episodes"], kinematic["episodes"], strict=True))
    offsets = [
        abs(a["trigger_offset_mm"] - b["trigger_offset_mm"])
        for a, b in pairs
        if a["trigger_offset_mm"] is not None and b["trigger_offset_mm"] is not None
    ]
    return {
        "same_steps": sum(a["steps"] == b["steps"] for a, b in pairs),
        "same_outcome": sum(a["success"] == b["success"] for a, b in pairs),
        "offset_diff_median": float(np.median(offsets)) if offsets else float("nan"),
        "offset_diff_p90": float(np.percentile(offsets, 90)) if offsets else float("nan"),
        "speedup": physical["wall_seconds"] / kinematic["wall_seconds"],
    }


def training(steps: int) -> list[str]:
    """One ``fast``-preset run each way, seed 0: wall time and the evaluations' success."""
    rows = []
    walls = {}
    with tempfile.TemporaryDirectory() as tmp:
        for kinematic in (False, True):
            cfg = PolicyTrainConfig(timesteps=steps, eval_every=4096, kinematic=kinematic)
            r = train_policy(cfg, Path(tmp) / str(kinematic), progress=False)
            walls[kinematic] = r.wall_seconds
            success = ", ".join(f"{e['success_rate']:.2f}" for e in r.evals)
            rows.append(
                f"| {'kinematic' if kinematic else 'physical'} | {r.timesteps} | {r.episodes} | "
                f"{r.wall_seconds:.0f} | {r.timesteps / r.wall_seconds:.0f} | {success} |"
            )
    return [
        f"Training, `fast` preset, seed 0, evaluations (30 dev episodes) every 4096 steps "
        f"included: physical / kinematic wall **{walls[False] / walls[True]:.2f}x**.",
        "",
        "| approach | steps | episodes | wall s | steps/s | evaluation success |",
        "|---|---|---|---|---|---|",
        *rows,
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0, help="dev-split episode seed")
    parser.add_argument("--train-steps", type=int, default=8192, help="per training run")
    args = parser.parse_args()
    torch.set_num_threads(1)  # as policy training runs
    rows = []
    for kind in (ControllerKind.policy, ControllerKind.scripted):
        controller = load_controller(kind, SHIPPED_POLICY)
        runs = {
            kinematic: evaluate(
                controller, args.episodes, args.seed, env=GraspEnv(kinematic=kinematic)
            )
            for kinematic in (False, True)
        }
        c = compare(runs[False], runs[True])
        n = args.episodes
        for kinematic, r in runs.items():
            rows.append(
                f"| {kind} | {'kinematic' if kinematic else 'physical'} | "
                f"{r['success_rate']:.3f} | {r['mean_steps']} | {r['trigger_offset_mm_median']} | "
                f"{r['trigger_offset_mm_p90']} | {r['wall_seconds']} |"
                + (
                    f" {c['same_steps']}/{n} | {c['same_outcome']}/{n} | "
                    f"{c['offset_diff_median']:.2f} / {c['offset_diff_p90']:.2f} | "
                    f"**{c['speedup']:.2f}x** |"
                    if kinematic
                    else " | | | |"
                )
            )
    body = "\n".join(
        [
            "## Kinematic approach steps in Grasp-v0 (`kinematic_steps`)",
            "",
            f"{args.episodes} dev episodes (seed {args.seed}), the same for every row; "
            "deterministic actions; 1 torch thread. Kinematic: each step at the hover height "
            "puts the arm at its end through the IK at once, no physics stepped; the grasp "
            "stays physical. Agreement: episodes with the same number of steps and the same "
            "outcome in both environments, and the difference of the trigger's offset.",
            "",
            "| controller | approach | success | mean steps | trigger offset median mm | "
            "p90 mm | wall s | same steps | same outcome | offset diff median / p90 mm | "
            "physical / kinematic wall |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
            *rows,
            "",
            *training(args.train_steps),
        ]
    )
    print(body)
    write_section("kinematic_steps", body)


if __name__ == "__main__":
    main()
