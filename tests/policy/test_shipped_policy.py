"""Regression tests of the shipped policy (models/policy)."""

import pytest

from builders import SHIPPED_POLICY
from decograsp.policy.checkpoint import load_policy
from decograsp.policy.evaluate import evaluate

MODEL = SHIPPED_POLICY


@pytest.mark.slow
def test_shipped_policy_keeps_its_success_on_fixed_episodes() -> None:
    policy = load_policy(MODEL)
    assert policy.config["training"]["preset"] == "fast"
    report = evaluate(policy, 50, seed=42, progress=False)
    assert report["success_rate"] >= 0.95
    assert report["path_efficiency"] >= 0.8


def test_shipped_policy_card_records_its_evaluations() -> None:
    config = load_policy(MODEL).config
    assert config["metrics"]["policy_train"]["n_episodes"] >= 200
    assert config["metrics"]["policy_world"]["n_episodes"] >= 200
    assert "decograsp policy train" in (MODEL / "MODEL_CARD.md").read_text()
