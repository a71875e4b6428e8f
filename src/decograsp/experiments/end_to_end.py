"""The end-to-end baseline beside our policy: PPO from pixels vs PPO from poses.

Both agents get the same environment (``Grasp-v1``; the pixel one through
:class:`~decograsp.policy.pixels.PixelGraspEnv`) and the same PPO settings and
learning-rate schedule (the ``fast`` preset), on the paper's reward. By
default they also get the same step budget (the shipped policy's, 40 000 steps) and only
the observation and the network differ (SB3's NatureCNN ``CnnPolicy`` on a 64 x 64
overhead image vs the paper's 6-512-512 MLP on the pose state); the pixel agent's own
settings (``pixel_*``, ``frame_stack``, ``image_size``: its budget, base learning rate,
network and input) are what its tuning on the dev split varies. Both are evaluated every
``eval_every`` steps on the same fixed episodes of ``eval_split``. The result is success
against training episodes for each, and the ratio of episodes each needed to first reach
``level`` success: the paper's data-efficiency claim, measured. Where the pixel agent
never gets there, the ratio is only bounded below, by the episodes it trained for over
the episodes ours needed.

A run in a folder is resumable: each agent's curve and a checkpoint of its trainer are
written atomically at every evaluation, and a run started again with the same settings
continues from there (:mod:`~decograsp.experiments.end_to_end_state`: a safetensors
checkpoint, never SB3's pickled zip); a resume rebuilds PPO from the settings and loads
the state into it, optimizer included. A resumed agent's curve is not bit-identical to an
uninterrupted one (the rollout restarts), but it is reproducible from the same
interruption point. The checkpoints are deleted once the agent finishes.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from decograsp.errors import ConfigError
from decograsp.experiments.baseline_report import END_TO_END
from decograsp.experiments.end_to_end_state import (
    OBSERVATIONS,
    EndToEndConfig,
    checkpoint_path,
    read_checkpoint,
    refuse_pickles,
    restore,
    resume_state,
    trainer_checkpoint,
)
from decograsp.inputs import read_json
from decograsp.policy import ENV_ID
from decograsp.policy.checkpoint import LoadedPolicy
from decograsp.policy.curves import first_reaching
from decograsp.policy.evaluate import evaluate
from decograsp.policy.network import PaperPolicy
from decograsp.policy.pixels import SmallCNN
from decograsp.policy.train import PRESETS, learning_rate
from decograsp.run_folders import save_torch
from decograsp.storage import atomic_write_json

EVAL_SEED = 777  # the evaluation episodes of the shipped policy's training


Reporter = Callable[[str, dict[str, Any]], None]


class _Evaluations(BaseCallback):
    """Periodic evaluation; after each, the curve and a trainer checkpoint are saved."""

    def __init__(
        self,
        make_env: Callable[[], Any],
        cfg: EndToEndConfig,
        state: dict[str, Any],
        save: Callable[[PPO, dict[str, Any]], None],
        report: Reporter | None,
        observation: str,
        episodes: int | None,
    ) -> None:
        super().__init__()
        self.make_env, self.cfg, self.state, self.save = make_env, cfg, state, save
        self.report, self.observation, self.episodes = report, observation, episodes
        self.env: Any = None
        self.next = (state["timesteps"] // cfg.eval_every + 1) * cfg.eval_every
        self.t0 = time.perf_counter()
        self.wall_before = state["wall_seconds"]

    def _on_step(self) -> bool:
        self.state["episodes"] += int(np.sum(self.locals.get("dones", [])))
        spent = self.episodes is not None and self.state["episodes"] >= self.episodes
        if self.num_timesteps < self.next and not spent:
            return True
        self.next += self.cfg.eval_every
        self.env = self.env or self.make_env()
        result = evaluate(
            LoadedPolicy(self.model.policy, {}),
            self.cfg.eval_episodes,
            EVAL_SEED,
            env=self.env,
            progress=False,
            split=self.cfg.eval_split,
        )
        self.model.policy.train()
        entry = {
            "timesteps": self.num_timesteps,
            "episodes": self.state["episodes"],
            "wall_seconds": round(self.wall_before + time.perf_counter() - self.t0, 1),
            "success_rate": result["success_rate"],
            # What tells agents apart before either succeeds (the pixel agent's tuning):
            "mean_return": round(float(np.mean([e["return"] for e in result["episodes"]])), 3),
            "grasp_attempt_rate": result["grasp_attempt_rate"],
        }
        self.state["curve"].append(entry)
        self.state.update(timesteps=self.num_timesteps, wall_seconds=entry["wall_seconds"])
        self.save(self.model, self.state)
        if self.report is not None:
            self.report(self.observation, entry)
        return not spent


def train_and_track(
    observation: str,
    cfg: EndToEndConfig,
    folder: Path | None = None,
    report: Reporter | None = None,
    episodes: int | None = None,
) -> list[dict[str, Any]]:
    """Train one agent (``"pixels"`` or ``"poses"``) and return its evaluation curve.

    With ``episodes``, the agent trains until it has finished that many episodes (and is
    evaluated then, so that its curve ends at its budget) instead of for a step budget.

    With ``folder``, the agent's state is kept in ``folder/end_to_end_<observation>.json``
    (and a checkpoint beside it, :func:`checkpoint_path`) and an interrupted agent resumes
    from its last evaluation. ``report(observation, entry)`` is called after every
    evaluation.

    Raises:
        ConfigError: unknown observation, bad settings, ``folder`` holds an agent trained
            with other settings, or its state JSON is damaged.
        CheckpointError: a pickled SB3 zip where the checkpoint goes (never loaded), or a
            checkpoint that is damaged or does not fit the agent.
    """
    if observation not in OBSERVATIONS:
        raise ConfigError(
            f"observation must be one of {', '.join(OBSERVATIONS)}, got {observation!r}"
        )
    cfg.check()
    if folder is not None:
        refuse_pickles(folder)
    make_env = partial(cfg.make_env, observation)
    state_path = None if folder is None else folder / f"end_to_end_{observation}.json"
    checkpoint = None if folder is None else checkpoint_path(folder, observation)
    state = resume_state(state_path, cfg)
    if state["done"]:
        return state["curve"]
    saved = None if checkpoint is None else read_checkpoint(checkpoint, observation, cfg)
    if saved is None:
        state.update(timesteps=0, episodes=0, wall_seconds=0.0, curve=[])
    else:
        state = saved["state"]  # the one its weights belong to (the JSON may lag a step)
    env = DummyVecEnv([lambda: Monitor(make_env())])
    env.seed(cfg.seed)
    model = _build(observation, cfg, env)
    if saved is not None and checkpoint is not None:
        restore(model, saved, checkpoint)
        model.set_random_seed(cfg.seed + state["timesteps"])  # reproducible from here

    def save(model: PPO, state: dict[str, Any]) -> None:
        if state_path is not None and checkpoint is not None:
            save_torch(checkpoint, trainer_checkpoint(model, observation, cfg, state))
            atomic_write_json(state_path, state)  # after the checkpoint that holds it too

    callback = _Evaluations(make_env, cfg, state, save, report, observation, episodes)
    remaining = cfg.budget(observation, episodes) - model.num_timesteps
    if remaining > 0 and (episodes is None or state["episodes"] < episodes):
        model.learn(remaining, callback=callback, reset_num_timesteps=saved is None)
    env.close()
    if callback.env is not None:
        callback.env.close()  # the evaluation env (a renderer, for pixels)
    state["done"] = True
    if state_path is not None and checkpoint is not None:
        atomic_write_json(state_path, state)
        checkpoint.unlink(missing_ok=True)
    return state["curve"]


def _build(observation: str, cfg: EndToEndConfig, env: DummyVecEnv) -> PPO:
    """A fresh PPO agent of ``observation`` with the shipped policy's ``fast`` settings.

    The pixel agent's network and base learning rate are its own (``cfg.pixel_*``).
    """
    preset = PRESETS["fast"]
    if observation == "poses":
        policy: Any = PaperPolicy
        kwargs: dict[str, Any] = {"learning_rate": learning_rate(preset)}
    else:
        policy = "CnnPolicy"
        kwargs = {"learning_rate": learning_rate(preset, cfg.pixel_lr)}
        if cfg.pixel_network == "small":
            kwargs["policy_kwargs"] = {"features_extractor_class": SmallCNN}
    return PPO(policy, env, seed=cfg.seed, device="cpu", verbose=0, **{**preset, **kwargs})


def compare(
    cfg: EndToEndConfig, folder: Path | None = None, report: Reporter | None = None
) -> dict[str, Any]:
    """Both agents, the pose one first, then :func:`outcome` of their curves.

    The pose agent's curve sets the pixel agent's budget where it is an episode ratio.

    With ``folder``, the agents resume there and the result is also written to
    ``folder/end_to_end.json``, where the experiment report finds it; a result already
    there for the same settings is kept, never trained again.
    """
    finished = None if folder is None else folder / END_TO_END
    if finished is not None and finished.is_file():
        old = read_json(finished, "end-to-end result", "delete it to run the comparison again")
        if old.get("config") == asdict(cfg):
            return old
    if folder is not None:
        refuse_pickles(folder)  # before either agent trains
    poses = train_and_track("poses", cfg, folder, report)
    pixels = train_and_track("pixels", cfg, folder, report, cfg.pixel_episodes(poses))
    result = outcome({"poses": poses, "pixels": pixels}, cfg)
    if folder is not None:
        atomic_write_json(folder / END_TO_END, result)
    return result


def outcome(curves: dict[str, list[dict[str, Any]]], cfg: EndToEndConfig) -> dict[str, Any]:
    """Episodes each agent needed to first reach ``cfg.level``, and pixels over poses.

    ``ratio`` is None unless both got there; ``ratio_lower_bound`` is set instead when
    only the pose agent did (the pixel agent needs more episodes than it trained for).
    """
    reached = {obs: first_reaching(c, cfg.level, "episodes") for obs, c in curves.items()}
    ratio = bound = None
    if reached["poses"]:
        if reached["pixels"] is not None:
            ratio = reached["pixels"] / reached["poses"]
        elif curves["pixels"]:
            bound = curves["pixels"][-1]["episodes"] / reached["poses"]
    return {
        "experiment": "end-to-end",
        "env_id": ENV_ID,
        "config": asdict(cfg),
        "curves": curves,
        "pixel_episode_budget": cfg.pixel_episodes(curves["poses"]) if reached["poses"] else None,
        "episodes_to_level": reached,
        "ratio": ratio,
        "ratio_lower_bound": bound,
    }
