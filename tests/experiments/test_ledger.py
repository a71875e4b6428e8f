"""Test scenes scored once: the ledger, failed trials that raised, latency across resumes."""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from builders import grasped
from decograsp.cli import app
from decograsp.errors import ConfigError, SafetyViolation
from decograsp.experiments import ledger
from decograsp.experiments.ledger import Scoring, admit, read_ledger, record
from decograsp.experiments.records import Execution, RunReport, TrialRecord, read_run, write_run
from decograsp.experiments.runner import TrialEnd, TrialStart, add_trial, latency_of, run_trial
from decograsp.experiments.scoring import summarise
from decograsp.experiments.seed_table import SEED_TABLE, write_seed_table
from decograsp.experiments.settings import RunSettings
from decograsp.experiments.specs import SPECS
from decograsp.loop.config import LoopConfig
from decograsp.types import StepTimes

runner = CliRunner()


def scoring(seed: int, source: str | None = "code-a", run: str = "transfer.json") -> Scoring:
    return Scoring(seed, "transfer", run, source, {"policy": "p"}, "abc1234", "2026-12-25")


def test_scenes_scored_with_other_code_are_refused_unless_rescored(tmp_path) -> None:
    record(tmp_path, scoring(0))
    assert admit(tmp_path, scoring(0), rescore=False) == scoring(0)  # the same code: resumes
    with pytest.raises(ConfigError, match="scored at commit abc1234 with other code"):
        admit(tmp_path, scoring(0, "code-b"), rescore=False)
    again = admit(tmp_path, scoring(0, "code-b"), rescore=True)
    assert again.rescore  # the report marks its rows seen
    oracle = replace(scoring(0), run="oracle.json", models={})  # no segmenter, no policy
    assert not admit(tmp_path, oracle, rescore=False).rescore  # a variant beside it
    reshipped = replace(scoring(0), run="new.json", models={"policy": "q"})
    with pytest.raises(ConfigError, match="other code or models"):
        admit(tmp_path, reshipped, rescore=False)
    record(tmp_path, replace(scoring(1, None), run="old.json"))  # before the ledger's record
    with pytest.raises(ConfigError, match="scored at commit"):  # of code: never the same
        admit(tmp_path, scoring(1), rescore=False)


def test_test_seeds_are_taken_in_order_never_picked(tmp_path) -> None:
    with pytest.raises(ConfigError, match="take --seed 0"):
        admit(tmp_path, scoring(3), rescore=False)
    record(tmp_path, scoring(0))
    with pytest.raises(ConfigError, match="take --seed 1"):
        admit(tmp_path, scoring(2, "code-b"), rescore=True)
    assert admit(tmp_path, scoring(1, "code-b"), rescore=False).seed == 1
    other = replace(scoring(0), experiment="clutter")  # each experiment's scenes are its own
    assert admit(tmp_path, other, rescore=False) == other


def test_the_ledger_keeps_one_entry_per_scoring_and_is_written_out(tmp_path) -> None:
    record(tmp_path, scoring(0))
    record(tmp_path, scoring(0))
    record(tmp_path, replace(scoring(0, "code-b"), rescore=True))
    assert len(read_ledger(tmp_path)) == 2
    table = write_seed_table(tmp_path).read_text()
    assert table.count("| 0 | transfer |") == 2 and "**yes** (seen)" in table
    assert "yes: code" in table  # neither entry's code is the code here now
    (tmp_path / ledger.LEDGER).write_text('{"scorings": [{"seed": 0}]}')
    with pytest.raises(ConfigError, match="damaged"):
        read_ledger(tmp_path)


def test_only_code_that_makes_results_is_fingerprinted(tmp_path) -> None:
    package = tmp_path / "pkg"
    (package / "cli").mkdir(parents=True)
    (package / "loop.py").write_text("x = 1\n")
    (package / "cli" / "app.py").write_text("y = 1\n")
    before = ledger.measured_source(package)
    (package / "cli" / "app.py").write_text("y = 2\n")  # the CLI reads, it does not measure
    assert ledger.measured_source(package) == before
    (package / "loop.py").write_text("x = 2\n")
    assert ledger.measured_source(package) != before


