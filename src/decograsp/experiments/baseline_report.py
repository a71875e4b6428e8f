"""The end-to-end baseline's part of the report: every seed pair, stated as measured.

A pair is one ``experiments end-to-end`` result (PPO from poses and PPO from pixels, the
same seed). Where the pixel agent never reaches the level, the result says only that it
did not within its budget (N x the pose agent's episodes): the budget bounds the ratio,
it does not measure it. The plot shows each pair's success against training episodes
and the pixel agent's trigger rate (the share of evaluation episodes in which it fired
the grasp at all), where a collapse to never firing shows.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from decograsp.experiments.breakdown import pct, save_figure
from decograsp.inputs import read_json

END_TO_END = "end_to_end.json"  # one pair's result, in the folder it ran in
PAIRS = "end_to_end"  # FOLDER/end_to_end/seed-K/end_to_end.json: the report's pairs
DAMAGED = "rerun the command that wrote it (it resumes), or move it out of the folder"


def load_baselines(folder: Path) -> list[dict[str, Any]]:
    """Every pair's result in ``folder``: its own, then one per ``end_to_end/seed-*``."""
    paths = [folder / END_TO_END, *sorted((folder / PAIRS).glob(f"seed-*/{END_TO_END}"))]
    return [read_json(p, "end-to-end result", DAMAGED) for p in paths if p.is_file()]


def verdict(result: dict[str, Any]) -> str:
    """Episodes to the level, pixels over poses, as far as the run shows it."""
    level = f"{100 * result['config']['level']:.0f} %"
    if result["ratio"] is not None:
        return f"{result['ratio']:.1f}x"
    reached = result["episodes_to_level"]["poses"]
    if reached is None:
        return f"undefined: the pose agent did not reach {level}"
    budget = result.get("pixel_episode_budget")
    trained = result["curves"]["pixels"][-1]["episodes"] if result["curves"]["pixels"] else 0
    times = (budget or trained) / reached
    return (
        f"the pixel agent did not reach {level} within {round(times, 1):g}x the pose agent's "
        f"episodes ({trained} episodes; the pose agent {reached})"
    )


def _pixel_agent(results: list[dict[str, Any]]) -> str:
    """The pixel agents' settings (the first pair's) and budgets, in words."""
    cfg = results[0]["config"]
    network = "a small CNN" if cfg.get("pixel_network") == "small" else "SB3's NatureCNN"
    size, stack = cfg.get("image_size", 64), cfg.get("frame_stack", 1)
    frames = f", {stack} frames stacked" if stack > 1 else ""
    if cfg.get("pixel_episodes_ratio") is not None:
        budgets = sorted({r.get("pixel_episode_budget") or 0 for r in results})
        spread = f"{budgets[0]}" if len(budgets) == 1 else f"{budgets[0]}-{budgets[-1]}"
        budget = (
            f"{spread} episodes "
            f"({cfg['pixel_episodes_ratio']:g}x the pose agent's to {100 * cfg['level']:.0f} %)"
        )
    else:
        budget = f"{cfg.get('pixel_timesteps') or cfg['timesteps']} steps"
    lr = f", base learning rate {cfg['pixel_lr']:g}" if "pixel_lr" in cfg else ""
    return f"{network} on the {size} x {size} overhead image{frames}{lr}, {budget}"


def _last_trigger_rate(curve: list[dict[str, Any]]) -> str:
    rate = curve[-1].get("grasp_attempt_rate") if curve else None
    return pct(rate)


def baseline_lines(results: list[dict[str, Any]], figure: str | None) -> list[str]:
    """The section: the settings, one row per seed pair, the verdicts, the plot."""
    if not results:
        return []
    first = results[0]
    cfg = first["config"]
    level = f"{100 * cfg['level']:.0f} %"
    lines = [
        "",
        "## End-to-end baseline: PPO from pixels vs from poses",
        "",
        # A result without its env's id was run before v1 (the jaws' angle representative).
        f"The paper's data-efficiency claim, measured on {len(results)} seed pair"
        f"{'s' if len(results) > 1 else ''}: the same env "
        f"(`{first.get('env_id', 'decograsp/Grasp-v0')}`"
        f"{', kinematic approach steps' if cfg.get('kinematic') else ''}) and PPO settings "
        f"(the `fast` preset); poses: the paper's MLP, {cfg['timesteps']} steps; pixels: "
        f"{_pixel_agent(results)}. Evaluation every {cfg['eval_every']} steps on the same "
        f"{cfg['eval_episodes']} fixed episodes of the {cfg.get('eval_split', 'dev')} split. "
        "Trigger rate: the share of evaluation episodes in which the agent fired the grasp.",
        "",
        f"| seed | poses: episodes to {level} | pixels: episodes to {level} | pixels: best "
        "success | pixels: final trigger rate | pixels: episodes trained | result |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in results:
        reached = r["episodes_to_level"]
        pixels = r["curves"]["pixels"]
        best = max((e["success_rate"] for e in pixels), default=None)
        lines.append(
            f"| {r['config']['seed']} | {reached['poses'] or 'not reached'} | "
            f"{reached['pixels'] or 'not reached'} | {pct(best)} | "
            f"{_last_trigger_rate(pixels)} | {pixels[-1]['episodes'] if pixels else '-'} | "
            f"{verdict(r)} |"
        )
    if figure:
        lines += ["", f"![success and trigger rate against training episodes]({figure})"]
    return lines


def baseline_plot(results: list[dict[str, Any]], path: Path) -> str | None:
    """Success of both agents and the pixel agents' trigger rate, against episodes."""
    if not results:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (success, trigger) = plt.subplots(1, 2, figsize=(9, 3.5))
    for i, r in enumerate(results):
        seed, colour = r["config"]["seed"], f"C{i}"  # one colour per pair, in both panels
        for obs, style in (("poses", "o-"), ("pixels", ".--")):
            c = r["curves"][obs]
            episodes = [e["episodes"] for e in c]
            rates = [e["success_rate"] for e in c]
            success.plot(episodes, rates, style, color=colour, label=f"{obs} {seed}")
            if obs == "pixels":
                rates = [e.get("grasp_attempt_rate", float("nan")) for e in c]
                trigger.plot(episodes, rates, ".--", color=colour, label=f"pixels {seed}")
    success.set(xlabel="training episodes", ylabel="evaluation success", ylim=(0, 1.05))
    trigger.set(xlabel="training episodes", ylabel="trigger rate (pixels)", ylim=(0, 1.05))
    success.legend(fontsize=7)
    trigger.legend(fontsize=7)
    return save_figure(fig, path)
