"""PPO presets side by side: ``fast`` and ``paper`` over several seeds on the same budget.

Each run trains through :func:`decograsp.policy.train.train_policy` with periodic
deterministic evaluations; the table reports, per preset, the median over seeds of the
episodes and wall time needed to first reach 90% and 95% evaluation success, the final
success, and environment steps per second. Runs alternate between presets so that
machine noise hits both alike. The success-vs-episodes curves go to
``docs/images/policy_training.png``.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import statistics
import tempfile
from pathlib import Path

import torch

from decograsp.policy.train import PolicyTrainConfig, first_reaching, train_policy
from report import finish_success_figure, write_section


def _fmt(values: list[float | None], unit: str = "") -> str:
    got = [v for v in values if v is not None]
    if not got:
        return "not reached"
    med = statistics.median(got)
    return f"{med:.0f}{unit} ({len(got)}/{len(values)} seeds)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--timesteps", type=int, default=16_384)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--eval-every", type=int, default=4096)
    parser.add_argument("--eval-episodes", type=int, default=20)
    parser.add_argument("--presets", default="fast,paper", help="comma-separated")
    parser.add_argument(
        "--kinematic-steps", action="store_true", help="the approach without physics"
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    presets = args.presets.split(",")
    results: dict[str, list] = {p: [] for p in presets}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seeds):
            for preset in presets if seed % 2 == 0 else presets[::-1]:
                cfg = PolicyTrainConfig(
                    preset=preset,
                    timesteps=args.timesteps,
                    seed=seed,
                    eval_every=args.eval_every,
                    eval_episodes=args.eval_episodes,
                    kinematic=args.kinematic_steps,
                )
                r = train_policy(cfg, Path(tmp) / f"{preset}_{seed}", progress=False)
                results[preset].append(r)
                print(preset, seed, r.evals[-1] if r.evals else None, flush=True)
    rows = []
    for preset, runs in results.items():
        rows.append(
            f"| {preset} | "
            f"{_fmt([first_reaching(r.evals, 0.9, 'episodes') for r in runs])} | "
            f"{_fmt([first_reaching(r.evals, 0.95, 'episodes') for r in runs])} | "
            f"{_fmt([first_reaching(r.evals, 0.95, 'wall_seconds') for r in runs], ' s')} | "
            f"{statistics.median(r.evals[-1]['success_rate'] for r in runs):.2f} | "
            f"{statistics.median(r.timesteps / r.wall_seconds for r in runs):.0f} |"
        )
    _plot(results)
    body = "\n".join(
        [
            f"## Policy training, {' vs '.join(f'`{p}`' for p in presets)} (`policy_training`)",
            "",
            f"{args.seeds} seeds per preset, {args.timesteps} environment steps each, "
            f"evaluation every {args.eval_every} steps on {args.eval_episodes} fixed episodes "
            "(deterministic actions, training classes). Wall times include the evaluations. "
            + (
                "Approach steps kinematic (`--kinematic-steps`)."
                if args.kinematic_steps
                else "Full physics throughout."
            ),
            "",
            "| preset | episodes to 90% | episodes to 95% | wall time to 95% | final success | "
            "env steps/s (incl. updates) |",
            "|---|---|---|---|---|---|",
            *rows,
            "",
            "![success against training episodes](docs/images/policy_training.png)",
        ]
    )
    write_section("policy_training", body)


def _plot(results: dict[str, list]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for preset, colour in zip(results, ("C0", "C3"), strict=False):
        for k, r in enumerate(results[preset]):
            kw = {"color": colour, "alpha": 0.8, "label": preset if k == 0 else None}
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
