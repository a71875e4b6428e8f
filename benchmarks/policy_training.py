"""PPO training runs side by side: presets and rewards over several seeds, the same budget.

Each run trains through :func:`decograsp.policy.train.train_policy` with periodic
deterministic evaluations on the dev split (they choose the run's best checkpoint); with
``--test-episodes N`` the chosen checkpoint of every run is then scored on N episodes of
the test split, which chose nothing. The table reports, per variant (``preset:reward``),
the seeds whose dev evaluation reached 90% and 95% and the median and worst wall time to
95%, the test success of the chosen checkpoints, where the trigger left the jaws, and
environment steps per second; a second table gives every seed. Runs alternate between
variants so that machine noise hits them alike. The success-vs-episodes curves go to
``docs/images/policy_training.png``.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import statistics
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch

from decograsp.policy.checkpoint import load_policy
from decograsp.policy.curves import first_reaching
from decograsp.policy.env import GraspEnv
from decograsp.policy.evaluate import evaluate
from decograsp.policy.train import BEST, PolicyTrainConfig, PolicyTrainResult, train_policy
from decograsp.storage import atomic_write_json
from report import commit, finish_success_figure, machine, write_section

ROOT = Path(__file__).resolve().parents[1]
RAW = ROOT / "benchmarks" / "results" / "policy_training.json"


@dataclass
class Run:
    """One seed of one variant: its training and the test score of its chosen weights."""

    variant: str
    seed: int
    result: PolicyTrainResult
    chosen: dict[str, Any]  # the evaluation that chose the best checkpoint
    test: dict[str, Any] | None


def _write_raw(args: argparse.Namespace, results: dict[str, list[Run]]) -> None:
    """Every run as measured: its options, evaluations, chosen checkpoint and test score."""
    raw = {
        "options": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
        "commit": commit(),
        "machine": machine(),
        "runs": [
            {
                "variant": r.variant,
                "seed": r.seed,
                "training": asdict(r.result),
                "chosen": r.chosen,
                "test": r.test,
            }
            for runs in results.values()
            for r in runs
        ],
    }
    atomic_write_json(args.json, raw)


def _median_worst(values: list[float | None], unit: str) -> str:
    got = [v for v in values if v is not None]
    if not got:
        return "not reached"
    worst = "not reached" if len(got) < len(values) else f"{max(got):.0f}{unit}"
    return f"{statistics.median(got):.0f}{unit} / {worst}"


def _reached(runs: list[Run], level: float) -> str:
    got = sum(first_reaching(r.result.evals, level, "episodes") is not None for r in runs)
    return f"{got}/{len(runs)}"


def _test_cell(runs: list[Run]) -> str:
    tests = [r.test for r in runs if r.test is not None]
    if not tests:
        return "-"
    n = tests[0]["n_episodes"]
    good = sum(t["success_rate"] >= 0.95 for t in tests)
    worst = min(t["success_rate"] for t in tests)
    return f"{good}/{len(tests)} >= 95% (worst {worst:.2f}, {n} episodes each)"


def _offsets(runs: list[Run]) -> str:
    tests = [r.test for r in runs if r.test is not None and r.test["n_triggered"]]
    if not tests:
        return "-"
    med = statistics.median(t["trigger_offset_mm_median"] for t in tests)
    p90 = statistics.median(t["trigger_offset_mm_p90"] for t in tests)
    eff = statistics.median(t["path_efficiency"] for t in tests)
    return f"{med:.1f} / {p90:.1f} mm | {eff:.3f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--timesteps", type=int, default=16_384)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--first-seed", type=int, default=0, help="seeds first .. first + N - 1")
    parser.add_argument("--eval-every", type=int, default=4096)
    parser.add_argument("--eval-episodes", type=int, default=20)
    parser.add_argument(
        "--runs", default="fast:centred,paper:paper", help="comma-separated preset:reward"
    )
    parser.add_argument(
        "--test-episodes",
        type=int,
        default=0,
        help="score each chosen checkpoint on the test split",
    )
    parser.add_argument(
        "--kinematic-steps", action="store_true", help="the approach without physics"
    )
    parser.add_argument(
        "--json",
        type=Path,
        default=RAW,
        help=f"the raw results, every run's evaluations (default: {RAW.relative_to(ROOT)})",
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    variants = args.runs.split(",")
    results: dict[str, list[Run]] = {v: [] for v in variants}
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    with tempfile.TemporaryDirectory() as tmp:
        for k, seed in enumerate(seeds):
            for variant in variants if k % 2 == 0 else variants[::-1]:
                preset, reward = variant.split(":")
                cfg = PolicyTrainConfig(
                    preset=preset,
                    reward=reward,
                    timesteps=args.timesteps,
                    seed=seed,
                    eval_every=args.eval_every,
                    eval_episodes=args.eval_episodes,
                    kinematic=args.kinematic_steps,
                )
                folder = Path(tmp) / f"{preset}_{reward}_{seed}"
                r = train_policy(cfg, folder, progress=False)
                chosen = load_policy(folder / BEST)
                test = None
                if args.test_episodes:
                    test = evaluate(
                        chosen,
                        args.test_episodes,
                        0,
                        env=GraspEnv(kinematic=args.kinematic_steps),
                        progress=False,
                        split="test",
                    )
                run = Run(variant, seed, r, chosen.config["evaluation"], test)
                results[variant].append(run)
                print(variant, seed, run.chosen, test and test["success_rate"], flush=True)
    rows, per_seed = [], []
    for variant, runs in results.items():
        walls = [first_reaching(r.result.evals, 0.95, "wall_seconds") for r in runs]
        rows.append(
            f"| {variant} | {_reached(runs, 0.9)} | {_reached(runs, 0.95)} | "
            f"{_median_worst(walls, ' s')} | "
            f"{_test_cell(runs)} | {_offsets(runs)} | "
            f"{statistics.median(r.result.timesteps / r.result.wall_seconds for r in runs):.0f} |"
        )
        for r in runs:
            t = r.test
            per_seed.append(
                f"| {variant} | {r.seed} | "
                f"{first_reaching(r.result.evals, 0.95, 'wall_seconds') or 'not reached'} | "
                f"{r.chosen['success_rate']:.2f} at {r.chosen['timesteps']} steps, "
                f"{r.chosen['wall_seconds']:.0f} s | "
                + (
                    f"{t['success_rate']:.2f} | {t['trigger_offset_mm_median']} / "
                    f"{t['trigger_offset_mm_p90']} mm | {t['trigger_yaw_err_deg_median']} deg | "
                    f"{t['path_efficiency']:.3f} |"
                    if t
                    else "- | - | - | - |"
                )
            )
    _plot(results)
    _write_raw(args, results)
    body = "\n".join(
        [
            f"## Policy training, {' vs '.join(f'`{v}`' for v in variants)} (`policy_training`)",
            "",
            f"Seeds {seeds[0]}-{seeds[-1]} per variant (`preset:reward`), {args.timesteps} "
            f"environment steps each, evaluation every {args.eval_every} steps on "
            f"{args.eval_episodes} fixed dev episodes (deterministic actions, training "
            "classes), which choose each run's checkpoint"
            + (
                f"; the chosen checkpoints are then scored on {args.test_episodes} test-split "
                "episodes"
                if args.test_episodes
                else ""
            )
            + ". Wall times include the evaluations. "
            + (
                "Approach steps kinematic (`--kinematic-steps`)."
                if args.kinematic_steps
                else "Full physics throughout."
            ),
            "",
            "| variant | dev 90% | dev 95% | wall to 95%, median / worst | test success of the "
            "chosen | trigger offset median / p90 (median of seeds) | path efficiency | "
            "env steps/s (incl. updates) |",
            "|---|---|---|---|---|---|---|---|",
            *rows,
            "",
            "| variant | seed | wall to 95% (s) | chosen checkpoint (dev) | test success | "
            "trigger offset median / p90 | yaw error median | path efficiency |",
            "|---|---|---|---|---|---|---|---|",
            *per_seed,
            "",
            "![success against training episodes](docs/images/policy_training.png)",
            "",
            f"Raw results, every run's evaluations: `{args.json.resolve().relative_to(ROOT)}`.",
        ]
    )
    write_section("policy_training", body)


def _plot(results: dict[str, list[Run]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for variant, colour in zip(results, ("C0", "C3", "C2", "C1"), strict=False):
        for k, run in enumerate(results[variant]):
            r = run.result
            kw = {"color": colour, "alpha": 0.8, "label": variant if k == 0 else None}
            axes[0].plot(
                [e["episodes"] for e in r.evals], [e["success_rate"] for e in r.evals], **kw
            )
            axes[1].plot(
                [e["wall_seconds"] / 60 for e in r.evals],
                [e["success_rate"] for e in r.evals],
                **kw,
            )
    finish_success_figure(
        fig, axes, ["training episodes", "wall time (min, 1 CPU thread)"], "policy_training.png"
    )


if __name__ == "__main__":
    main()
