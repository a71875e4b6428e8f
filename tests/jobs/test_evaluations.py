"""Evaluations as jobs: perception scenes and policy episodes give the serial reports."""

import pytest

from decograsp.jobs.base import Backend, BackendKind
from decograsp.perception.checkpoint import load_segmenter
from decograsp.perception.training import evaluate as perception_eval
from decograsp.policy import evaluate as policy_eval
from decograsp.policy.action import ControllerKind
from decograsp.policy.checkpoint import load_controller
from decograsp.policy.scripted import ScriptedController
from decograsp.storage import SHIPPED_PERCEPTION, SHIPPED_POLICY

TWO = Backend(workers=2, threads=1)
TIMING = ("wall_seconds", "infer_ms_median")


def untimed(report: dict) -> dict:
    return {k: v for k, v in report.items() if k not in TIMING}


def test_policy_episodes_on_workers_give_the_serial_episode_records() -> None:
    serial = policy_eval.evaluate(ScriptedController(), 6, seed=4, progress=False)
    on_workers = policy_eval.evaluate_on(
        TWO, ControllerKind.scripted, "scripted", 6, seed=4, progress=False
    )
    assert untimed(on_workers) == untimed(serial)
    assert [e["episode"] for e in on_workers["episodes"]] == list(range(6))


@pytest.mark.slow
def test_shipped_policy_and_segmenter_score_the_same_on_workers_and_ray(local_ray) -> None:
    ray = Backend(BackendKind.ray, workers=2, threads=1)
    policy = policy_eval.evaluate_on(ray, ControllerKind.policy, SHIPPED_POLICY, 4, 1)
    serial = policy_eval.evaluate(load_controller(ControllerKind.policy, SHIPPED_POLICY), 4, 1)
    assert untimed(policy) == untimed(serial)

    segmenter = load_segmenter(SHIPPED_PERCEPTION)
    serial = perception_eval.evaluate(segmenter, 3, seed=2, layout="cluster", progress=False)
    for backend in (TWO, ray):
        report = perception_eval.evaluate_on(
            backend, segmenter, SHIPPED_PERCEPTION, 3, 2, layout="cluster", progress=False
        )
        assert untimed(report) == untimed(serial), backend.kind
