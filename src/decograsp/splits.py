"""The seed plan: which seeds train, which tune and which report.

Everything scored draws its scenes or episodes from one of two disjoint seed ranges:

- ``dev``: tuning, replays, debugging, and every choice (between models, checkpoints,
  presets, thresholds); the default of ``decograsp experiment``, ``perception eval`` and
  ``policy eval``, and the policy trainer's periodic evaluation;
- ``test``: the report (``experiments run --all``) and the model cards, used once, by
  nothing that chooses.

Job ``i`` (trial, scene, episode) of a run with ``--seed s`` on a split gets the seed
``base + s * JOBS_PER_SEED + i``. Training (synthetic data, the policy's environments)
takes its seeds from ``TRAINING_SEEDS``, below both. The rule (docs/experiments.md):
choose on dev, report on test, once.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from enum import StrEnum
from pathlib import Path
from typing import Any

from decograsp.errors import ConfigError


class Split(StrEnum):
    """The two disjoint scoring splits (the module docstring says what each is for)."""

    dev = "dev"
    test = "test"


SPLITS: tuple[Split, ...] = tuple(Split)
JOBS_PER_SEED = 1000  # trials, scenes or episodes one --seed value can hold
SEEDS_PER_SPLIT = 1000  # --seed values 0 .. 999
_SPAN = JOBS_PER_SEED * SEEDS_PER_SPLIT
_BASE: dict[str, int] = {Split.dev: _SPAN, Split.test: 2 * _SPAN}
TRAINING_SEEDS = range(0, _SPAN)  # --seed of data generation and policy training


def split_seeds(split: str) -> range:
    """Every seed the jobs of ``split`` can draw."""
    return range(_BASE[split], _BASE[split] + _SPAN)


def check_split(split: str) -> Split:
    """``split`` as a :data:`Split`.

    Raises:
        ConfigError: not ``dev`` or ``test``.
    """
    if split not in SPLITS:
        raise ConfigError(f"unknown split {split!r}; use dev (tuning) or test (reporting)")
    return Split(split)


def trial_seed(seed: int, index: int) -> int:
    """Job ``index`` of a run with ``seed``, within a split (``seed * JOBS_PER_SEED + index``).

    A real cell's runs use it as is: their scenes are set by hand, the seed only draws
    semantic targets and random orders.

    Raises:
        ConfigError: ``seed`` or ``index`` outside the range a split holds.
    """
    if not 0 <= seed < SEEDS_PER_SPLIT:
        raise ConfigError(f"--seed {seed}: use 0 .. {SEEDS_PER_SPLIT - 1}")
    if not 0 <= index < JOBS_PER_SEED:
        raise ConfigError(f"job {index}: at most {JOBS_PER_SEED} trials, scenes or episodes")
    return seed * JOBS_PER_SEED + index


def job_seed(split: str, seed: int, index: int) -> int:
    """The seed of job ``index`` of a run with ``seed`` on ``split``.

    Raises:
        ConfigError: an unknown split, or ``seed`` or ``index`` outside its range.
    """
    check_split(split)
    return _BASE[split] + trial_seed(seed, index)


def check_training_seed(seed: int) -> int:
    """A training ``--seed``, refused where it is not in :data:`TRAINING_SEEDS`.

    Raises:
        ConfigError: a seed outside the training range.
    """
    if seed not in TRAINING_SEEDS:
        raise ConfigError(
            f"--seed {seed}: training seeds are {TRAINING_SEEDS.start} .. "
            f"{TRAINING_SEEDS.stop - 1} (the dev and test splits lie above)"
        )
    return seed


def require_test(
    paths: Sequence[str | Path], reports: Sequence[Mapping[str, Any]], command: str
) -> None:
    """Refuse evaluations a model card would report that were not scored on the test split.

    Raises:
        ConfigError: naming the first such file and the ``command`` that rescores it.
    """
    for path, r in zip(paths, reports, strict=True):
        if r.get("split") != "test":
            raise ConfigError(
                f"{path} was scored on the {r.get('split', 'unsplit')} split: model cards "
                f"report the test split (rerun `{command} --split test`)"
            )
