"""The whole system with the shipped models: Mask R-CNN perception and the PPO policy."""

import pytest

from decograsp.experiments.settings import RunSettings
from decograsp.experiments.sim_cell import run_sim
from decograsp.experiments.specs import get


@pytest.mark.slow
def test_shipped_models_grasp_the_unseen_corn_from_random_arm_configurations() -> None:
    report = run_sim(get("transfer"), RunSettings(trials=3, seed=11), progress=False)
    assert report.summary is not None and report.summary.success_rate == 1.0, report.trials
    assert report.latency.loop_ms["p50"] > 0
