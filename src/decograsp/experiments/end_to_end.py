"""The end-to-end baseline beside our policy: PPO from pixels vs PPO from poses.

Both agents get the same environment (``Grasp-v0``; the pixel one through
:class:`~decograsp.policy.pixels.PixelGraspEnv`), the same PPO settings (the ``fast``
preset) and the same step budget; only the observation and the network differ (SB3's
NatureCNN ``CnnPolicy`` on a 64 x 64 overhead image vs the paper's 6-512-512 MLP on the
pose state). Both are evaluated every ``eval_every`` steps on the same fixed episodes.
The result is success against training episodes for each, and the ratio of episodes each
needed to first reach ``level`` success: the paper's data-efficiency claim, measured.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from decograsp.policy.checkpoint import LoadedPolicy
from decograsp.policy.env import GraspEnv
from decograsp.policy.evaluate import evaluate
from decograsp.policy.network import PaperPolicy
from decograsp.policy.pixels import PixelGraspEnv
from decograsp.policy.train import PRESETS, first_reaching
from decograsp.storage import atomic_write_json


class _Evaluations(BaseCallback):
    def __init__(self, make_env: Any, every: int, episodes: int, seed: int, out: Path | None):
        super().__init__()
        self.make_env, self.every, self.episodes, self.seed, self.out = (
            make_env,
            every,
            episodes,
            seed,
            out,
        )
        self.env: Any = None
        self.records: list[dict[str, Any]] = []
        self.n_episodes = 0
        self.next = every
        self.t0 = time.perf_counter()

    def _on_step(self) -> bool:
        self.n_episodes += int(np.sum(self.locals.get("dones", [])))
        if self.num_timesteps < self.next:
            return True
        self.next += self.every
        self.env = self.env or self.make_env()
        report = evaluate(
            LoadedPolicy(self.model.policy, {}),
            self.episodes,
            self.seed,
            env=self.env,
            progress=False,
        )
        self.model.policy.train()
        self.records.append(
            {
                "timesteps": self.num_timesteps,
                "episodes": self.n_episodes,
                "wall_seconds": round(time.perf_counter() - self.t0, 1),
                "success_rate": report["success_rate"],
            }
        )
        if self.out is not None:
            atomic_write_json(self.out, self.records)
        return True


def train_and_track(
    observation: str,
    timesteps: int,
    seed: int,
    eval_every: int,
    eval_episodes: int,
    out: Path | None = None,
) -> list[dict[str, Any]]:
    """Train one agent (``"pixels"`` or ``"poses"``) and return its evaluation curve."""
    preset = dict(PRESETS["fast"])
    if observation == "pixels":
        make_env: Any = PixelGraspEnv
        policy: Any = "CnnPolicy"
    elif observation == "poses":
        make_env, policy = GraspEnv, PaperPolicy
    else:
        raise ValueError(f"observation must be 'pixels' or 'poses', got {observation!r}")
    env = DummyVecEnv([lambda: Monitor(make_env())])
    env.seed(seed)
    model = PPO(policy, env, seed=seed, device="cpu", verbose=0, **preset)
    callback = _Evaluations(make_env, eval_every, eval_episodes, 777, out)
    model.learn(timesteps, callback=callback)
    env.close()
    return callback.records


def compare(
    timesteps: int,
    seed: int,
    eval_every: int,
    eval_episodes: int,
    level: float = 0.8,
    folder: Path | None = None,
) -> dict[str, Any]:
    """Both agents on the same budget; episodes to ``level`` success and their ratio."""
    curves = {
        obs: train_and_track(
            obs,
            timesteps,
            seed,
            eval_every,
            eval_episodes,
            None if folder is None else folder / f"end_to_end_{obs}_{seed}.json",
        )
        for obs in ("poses", "pixels")
    }
    reached = {obs: first_reaching(c, level, "episodes") for obs, c in curves.items()}
    ratio = (
        reached["pixels"] / reached["poses"]
        if reached["pixels"] is not None and reached["poses"]
        else None
    )
    return {"level": level, "curves": curves, "episodes_to_level": reached, "ratio": ratio}
