"""Library entry points refuse what the CLI's option ranges refuse, before any work.

The CLI stops these at parsing (tests/cli/test_bad_inputs.py); a library caller gets the
same refusal as a ConfigError, not a numpy/torch traceback or a report over nothing.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from decograsp.demo import DemoSettings
from decograsp.errors import ConfigError
from decograsp.jobs.base import MAX_TIMEOUT_S, Backend, BackendKind
from decograsp.perception.training.scores import merge_scores
from decograsp.policy.train import PolicyTrainConfig, train_policy


@pytest.mark.parametrize(
    "settings", [{"seed": -1}, {"objects": 0}, {"gif_size": 8}, {"gif_size": 100_000}]
)
def test_demo_settings_out_of_range_are_refused(settings: dict[str, int]) -> None:
    with pytest.raises(ConfigError, match="demo settings"):
        DemoSettings(**settings)


@pytest.mark.parametrize(
    ("settings", "named"),
    [
        ({"timesteps": 0}, "timesteps=0"),
        ({"eval_episodes": 0}, "eval_episodes=0"),
        ({"eval_every": 0}, "eval_every=0"),
        ({"n_envs": 0}, "n_envs=0"),
        ({"seed": -1}, "seed=-1"),
        ({"stop_at": math.nan}, "stop_at=nan"),
        ({"stop_at": 1.5}, "stop_at=1.5"),
    ],
)
def test_policy_training_settings_are_refused_before_the_run_folder_exists(
    tmp_path: Path, settings: dict[str, float], named: str
) -> None:
    run = tmp_path / "run"
    with pytest.raises(ConfigError, match=named.replace("[", r"\[")):
        train_policy(PolicyTrainConfig(**settings), run, progress=False)
    assert not run.exists()


@pytest.mark.parametrize("timeout", [0.0, -1.0, math.inf, math.nan, MAX_TIMEOUT_S * 2, 1e300])
def test_job_timeouts_must_be_positive_and_at_most_a_week(timeout: float) -> None:
    with pytest.raises(ConfigError, match="--job-timeout"):
        Backend(BackendKind.local, 2, None, None, timeout)
    assert Backend(BackendKind.local, 2, None, None, MAX_TIMEOUT_S).timeout_s == MAX_TIMEOUT_S


def test_a_perception_report_over_no_scenes_is_refused() -> None:
    # merge_scores is where evaluate and evaluate_on meet: an AP over nothing is not 0.
    with pytest.raises(ConfigError, match="at least 1 scene"):
        merge_scores([], None, {})  # type: ignore[arg-type]
