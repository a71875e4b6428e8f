"""An end-to-end comparison's settings and each agent's resumable state in its run folder.

The checkpoint is one safetensors file (policy and Adam state, with the counters and curve
as JSON in its metadata: :func:`decograsp.run_folders.save_torch`), never SB3's pickled zip
(:func:`refuse_pickles`). The settings it was trained with are checked on every read, so
an agent never resumes under other settings.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from stable_baselines3 import PPO

from decograsp.errors import CheckpointError, ConfigError
from decograsp.inputs import read_json
from decograsp.policy import recipe
from decograsp.policy.curves import first_reaching
from decograsp.policy.env import MAX_STEPS, GraspEnv
from decograsp.policy.pixels import PixelGraspEnv
from decograsp.policy.train import PRESETS
from decograsp.run_folders import fit_state, load_torch
from decograsp.splits import Split

OBSERVATIONS = ("poses", "pixels")
NETWORKS = ("nature", "small")


@dataclass(frozen=True)
class EndToEndConfig:
    """Settings of one comparison (recorded in its JSON; a resume must match them).

    The defaults are the report's comparison: the shipped policy's recipe for both agents,
    the pixel agent's settings chosen on dev (docs/experiments.md) and its budget ten times
    the pose agent's episodes to ``level``.
    """

    timesteps: int = recipe.TIMESTEPS  # the shipped policy's budget (its model card)
    seed: int = 0
    eval_every: int = 4096
    eval_episodes: int = 30
    level: float = 0.8
    eval_split: Split = "dev"  # dev to tune the pixel agent on, test for the reported run
    kinematic: bool = recipe.KINEMATIC  # both agents on kinematic approach steps (GraspEnv)
    # The pixel agent's own settings, tuned on dev (docs/experiments.md):
    pixel_timesteps: int | None = None  # its budget in steps, overriding the ratio below
    # or in episodes, this many times the pose agent's episodes to ``level`` (None, and no
    # pixel_timesteps: ``timesteps``, as the pose agent's):
    pixel_episodes_ratio: float | None = 10.0
    pixel_lr: float = PRESETS["fast"]["learning_rate"]  # base of the fast preset's decay
    pixel_network: str = "nature"  # "nature" (SB3's NatureCNN) or "small" (SmallCNN)
    frame_stack: int = 1
    image_size: int = 96

    def check(self) -> None:
        """Raises ConfigError on a setting no run can use."""
        counts = ("timesteps", "eval_every", "eval_episodes", "frame_stack")
        for name in counts:
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be at least 1, got {getattr(self, name)}")
        if self.pixel_timesteps is not None and self.pixel_timesteps < 1:
            raise ConfigError(f"pixel_timesteps must be at least 1, got {self.pixel_timesteps}")
        ratio = self.pixel_episodes_ratio
        if ratio is not None and not (math.isfinite(ratio) and ratio > 0):
            raise ConfigError(f"pixel_episodes_ratio must be positive, got {ratio}")
        if not 0.0 < self.level <= 1.0:
            raise ConfigError(f"level must be in (0, 1], got {self.level}")
        if self.eval_split not in ("dev", "test"):
            raise ConfigError(f"eval_split must be dev or test, got {self.eval_split!r}")
        if not (math.isfinite(self.pixel_lr) and self.pixel_lr > 0):
            raise ConfigError(f"pixel_lr must be a positive number, got {self.pixel_lr}")
        if self.pixel_network not in NETWORKS:
            raise ConfigError(
                f"pixel_network must be one of {', '.join(NETWORKS)}, got {self.pixel_network!r}"
            )
        if self.image_size < 36:
            raise ConfigError(f"image_size must be at least 36 pixels, got {self.image_size}")

    def budget(self, observation: str, episodes: int | None = None) -> int:
        """Training steps of the ``observation`` agent (at most, with an episode budget)."""
        if episodes is not None:
            return episodes * MAX_STEPS  # no episode is longer
        if observation == "pixels" and self.pixel_timesteps is not None:
            return self.pixel_timesteps
        return self.timesteps

    def pixel_episodes(self, poses: list[dict[str, Any]]) -> int | None:
        """The pixel agent's episode budget given the pose agent's curve (None: in steps).

        Raises:
            ConfigError: the budget is a ratio and the pose agent never reached ``level``.
        """
        if self.pixel_episodes_ratio is None or self.pixel_timesteps is not None:
            return None
        reached = first_reaching(poses, self.level, "episodes")
        if reached is None:
            raise ConfigError(
                f"the pose agent never reached {self.level:.0%} in {self.timesteps} steps, so "
                "there is no episode count to scale; give it more --timesteps, or the pixel "
                "agent --pixel-timesteps"
            )
        return math.ceil(self.pixel_episodes_ratio * reached)

    def make_env(self, observation: str) -> GraspEnv | PixelGraspEnv:
        """A fresh environment of the ``observation`` agent."""
        env = GraspEnv(kinematic=self.kinematic)
        if observation == "pixels":
            return PixelGraspEnv(env, self.image_size, self.frame_stack)
        return env


def checkpoint_path(folder: Path, observation: str) -> Path:
    """Where the trainer checkpoint of the ``observation`` agent goes in ``folder``."""
    return folder / f"end_to_end_{observation}.safetensors"


def refuse_pickles(folder: Path) -> None:
    """Refuse a folder holding an SB3 zip where an agent's checkpoint goes; open nothing.

    Older versions checkpointed with SB3's ``save`` (a zip of cloudpickled objects), and a
    zip planted there would run its code if loaded; neither is ever opened.

    Raises:
        CheckpointError: ``end_to_end_<observation>.zip`` exists for either agent.
    """
    for observation in OBSERVATIONS:
        zipped = folder / f"end_to_end_{observation}.zip"
        if zipped.exists():
            raise CheckpointError(
                f"{zipped} is an SB3 zip (pickled objects: loading it could run code), "
                "which decograsp never loads; delete it to train that agent afresh"
            )


def trainer_checkpoint(
    model: PPO, observation: str, cfg: EndToEndConfig, state: dict[str, Any]
) -> dict[str, Any]:
    """What a resume needs: the agent's weights, its Adam state, counters and curve."""
    return {
        "observation": observation,
        "config": asdict(cfg),
        "state": state,
        "num_timesteps": model.num_timesteps,
        "policy": model.policy.state_dict(),
        "optimizer": model.policy.optimizer.state_dict(),
    }


