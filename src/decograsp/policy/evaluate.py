"""Evaluation of a controller (PPO policy or scripted) on seeded episodes of Grasp-v1.

Episode ``i`` of an evaluation with seed ``s`` on a split is reset with its job seed
(:mod:`decograsp.splits`), so two controllers evaluated with the same seed face exactly
the same objects, poses and initial arm configurations. Policies act deterministically
(their mean action).

``path_efficiency`` is the mean over successful episodes of ``optimal_steps /
steps_taken``, where ``optimal_steps`` is the straight-line number of control steps at
full action plus the trigger's steps (what the scripted controller takes).

The trigger's offsets are where the jaws were when it fired, before the grasp's descent,
over the episodes in which it fired: ``trigger_offset_mm_median`` / ``_p90`` (the planar
TCP-to-object distance) and ``trigger_yaw_err_deg_median`` (the jaws' yaw error, modulo a
half turn). With the paper's rule the grasp lands there.

The episode count and seed are checked before the first episode
(:func:`check_episodes`): no episodes, or more than one seed holds, is a
:class:`~decograsp.errors.ConfigError`, not a division by zero at the end.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from decograsp.errors import ConfigError
from decograsp.jobs.base import Backend
from decograsp.jobs.executor import gather, worker_cache
from decograsp.objects.catalog import ObjectSet
from decograsp.policy.action import TRIGGER_STEPS, Controller
from decograsp.policy.env import GraspEnv
from decograsp.policy.scripted import optimal_steps
from decograsp.splits import Split, job_seed

if TYPE_CHECKING:
    from decograsp.policy.action import ControllerKind


def check_episodes(episodes: int, seed: int, split: Split) -> None:
    """Refuse an evaluation no seed plan holds, before any episode.

    Raises:
        ConfigError: fewer than 1 episode, more than a seed's jobs, a bad seed or split.
    """
    if episodes < 1:
        raise ConfigError(f"--episodes must be at least 1, got {episodes}")
    job_seed(split, seed, episodes - 1)


def evaluate(
    controller: Controller,
    episodes: int,
    seed: int,
    objects: ObjectSet = ObjectSet.train,
    env: GraspEnv | gym.Env[Any, Any] | None = None,
    progress: bool = True,
    split: Split = "dev",
    moving: float = 0.0,
) -> dict[str, Any]:
    """Run ``episodes`` seeded episodes of ``split``: success, steps and path efficiency.

    Dev episodes are for choosing (a checkpoint, a preset); test ones for a model card.
    ``moving``: the environment's object speeds (:class:`GraspEnv`), where ``env`` is None.

    Raises:
        ConfigError: see :func:`check_episodes`.
    """
    check_episodes(episodes, seed, split)
    env = env or GraspEnv(objects=objects, moving=moving)
    t0 = time.perf_counter()
    records = [
        run_episode(controller, env, split, seed, i)
        for i in tqdm(range(episodes), desc=f"eval {objects}", disable=not progress)
    ]
    moving = getattr(env.unwrapped, "moving", moving)
    return _report(records, objects, split, seed, time.perf_counter() - t0, moving)


def evaluate_on(
    backend: Backend,
    controller: ControllerKind,
    model: str,
    episodes: int,
    seed: int,
    objects: ObjectSet = ObjectSet.train,
    split: Split = "dev",
    progress: bool = True,
    moving: float = 0.0,
) -> dict[str, Any]:
    """:func:`evaluate` with the episodes as jobs on ``backend`` (the same records).

    Each worker loads ``controller`` from ``model`` once and keeps one environment.

    Raises:
        ConfigError: see :func:`check_episodes`.
        JobsFailed: episodes failed on their workers.
    """
    check_episodes(episodes, seed, split)
    jobs = [EpisodeJob(controller, model, objects, split, seed, i, moving) for i in range(episodes)]
    t0 = time.perf_counter()
    records = gather(run_episode_job, jobs, backend, "episodes", progress)
    return _report(records, objects, split, seed, time.perf_counter() - t0, moving)


@dataclass(frozen=True)
class EpisodeJob:
    """One evaluation episode: the controller to load, the episodes' objects, which one."""

    controller: ControllerKind
    model: str
    objects: ObjectSet
    split: Split
    seed: int
    episode: int
    moving: float = 0.0


