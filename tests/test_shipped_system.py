"""The whole system with the shipped models: Mask R-CNN perception and the PPO policy."""

from decograsp.experiments.protocols import get
from decograsp.experiments.runner import Runner, RunSettings


def test_shipped_models_grasp_the_unseen_corn_from_random_arm_configurations() -> None:
    report = Runner(get("transfer"), RunSettings(trials=3, seed=11)).run(progress=False)
    assert report["success_rate"] == 1.0, report["trials"]
    assert report["loop_ms"]["p50"] > 0
