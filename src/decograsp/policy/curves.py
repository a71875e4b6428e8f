"""A training run's curve: episode returns, periodic evaluations, the plot, first reaching.

The returns come from the environments' monitor files in the run folder, the evaluations
from its ``evals.json`` (:data:`EVALS`); :func:`plot_reward_curve` draws both into
``reward_curve.png`` beside them.
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from decograsp.policy import ENV_ID
from decograsp.storage import atomic_write_bytes

EVALS = "evals.json"  # the run's periodic evaluations, in order


def read_monitor(run: Path) -> np.ndarray:
    """Episode returns from the environments' monitor files, in order of completion."""
    rows = []
    for path in sorted(run.glob("env*.monitor.csv")):
        for line in path.read_text().splitlines()[2:]:
            if line:
                r, _, t, *_ = line.split(",")
                rows.append((float(t), float(r)))
    rows.sort()
    return np.array([r for _, r in rows])


def plot_reward_curve(run: Path) -> Path | None:
    """Returns per episode with a moving average, evaluation success on a second axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    returns = read_monitor(run)
    if returns.size == 0:
        return None
    fig, ax = plt.subplots(figsize=(7, 4))
    ep = np.arange(1, len(returns) + 1)
    ax.plot(ep, returns, color="0.75", lw=0.6, label="episode return")
    w = max(1, min(50, len(returns) // 10))
    if len(returns) >= w:
        avg = np.convolve(returns, np.ones(w) / w, mode="valid")
        ax.plot(ep[w - 1 :], avg, color="C0", lw=2, label=f"moving average ({w})")
    ax.set_xlabel("training episode")
    ax.set_ylabel("return")
    evals_path = run / EVALS
    if evals_path.exists():
        evals = json.loads(evals_path.read_text())
        if evals:
            ax2 = ax.twinx()
            ax2.plot(
                [e["episodes"] for e in evals],
                [e["success_rate"] for e in evals],
                "o-",
                color="C3",
                label="eval success",
            )
            ax2.set_ylim(0, 1.05)
            ax2.set_ylabel("evaluation success rate")
            ax2.legend(loc="lower right")
    ax.legend(loc="upper left")
    ax.set_title(f"PPO on {ENV_ID}")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return atomic_write_bytes(run / "reward_curve.png", buf.getvalue())


def first_reaching(evals: list[dict[str, Any]], level: float, key: str) -> float | None:
    """``key`` (episodes, timesteps, wall_seconds) at the first evaluation >= ``level``."""
    for e in evals:
        if e["success_rate"] >= level - 1e-9:
            return e[key]
    return None