def run_episode_job(job: EpisodeJob) -> dict[str, Any]:
    """One episode on this worker's controller and environment (made at its first job)."""
    from decograsp.policy.checkpoint import load_controller

    controller, env = worker_cache(
        "policy-eval",
        repr((job.controller, job.model, job.objects, job.moving)),
        lambda: (
            load_controller(job.controller, job.model),
            GraspEnv(objects=job.objects, moving=job.moving),
        ),
    )
    return run_episode(controller, env, job.split, job.seed, job.episode)


def run_episode(
    controller: Controller, env: gym.Env[Any, Any], split: Split, seed: int, i: int
) -> dict[str, Any]:
    """Episode ``i``: reset with its job seed, act deterministically until it ends."""
    obs, info = env.reset(seed=job_seed(split, seed, i))
    # Pixel-observing envs carry the pose state in info (the optimum is computed on it).
    n_opt = optimal_steps(info.get("state", obs), TRIGGER_STEPS)
    done, steps, ret = False, 0, 0.0
    while not done:
        action, _ = controller.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        steps += 1
        ret += reward
        done = terminated or truncated
    fired = bool(info["grasp_triggered"])
    return {
        "episode": i,
        "object_class": info["object_class"],
        "success": bool(info["success"]),
        "steps": steps,
        "optimal_steps": n_opt,
        "return": round(ret, 4),
        "grasp_triggered": fired,
        "sim_unstable": bool(info["sim_unstable"]),
        # Where the jaws were when the trigger fired (before the grasp's descent).
        "trigger_offset_mm": round(1000 * info["position_error"], 2) if fired else None,
        "trigger_yaw_err_deg": round(math.degrees(info["yaw_error"]), 2) if fired else None,
    }


def _report(
    records: list[dict[str, Any]],
    objects: ObjectSet,
    split: Split,
    seed: int,
    wall: float,
    moving: float = 0.0,
) -> dict[str, Any]:
    """The evaluation's rates over its episode records (JSON-ready)."""
    episodes = len(records)
    ok = [r for r in records if r["success"]]
    fired = [r for r in records if r["grasp_triggered"]]
    offsets = [r["trigger_offset_mm"] for r in fired]
    yaws = [r["trigger_yaw_err_deg"] for r in fired]
    per_class: dict[str, list[bool]] = {}
    for r in records:
        per_class.setdefault(r["object_class"], []).append(r["success"])
    return {
        "success_rate": round(len(ok) / episodes, 4),
        "mean_steps": round(statistics.mean(r["steps"] for r in records), 3),
        "path_efficiency": round(statistics.mean(r["optimal_steps"] / r["steps"] for r in ok), 4)
        if ok
        else 0.0,
        "grasp_attempt_rate": round(len(fired) / episodes, 4),
        "trigger_offset_mm_median": _quantile(offsets, 0.5),
        "trigger_offset_mm_p90": _quantile(offsets, 0.9),
        "trigger_yaw_err_deg_median": _quantile(yaws, 0.5),
        "n_triggered": len(fired),
        "per_class_success": {k: round(sum(v) / len(v), 3) for k, v in sorted(per_class.items())},
        "n_episodes": episodes,
        "objects": objects,
        "moving": moving,
        "split": split,
        "seed": seed,
        "episode_seeds": [job_seed(split, seed, 0), job_seed(split, seed, episodes - 1)],
        "wall_seconds": round(wall, 1),
        "episodes": records,
    }


def _quantile(values: list[float], q: float) -> float | None:
    """The ``q`` quantile of ``values`` (linear interpolation), None with none."""
    return round(float(np.quantile(values, q)), 2) if values else None
