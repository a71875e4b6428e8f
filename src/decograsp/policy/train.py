"""PPO training of the paper's policy on Grasp-v1: presets, evaluation, checkpoints, curves.

A run folder keeps together::

    train_config.json    resolved settings (a resumed run must match them)
    monitor.csv          one row per training episode (return, length, time): SB3 Monitor
    evals.json           periodic deterministic evaluations (timesteps, episodes, wall, success)
    checkpoint/          policy folder + trainer_state.safetensors (optimizer, counters)
    best/                the policy at the best periodic evaluation (what ``ship`` takes)
    tb/                  TensorBoard
    reward_curve.png     returns against episodes, like the paper's Fig. 3
    model/               the exported policy (policy.safetensors + config.json)

Presets (deviations from the paper are deliberate and listed):

- ``paper``: Adam at lr 1e-5 and the paper's loss as written, L = L_V - L_a: value
  coefficient 1, no entropy bonus, TD(0) advantages (``gae_lambda = 0``), clip 0.2.
- ``fast`` (default): the same network and loss terms, tuned for wall time on a CPU:
  lr 5e-4 decaying linearly to 5% (1e-5 learns, but far too slowly for minutes of CPU;
  1e-3 made updates overshoot, KL up to 7, and runs collapse), 512-step rollouts in
  minibatches of 128, gamma 0.95 (episodes last 10-20 steps), GAE lambda 0.95, value
  coefficient 0.5 and an entropy bonus of 0.01 (without it some seeds stopped exploring
  the jaws' turn and stalled at 50-75 %). docs/policy.md lists the settings tried and
  what they did.

``n_envs`` environments (default 1) step in this process; with more than one they run
in spawned worker processes. On 2 cores one in-process environment is the faster choice:
the inter-process traffic costs more than the second core gives. ``n_steps`` is per
environment.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecCheckNan

from decograsp.errors import ConfigError
from decograsp.inputs import read_json
from decograsp.objects.catalog import ObjectSet
from decograsp.policy import recipe
from decograsp.policy.checkpoint import LoadedPolicy, load_policy, save_policy
from decograsp.policy.curves import EVALS, plot_reward_curve
from decograsp.policy.env import REWARDS, GraspEnv
from decograsp.policy.evaluate import evaluate
from decograsp.policy.network import PaperPolicy
from decograsp.run_folders import load_torch, open_run, save_torch
from decograsp.sim.layouts import MAX_SLIDE_SPEED
from decograsp.storage import atomic_write_json

PRESETS: dict[str, dict[str, Any]] = {
    "paper": {
        "learning_rate": 1e-5,
        "n_steps": 256,  # per environment
        "batch_size": 64,
        "n_epochs": 10,
        "gamma": 0.99,
        "gae_lambda": 0.0,
        "clip_range": 0.2,
        "ent_coef": 0.0,
        "vf_coef": 1.0,
        "max_grad_norm": 0.5,
    },
    "fast": {
        "learning_rate": 5e-4,
        "n_steps": 512,  # per environment
        "batch_size": 128,
        "n_epochs": 10,
        "gamma": 0.95,
        "gae_lambda": 0.95,
        "clip_range": 0.2,
        "ent_coef": 0.01,
        "vf_coef": 0.5,
        "max_grad_norm": 0.5,
    },
}
TRAIN_CONFIG = "train_config.json"
TRAINER_STATE = "trainer_state.safetensors"
BEST = "best"  # the policy at the best periodic evaluation so far


@dataclass(frozen=True)
class PolicyTrainConfig:
    """Settings of one policy training run (ConfigError at construction if no run can use them)."""

    preset: str = recipe.PRESET
    timesteps: int = recipe.TIMESTEPS
    seed: int = 0
    objects: str = "train"
    eval_every: int = recipe.EVAL_EVERY
    eval_episodes: int = recipe.EVAL_EPISODES
    eval_seed: int = 777
    eval_split: Literal["dev"] = "dev"  # the periodic evaluation chooses the checkpoint
    stop_at: float | None = None  # stop once an evaluation reaches this success rate
    n_envs: int = 1  # environments (worker processes when > 1)
    moving: float = 0.0  # the fastest episode object's slide, m/s (GraspEnv; 0: still)
    kinematic: bool = recipe.KINEMATIC  # approach steps without physics (GraspEnv(kinematic=True))
    reward: str = recipe.REWARD  # a key of decograsp.policy.env.REWARDS ("paper": the paper's)

    def __post_init__(self) -> None:
        check_config(self)


def check_config(cfg: PolicyTrainConfig) -> None:
    """Refuse settings that would fail (or mean nothing) only once training has started.

    Raises:
        ConfigError: naming every bad setting.
    """
    if cfg.preset not in PRESETS:
        raise ConfigError(f"unknown preset {cfg.preset!r}; use one of {', '.join(PRESETS)}")
    counts = {k: getattr(cfg, k) for k in ("timesteps", "eval_every", "eval_episodes", "n_envs")}
    bad = [f"{k}={v}" for k, v in counts.items() if v < 1]
    if cfg.seed < 0 or cfg.eval_seed < 0:
        bad.append(f"seed={cfg.seed}, eval_seed={cfg.eval_seed} (seeds are >= 0)")
    if cfg.stop_at is not None and not (0.0 <= cfg.stop_at <= 1.0):  # False for NaN too
        bad.append(f"stop_at={cfg.stop_at} (a success rate in [0, 1])")
    if not (0.0 <= cfg.moving <= MAX_SLIDE_SPEED):
        bad.append(f"moving={cfg.moving} (a speed in [0, {MAX_SLIDE_SPEED}] m/s)")
    if cfg.kinematic and cfg.moving > 0:
        bad.append("kinematic with moving (kinematic steps need still objects)")
    if cfg.reward not in REWARDS:
        bad.append(f"reward={cfg.reward!r} (one of {', '.join(REWARDS)})")
    if bad:
        raise ConfigError(f"policy training settings: {'; '.join(bad)} (counts are >= 1)")


def learning_rate(preset: dict[str, Any], base: float | None = None) -> Any:
    """The learning rate SB3 is given for ``preset``: the fast preset decays linearly.

    ``base``: the rate the schedule starts from, if not the preset's own.
    """
    base = preset["learning_rate"] if base is None else base
    if preset is PRESETS["fast"]:
        return lambda progress: base * max(progress, 0.05)  # linear decay to 5%
    return base


def _make_env(run: Path, cfg: PolicyTrainConfig) -> VecCheckNan:
    """``n_envs`` seeded environments; in worker processes when there is more than one.

    The simulation dominates the step time, so on 2 cores two workers roughly double the
    throughput; workers are spawned (not forked) and make no GL context.
    """

    def factory(rank: int) -> Callable[[], Monitor]:
        def make() -> Monitor:
            env = _env(cfg)
            env.reset(seed=cfg.seed + rank)
            return Monitor(
                env, str(run / f"env{rank}"), override_existing=False, info_keywords=("success",)
            )

        return make

    fns = [factory(k) for k in range(cfg.n_envs)]
    venv = SubprocVecEnv(fns, start_method="spawn") if cfg.n_envs > 1 else DummyVecEnv(fns)
    venv.seed(cfg.seed)
    return VecCheckNan(venv, raise_exception=True)


def _env(cfg: PolicyTrainConfig) -> GraspEnv:
    """The environment a run trains and evaluates on."""
    return GraspEnv(
        objects=ObjectSet(cfg.objects),
        moving=cfg.moving,
        kinematic=cfg.kinematic,
        reward=cfg.reward,
    )


class _Diverged(Exception):
    """An update left non-finite weights: nothing more is trained or saved."""


class _Progress(BaseCallback):
    """Periodic evaluation, checkpoints and early stop."""

    def __init__(
        self,
        run: Path,
        cfg: PolicyTrainConfig,
        wall_before: float,
        evals: list[dict[str, Any]],
        episodes_before: int,
    ) -> None:
        super().__init__()
        self.run, self.cfg = run, cfg
        self.wall_before = wall_before
        self.evals = evals
        self.episodes = episodes_before
        self.t0 = time.perf_counter()
        self.eval_env = _env(cfg)
        self.next_eval = (len(evals) + 1) * cfg.eval_every

    def wall(self) -> float:
        return self.wall_before + time.perf_counter() - self.t0

    def _on_rollout_start(self) -> None:
        # Runs after each update: NaN weights would act (VecCheckNan would raise mid-rollout)
        # and be saved over the last good checkpoint.
        if not all(bool(torch.isfinite(p).all()) for p in self.model.policy.parameters()):
            raise _Diverged

    def _on_step(self) -> bool:
        self.episodes += int(np.sum(self.locals.get("dones", [])))
        if self.num_timesteps < self.next_eval:
            return True
        self.next_eval += self.cfg.eval_every
        wall = self.wall()
        report = evaluate(
            LoadedPolicy(self.model.policy, {}),
            self.cfg.eval_episodes,
            self.cfg.eval_seed,
            ObjectSet(self.cfg.objects),
            env=self.eval_env,
            progress=False,
            split=self.cfg.eval_split,
        )
        self.model.policy.train()
        entry = {
            "timesteps": self.num_timesteps,
            "episodes": self.episodes,
            "wall_seconds": round(wall, 1),
            "success_rate": report["success_rate"],
            "mean_steps": report["mean_steps"],
        }
        # Ties go to the later (longer-trained) weights.
        if report["success_rate"] >= max((e["success_rate"] for e in self.evals), default=-1.0):
            save_policy(self.model.policy, self.run / BEST, extra={"evaluation": entry})
        self.evals.append(entry)
        self.logger.record("eval/success_rate", report["success_rate"])
        self.logger.record("eval/mean_steps", report["mean_steps"])
        atomic_write_json(self.run / EVALS, self.evals)
        save_checkpoint(self.run, self.model, self.episodes, wall)
        return not (self.cfg.stop_at is not None and report["success_rate"] >= self.cfg.stop_at)


def save_checkpoint(run: Path, model: PPO, episodes: int, wall: float) -> None:
    """Policy folder plus optimizer and counters (a safetensors file, no pickle), atomically."""
    save_policy(model.policy, run / "checkpoint")
    save_torch(
        run / "checkpoint" / TRAINER_STATE,
        {
            "optimizer": model.policy.optimizer.state_dict(),
            "num_timesteps": model.num_timesteps,
            "episodes": episodes,
            "wall_seconds": wall,
        },
    )


@dataclass(frozen=True)
class PolicyTrainResult:
    """How a training call ended."""

    timesteps: int
    episodes: int
    wall_seconds: float
    evals: list[dict[str, Any]]
    stopped_by: str = "done"  # "done", or "nan": an update gave non-finite weights


def train_policy(
    cfg: PolicyTrainConfig, run: str | Path, *, resume: bool = False, progress: bool = True
) -> PolicyTrainResult:
    """Train (or continue) a PPO policy in ``run`` and export it to ``run/model``."""
    run = Path(run)
    resuming = open_run(run, TRAIN_CONFIG, asdict(cfg), resume, may_change=("timesteps", "stop_at"))
    state = load_torch(run / "checkpoint" / TRAINER_STATE) if resuming else None
    preset = PRESETS[cfg.preset]
    env = _make_env(run, cfg)
    model = PPO(
        PaperPolicy,
        env,
        seed=cfg.seed,
        verbose=0,
        tensorboard_log=str(run / "tb"),
        device="cpu",
        **{**preset, "learning_rate": learning_rate(preset)},
    )
    evals: list[dict[str, Any]] = []
    episodes, wall = 0, 0.0
    if state is not None:
        model.policy.load_state_dict(load_policy(run / "checkpoint").policy.state_dict())
        model.policy.optimizer.load_state_dict(state["optimizer"])
        model.num_timesteps = int(state["num_timesteps"])
        episodes, wall = int(state["episodes"]), float(state["wall_seconds"])
        if (run / EVALS).exists():
            evals = read_json(run / EVALS, "evaluation log", "start the run again", list)
    callback = _Progress(run, cfg, wall, evals, episodes)
    remaining = cfg.timesteps - model.num_timesteps
    try:
        if remaining > 0:
            model.learn(
                remaining,
                callback=callback,
                reset_num_timesteps=state is None,
                progress_bar=progress,
                tb_log_name="ppo",
            )
    except _Diverged:  # the checkpoint of the last evaluation stays as it is
        return PolicyTrainResult(
            model.num_timesteps, callback.episodes, callback.wall(), evals, "nan"
        )
    wall = callback.wall()
    save_checkpoint(run, model, callback.episodes, wall)
    save_policy(
        model.policy,
        run / "model",
        extra={
            "training": {
                **asdict(cfg),
                "preset_settings": {k: v for k, v in preset.items()},
                "timesteps_done": model.num_timesteps,
                "episodes": callback.episodes,
                "wall_seconds": round(wall, 1),
            }
        },
    )
    plot_reward_curve(run)
    return PolicyTrainResult(model.num_timesteps, callback.episodes, wall, evals)
