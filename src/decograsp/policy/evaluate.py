"""Evaluation of a controller (PPO policy or scripted) on seeded episodes of Grasp-v0.

Episode ``i`` of an evaluation with seed ``s`` on a split is reset with its job seed
(:mod:`decograsp.splits`), so two controllers evaluated with the same seed face exactly
the same objects, poses and initial arm configurations. Policies act deterministically
(their mean action).

``path_efficiency`` is the mean over successful episodes of ``optimal_steps /
steps_taken``, where ``optimal_steps`` is the straight-line number of control steps at
full action plus the trigger's steps (what the scripted controller takes).
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import gymnasium as gym
from tqdm import tqdm

from decograsp.objects.catalog import ObjectSet
from decograsp.policy.action import TRIGGER_STEPS, Controller
from decograsp.policy.env import GraspEnv
from decograsp.policy.scripted import optimal_steps
from decograsp.splits import Split, job_seed


def evaluate(
    controller: Controller,
    episodes: int,
    seed: int,
    objects: ObjectSet = ObjectSet.train,
    env: GraspEnv | gym.Env[Any, Any] | None = None,
    progress: bool = True,
    split: Split = "dev",
) -> dict[str, Any]:
    """Run ``episodes`` seeded episodes of ``split``: success, steps and path efficiency.

    Dev episodes are for choosing (a checkpoint, a preset); test ones for a model card.
    """
    env = env or GraspEnv(objects=objects)
    records = []
    t0 = time.perf_counter()
    for i in tqdm(range(episodes), desc=f"eval {objects}", disable=not progress):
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
        records.append(
            {
                "episode": i,
                "object_class": info["object_class"],
                "success": bool(info["success"]),
                "steps": steps,
                "optimal_steps": n_opt,
                "return": round(ret, 4),
                "grasp_triggered": bool(info["grasp_triggered"]),
                "sim_unstable": bool(info["sim_unstable"]),
            }
        )
    wall = time.perf_counter() - t0
    ok = [r for r in records if r["success"]]
    per_class: dict[str, list[bool]] = {}
    for r in records:
        per_class.setdefault(r["object_class"], []).append(r["success"])
    return {
        "success_rate": round(len(ok) / episodes, 4),
        "mean_steps": round(statistics.mean(r["steps"] for r in records), 3),
        "path_efficiency": round(statistics.mean(r["optimal_steps"] / r["steps"] for r in ok), 4)
        if ok
        else 0.0,
        "grasp_attempt_rate": round(sum(r["grasp_triggered"] for r in records) / episodes, 4),
        "per_class_success": {k: round(sum(v) / len(v), 3) for k, v in sorted(per_class.items())},
        "n_episodes": episodes,
        "objects": objects,
        "split": split,
        "seed": seed,
        "episode_seeds": [job_seed(split, seed, 0), job_seed(split, seed, episodes - 1)],
        "wall_seconds": round(wall, 1),
        "episodes": records,
    }
