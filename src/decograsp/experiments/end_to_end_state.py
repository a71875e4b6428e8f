"""An end-to-end agent's resumable state in its run folder: the state JSON and checkpoint.

The checkpoint is one safetensors file (policy and Adam state, with the counters and curve
as JSON in its metadata: :func:`decograsp.runs.save_torch`), never SB3's pickled zip
(:func:`refuse_pickles`). The settings it was trained with are checked on every read, so
an agent never resumes under other settings.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

from stable_baselines3 import PPO

from decograsp.errors import CheckpointError, ConfigError
from decograsp.inputs import read_json
from decograsp.runs import fit_state, load_torch

if TYPE_CHECKING:
    from decograsp.experiments.end_to_end import EndToEndConfig

OBSERVATIONS = ("poses", "pixels")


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