@pytest.mark.slow
def test_a_rescore_through_the_cli_is_refused_then_marked_seen(tmp_path) -> None:
    args = ["experiment", "transfer", "--trials", "1", "--split", "test", "--seed", "0"]
    args += ["--perception", "oracle", "--controller", "scripted"]
    first = runner.invoke(app, [*args, "--json", str(tmp_path / "a.json")])
    assert first.exit_code == 0, first.output
    entries = read_ledger(tmp_path)
    assert [(s.seed, s.experiment, s.run) for s in entries] == [(0, "transfer", "a.json")]
    # As if the code had changed since: the ledger's entry names other code.
    d = json.loads((tmp_path / ledger.LEDGER).read_text())
    d["scorings"][0]["source"] = "other"
    (tmp_path / ledger.LEDGER).write_text(json.dumps(d))
    refused = runner.invoke(app, [*args, "--json", str(tmp_path / "b.json")])
    assert refused.exit_code == 2 and "--rescore" in refused.output
    assert not (tmp_path / "b.json").exists()
    again = runner.invoke(app, [*args, "--json", str(tmp_path / "b.json"), "--rescore"])
    assert again.exit_code == 0, again.output
    assert read_run(tmp_path / "b.json").seen
    report = runner.invoke(app, ["experiments", "report", str(tmp_path)])
    assert report.exit_code == 0, report.output
    assert "0 (**seen**)" in (tmp_path / "REPORT.md").read_text()
    assert "**yes** (seen)" in (tmp_path / SEED_TABLE).read_text()


class FaultyCell:
    """A cell whose arm stops in a protective stop mid-trial."""

    backgrounds = ("white",)
    stops_on_fault = False

    def start(self, trial: int, background: str, speed: float | None) -> TrialStart:
        return TrialStart(np.random.default_rng(trial), 1)

    def system(self, on_step):
        class Stopped:
            times, passes = StepTimes(), None

            def grasp(self, choose):
                raise SafetyViolation("protective stop: the arm hit the table")

        return Stopped()

    def present(self) -> list[str]:
        return ["corn"]

    def disturb(self, rng) -> None: ...

    def stop(self) -> None: ...

    def tally(self, attempts, system) -> TrialEnd:
        return TrialEnd(objects_left=1, fates={"corn": "left"})


def test_a_trial_that_raises_a_safety_stop_is_a_failed_trial_in_every_rate() -> None:
    spec, settings = SPECS["transfer"], RunSettings(2, 0)
    failed = run_trial(spec, FaultyCell(), 0, "white", settings, StepTimes())
    assert failed.fault == "SafetyViolation: protective stop: the arm hit the table"
    assert not failed.success and failed.attempts == ()
    hit = grasped(steps=7, compute_ms=95.0)
    fine = TrialRecord(1, "white", None, 1, 0, False, (hit,), success=True)
    summary = summarise([failed, fine], spec)
    assert summary.success_rate == 0.5 and summary.n_trials == 2
    assert summary.faults == {"SafetyViolation": 1}


def steps(*ms: float) -> StepTimes:
    times = StepTimes()
    for m in ms:
        times.add(0.03, m / 1000, 0.001, m / 1000 + 0.001)
    return times


def test_a_resumed_runs_latency_covers_all_its_invocations(tmp_path) -> None:
    spec, out = SPECS["transfer"], tmp_path / "run.json"
    report = RunReport("transfer", "t", {"seed": 0}, {}, ("white",))
    report.executions.append(Execution("local", 1, 1, 0))
    hit = grasped(steps=7, compute_ms=95.0)
    first = TrialRecord(0, "white", None, 1, 0, False, (hit,))
    add_trial(spec, report, first, out, steps(100, 100))
    resumed = read_run(out)  # a new invocation
    resumed.executions.append(Execution("local", 1, 1, 0))
    add_trial(spec, resumed, replace(first, trial=1), out, steps(300))
    latency = read_run(out).latency
    assert latency == latency_of(resumed.step_counts)
    assert latency.loop_ms["p50"] == 101.0  # over 101, 101 and 301 ms: both invocations
    assert latency.loop_ms["p90"] == pytest.approx(261.0)
    assert latency.stage_ms["age"]["p50"] == 101.0


def test_a_test_split_run_records_its_seed_and_code(tmp_path) -> None:
    from decograsp.experiments.resume import resume_report

    settings = RunSettings(
        1, 0, split="test", loop=LoopConfig(perception="oracle", controller="scripted")
    )
    report = resume_report(tmp_path / "t.json", SPECS["transfer"], settings, ("white",))
    assert report.test_seed == 0 and report.source == ledger.measured_source()
    assert not report.seen and report.scored_at
    write_run(tmp_path / "t.json", report)
    assert Path(tmp_path / "t.json").is_file()