def read_checkpoint(path: Path, observation: str, cfg: EndToEndConfig) -> dict[str, Any] | None:
    """The checkpoint at ``path`` (None if there is none), checked to be this agent's.

    Raises:
        CheckpointError: damaged, not a checkpoint of this agent, or of other settings.
    """
    saved = load_torch(path)
    if saved is None:
        return None
    fix = "delete it to train that agent afresh"
    keys = ("observation", "config", "state", "num_timesteps", "policy", "optimizer")
    fields = ("timesteps", "episodes", "wall_seconds", "curve")
    if any(k not in saved for k in keys) or not (
        isinstance(saved["state"], dict) and all(k in saved["state"] for k in fields)
    ):
        raise CheckpointError(f"{path} is not an end-to-end trainer checkpoint; {fix}")
    if saved["observation"] != observation or saved["config"] != asdict(cfg):
        raise CheckpointError(f"{path} belongs to another agent or other settings; {fix}")
    return saved


def restore(model: PPO, saved: dict[str, Any], path: Path) -> None:
    """Load a checkpoint's weights, optimizer state and step count into a fresh ``model``.

    Raises:
        CheckpointError: the weights or the optimizer state do not fit the agent.
    """
    fit_state(model.policy, saved["policy"], f"{path} (the agent's policy)")
    try:
        model.policy.optimizer.load_state_dict(saved["optimizer"])
    except (ValueError, KeyError, TypeError, RuntimeError) as e:
        raise CheckpointError(f"{path}: the optimizer state does not fit the agent: {e}") from None
    model.num_timesteps = int(saved["num_timesteps"])


def resume_state(path: Path | None, cfg: EndToEndConfig) -> dict[str, Any]:
    """The agent's state JSON at ``path`` if it is this run's, else a fresh one.

    Raises:
        ConfigError: ``path`` holds a run with other settings, or is damaged.
    """
    fresh = {
        "config": asdict(cfg),
        "timesteps": 0,
        "episodes": 0,
        "wall_seconds": 0.0,
        "curve": [],
        "done": False,
    }
    if path is None or not path.is_file():
        return fresh
    old = read_json(path, "end-to-end agent state", "delete it to train that agent again")
    if old.get("config") != fresh["config"]:
        raise ConfigError(
            f"{path} holds a run with other settings ({old.get('config')}); "
            "choose another folder or the same settings"
        )
    return old
