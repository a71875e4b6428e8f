"""Trials on workers: the serial run's records, failures recorded and retried, honest timing."""

import subprocess
import sys
import time
from dataclasses import replace

import pytest
from typer.testing import CliRunner

from decograsp.cli import app
from decograsp.errors import ConfigError
from decograsp.experiments import specs
from decograsp.experiments.records import read_run, run_to_json
from decograsp.experiments.settings import RunSettings
from decograsp.experiments.sim_cell import run_sim
from decograsp.jobs.base import Backend, BackendKind
from decograsp.loop.config import LoopConfig, PerceptionKind

# Transfer on one table with the true masks: a trial in seconds, perception numerics aside.
SPEC = replace(specs.get("transfer"), backgrounds=("brown",))
SETTINGS = RunSettings(trials=4, seed=3, loop=LoopConfig(perception=PerceptionKind.oracle))
TIMING = ("compute_ms", "sim_seconds", "phase_seconds")


def records(report) -> list[dict]:
    """The trials as JSON, without the fields that time the compute."""
    out = []
    for t in run_to_json(report)["trials"]:
        t = {k: v for k, v in t.items() if k not in TIMING}
        t["attempts"] = [{k: v for k, v in a.items() if k not in TIMING} for a in t["attempts"]]
        out.append(t)
    return out


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    return run_sim(SPEC, SETTINGS, tmp_path_factory.mktemp("serial") / "run.json", progress=False)


@pytest.mark.slow
def test_workers_and_ray_give_the_serial_records_in_seed_order(serial, tmp_path, local_ray):
    assert [r.trial for r in serial.trials] == [0, 1, 2, 3]
    for name, backend in (
        ("local", Backend(workers=2, threads=1)),
        ("ray", Backend(BackendKind.ray, workers=2, threads=1)),
    ):
        out = tmp_path / f"{name}.json"
        report = run_sim(SPEC, SETTINGS, out, progress=False, backend=backend)
        assert records(report) == records(serial), name
        assert records(read_run(out)) == records(serial), name
        (execution,) = report.executions
        assert (execution.backend, execution.workers, execution.threads) == (name, 2, 1)
        assert execution.trials == 4 and not report.failures


@pytest.mark.slow
def test_a_trial_past_its_timeout_is_recorded_and_the_same_command_retries_it(serial, tmp_path):
    out = tmp_path / "run.json"
    # Loading the models alone takes longer than this: every trial times out.
    short = Backend(workers=2, threads=1, timeout_s=0.5)
    report = run_sim(SPEC, SETTINGS, out, progress=False, backend=short)
    assert not report.trials
    assert [(f.trial, f.error) for f in read_run(out).failures] == [
        (i, "timed out after 0.5 s") for i in range(4)
    ]
    report = run_sim(SPEC, SETTINGS, out, progress=False, backend=Backend(workers=2, threads=1))
    assert records(report) == records(serial) and not report.failures
    assert [e.trials for e in report.executions] == [0, 4]


@pytest.mark.slow
def test_a_killed_parallel_run_resumes_with_the_same_command(serial, tmp_path):
    out = tmp_path / "run.json"
    command = [
        sys.executable, "-m", "decograsp.cli", "experiment", "transfer", "--background", "brown",
        "--trials", "4", "--seed", "3", "--perception", "oracle", "--json", str(out),
        "--workers", "2", "--threads", "1",
    ]  # fmt: skip
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not (out.exists() and read_run(out).trials):
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    assert 1 <= len(read_run(out).trials) < 4
    assert subprocess.run(command, capture_output=True).returncode == 0
    assert records(read_run(out)) == records(serial)


def test_a_run_that_times_its_loop_refuses_to_share_its_cores(tmp_path) -> None:
    moving = RunSettings(trials=1, seed=0)
    with pytest.raises(ConfigError, match="--share-cores"):
        run_sim(specs.get("moving"), moving, backend=Backend(workers=2))
    result = CliRunner().invoke(app, ["experiment", "moving", "--workers", "2"])
    assert result.exit_code == 2 and "measured latency times its loop" in result.output
    assert "Traceback" not in result.output
