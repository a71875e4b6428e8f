"""The paper's data-efficiency claim, measured: PPO from pixels vs PPO from poses.

Both agents train on ``Grasp-v0`` with the ``fast`` preset and the same step budget
(see :mod:`decograsp.experiments.end_to_end`); success on fixed evaluation episodes is
recorded against training episodes. The table gives the episodes each needed to first
reach 80 % success and their ratio; where the pixel agent never gets there, the ratio is
a lower bound (its budget in episodes over ours).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse

import torch

import decograsp  # noqa: F401  (sets the GL backend before mujoco loads)
from decograsp.experiments.end_to_end import compare
from report import finish_success_figure, write_section


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--timesteps", type=int, default=16_384)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-every", type=int, default=4096)
    parser.add_argument("--eval-episodes", type=int, default=20)
    args = parser.parse_args()
    torch.set_num_threads(2)
    result = compare(args.timesteps, args.seed, args.eval_every, args.eval_episodes)
    curves, reached = result["curves"], result["episodes_to_level"]
    rows = []
    for obs in ("poses", "pixels"):
        c = curves[obs]
        rows.append(
            f"| {obs} | {reached[obs] if reached[obs] is not None else 'not reached'} | "
            f"{c[-1]['success_rate'] if c else '-'} | {c[-1]['episodes'] if c else '-'} | "
            f"{c[-1]['wall_seconds'] if c else '-'} |"
        )
    if result["ratio"] is not None:
        ratio = f"{result['ratio']:.1f}x"
    elif reached["poses"] and curves["pixels"]:
        ratio = f"> {curves['pixels'][-1]['episodes'] / reached['poses']:.1f}x (lower bound)"
    else:
        ratio = "undefined"
    _plot(curves)
    write_section(
        "end_to_end",
        "\n".join(
            [
                "## End-to-end baseline: PPO from pixels vs from poses (`end_to_end`)",
                "",
                f"Same env, `fast` PPO settings and budget ({args.timesteps} steps, seed "
                f"{args.seed}); pixels: SB3 NatureCNN on the 64x64 overhead image; poses: the "
                f"paper's MLP. Evaluation every {args.eval_every} steps on {args.eval_episodes} "
                "fixed episodes.",
                "",
                "| observation | episodes to 80 % | final success | training episodes | wall s |",
                "|---|---|---|---|---|",
                *rows,
                "",
                f"Episodes to 80 %, pixels over poses: **{ratio}**.",
                "",
                "![success against training episodes](docs/images/end_to_end.png)",
            ]
        ),
    )


def _plot(curves: dict[str, list[dict]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    for obs, c in curves.items():
        ax.plot([e["episodes"] for e in c], [e["success_rate"] for e in c], "o-", label=obs)
    finish_success_figure(fig, [ax], ["training episodes"], "end_to_end.png")


if __name__ == "__main__":
    main()
