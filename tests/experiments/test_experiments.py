"""Each experiment protocol, one trial, through the CLI (oracle perception, scripted control).

The shipped models run the same protocols in tests/test_shipped_system.py; here the point is
the protocol machinery: scenes, disturbance, ordering, records, summaries and resume.
"""

import json
import shutil
from dataclasses import replace
from pathlib import Path

import pytest
from typer.testing import CliRunner

from builders import attempt, grasped
from decograsp.cli import app
from decograsp.experiments.records import TrialRecord
from decograsp.experiments.scoring import summarise
from decograsp.experiments.specs import SPECS
from decograsp.splits import job_seed
from decograsp.types import Fate

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[2]


def run(name: str, out, *extra: str, seed: int = 3):
    args = ["experiment", name, "--trials", "1", "--seed", str(seed), "--json", str(out)]
    result = runner.invoke(
        app, [*args, "--perception", "oracle", "--controller", "scripted", *extra]
    )
    assert result.exit_code == 0, result.output
    return json.loads(out.read_text())


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SPECS))
def test_each_protocol_runs_one_trial_and_records_it(name, tmp_path) -> None:
    report = run(name, tmp_path / f"{name}.json")
    protocol = SPECS[name]
    expected = len(protocol.backgrounds) * max(1, len(protocol.speeds))
    assert report["n_trials"] == len(report["trials"]) == expected
    for key in ("success_rate", "grasp_success", "settings", "paper", "loop_ms"):
        assert key in report
    assert report["settings"]["seed"] == 3 and report["split"] == "dev"
    trial = report["trials"][0]
    assert trial["layout_seed"] == job_seed("dev", 3, 0) and trial["attempts"]
    # Every object of every trial has one fate, and the removed ones are the attempts'.
    for t in report["trials"]:
        assert len(t["fates"]) == t["objects"] and set(t["fates"].values()) <= set(Fate)
        removed = {n for a in t["attempts"] for n in a["removed"]}
        assert removed == {n for n, f in t["fates"].items() if Fate(f).removed}
        assert t["sim_seconds"] > 0
    assert report["picks_per_hour"] >= 0 and report["sim_seconds"] > 0
    if protocol.task == "clear":
        assert report["cleared"][0] == sum(
            all(Fate(f).removed for f in t["fates"].values()) for t in report["trials"]
        )
    if protocol.disturb_at_step is not None:
        assert report["n_disturbed"] == 1 and trial["disturbed"]
    if protocol.speeds:
        assert set(report["per_speed"]) == {f"{v:.2f}" for v in protocol.speeds}


def test_a_finished_run_resumes_without_rerunning_and_refuses_other_settings(tmp_path) -> None:
    out = tmp_path / "t.json"
    first = run("transfer", out)
    again = run("transfer", out)
    assert again["trials"] == first["trials"]
    clash = runner.invoke(
        app,
        ["experiment", "transfer", "--trials", "2", "--json", str(out), "--perception", "oracle"],
    )
    assert clash.exit_code == 2 and "different run" in clash.output


def test_a_run_file_from_before_a_setting_existed_resumes_as_what_it_ran(tmp_path) -> None:
    out = tmp_path / "t.json"
    first = run("transfer", out)
    record = json.loads(out.read_text())
    settings = record["settings"]  # as files kept it before the loop's own LoopConfig
    record["settings"] = {**{k: v for k, v in settings.items() if k != "loop"}, **settings["loop"]}
    del record["settings"]["tracker"]  # its default then and now
    out.write_text(json.dumps(record))
    assert run("transfer", out)["trials"] == first["trials"]
    del record["settings"]["landing"]  # it ran without the landing check, on by default now
    out.write_text(json.dumps(record))
    args = ["--trials", "1", "--seed", "3", "--perception", "oracle", "--controller", "scripted"]
    clash = runner.invoke(app, ["experiment", "transfer", *args, "--json", str(out)])
    assert clash.exit_code == 2 and "different run" in clash.output


def test_a_run_refuses_to_resume_with_other_model_weights(tmp_path) -> None:
    out = tmp_path / "t.json"
    args = ["experiment", "transfer", "--trials", "1", "--seed", "3", "--json", str(out)]
    policy = [*args, "--perception", "oracle"]  # the shipped policy, no segmenter
    assert runner.invoke(app, policy).exit_code == 0
    record = json.loads(out.read_text())
    shipped = json.loads((ROOT / "models/policy/config.json").read_text())["sha256"]
    assert record["models"] == {"policy": shipped}
    for models in ({"policy": "0" * 64}, None):  # other weights; a file from before the record
        out.write_text(json.dumps({**record, "models": models}))
        clash = runner.invoke(app, policy)
        assert clash.exit_code == 2 and "other model weights" in clash.output
        assert json.loads(out.read_text())["models"] == models  # the file is left as it was
    # Nothing to mix without models: an old oracle + scripted file resumes.
    scripted = tmp_path / "s.json"
    first = run("transfer", scripted)
    assert first["models"] == {}
    scripted.write_text(json.dumps({**first, "models": None}))
    assert run("transfer", scripted)["trials"] == first["trials"]


def test_unknown_experiment_is_a_clear_error() -> None:
    result = runner.invoke(app, ["experiment", "juggling"])
    assert result.exit_code == 2 and "unknown experiment" in result.output


@pytest.mark.slow
def test_the_report_builds_from_saved_runs(tmp_path) -> None:
    run("transfer", tmp_path / "transfer.json")
    run("clutter", tmp_path / "clutter_oracle.json")
    run("moving", tmp_path / "moving.json", "--latency-ms", "100")
    # The same transfer trial relabelled as a run of the shipped models, to check the
    # targets table (the report judges only Mask R-CNN + policy runs against targets).
    shipped = json.loads((tmp_path / "transfer.json").read_text())
    shipped["settings"]["loop"].update(perception="maskrcnn", controller="policy")
    (tmp_path / "transfer_shipped.json").write_text(json.dumps(shipped))
    (tmp_path / "notes.json").write_text("[1, 2]")  # not a run: ignored
    result = runner.invoke(app, ["experiments", "report", str(tmp_path)])
    assert result.exit_code == 0, result.output
    text = (tmp_path / "REPORT.md").read_text()
    variant = "oracle + scripted, aimed grasp, depth height + landing check + failure memory"
    assert f"| transfer (`transfer`) | {variant} + tray | dev | - | 1 |" in text  # the defaults
    assert "## Definitions" in text and "`grasp_success`: grasps that lifted" in text
    fates = json.loads((tmp_path / "clutter_oracle.json").read_text())["fates"]
    row = next(line for line in text.splitlines() if line.startswith("| clutter_oracle | "))
    assert (
        row
        == f"| clutter_oracle | {sum(fates.values())} | "
        + " | ".join(str(fates[f]) for f in Fate)
        + " |"
    )
    assert "speed m/s" in text and "0.10" in text
    assert (tmp_path / "moving_success.png").stat().st_size > 1000
    # Table I: the clutter run of another variant has its own row, without the paper's.
    dense = next(
        line for line in text.splitlines() if line.startswith("| dense (`clutter_oracle`)")
    )
    grasps = json.loads((tmp_path / "clutter_oracle.json").read_text())["trials"][0]
    assert f"({grasps['grasps_succeeded']}/{grasps['grasp_attempts']})" in dense
    assert dense.endswith("| - |")
    verdict = "met" if shipped["success_rate"] == 1.0 else "**missed**"
    target = next(line for line in text.splitlines() if line.startswith("| `transfer_shipped`"))
    assert "| success_rate >= 100.0 % |" in target and target.endswith(f"| {verdict} |")
    n, k = shipped["n_trials"], round(shipped["success_rate"] * shipped["n_trials"])
    assert f"% ({k}/{n}) |" in target  # every rate with its denominator
    median = shipped["loop_ms"]["p50"]
    assert f"| `transfer_shipped` | loop latency p50 <= 150 ms | {median} ms | " in text
    assert "| run | loop | perception | policy | frame | pass | age |" in text
    assert "## Attempt outcomes" in text
    missing = runner.invoke(app, ["experiments", "run", "--out", str(tmp_path)])
    assert missing.exit_code == 2 and "--all" in missing.output


def test_summary_rates_print_like_the_counts_they_come_from() -> None:
    from decograsp.experiments.breakdown import pct as _pct

    hit = grasped("a")
    miss = replace(hit, outcome="missed", success=False, lifted=(), removed=())
    trial = TrialRecord(0, "brown", None, 121, 1, False, (hit,) * 119 + (miss,) * 2)
    summary = summarise([trial], SPECS["clutter"])
    # 119/121 = 98.35 %: four decimals (0.9835) would print as 98.4 % beside a 98.3 % count.
    assert _pct(summary.grasp_success) == _pct(119 / 121) == "98.3 %"
    assert summary.grasps == (119, 121)


def test_the_split_and_the_table_colour_are_chosen_and_recorded(tmp_path) -> None:
    # A fresh folder's ledger has no test seed taken: the first is 0.
    report = run(
        "transfer", tmp_path / "t.json", "--split", "test", "--background", "0.2,0.3,0.4", seed=0
    )
    assert report["split"] == "test" and report["backgrounds"] == ["0.2,0.3,0.4"]
    assert report["test_seed"] == 0 and report["source"] and not report["seen"]
    trial = report["trials"][0]
    assert trial["background"] == "0.2,0.3,0.4" and trial["layout_seed"] == job_seed("test", 0, 0)
    out = tmp_path / "bad.json"
    bad = runner.invoke(
        app, ["experiment", "clutter", "--background", "purple", "--json", str(out)]
    )
    assert bad.exit_code == 2 and "unknown colour 'purple'" in bad.output and not out.exists()
    assert len(bad.output.strip().splitlines()) == 1


@pytest.mark.slow
def test_moving_runs_at_the_speeds_asked_for_and_resumes_only_at_those(tmp_path) -> None:
    out = tmp_path / "m.json"
    report = run("moving", out, "--speeds", "0.03,0.07", "--latency-ms", "100")
    assert report["speeds"] == [0.03, 0.07] and len(report["trials"]) == 2
    assert set(report["per_speed"]) == {"0.03", "0.07"}
    args = ["experiment", "moving", "--trials", "1", "--seed", "3", "--json", str(out)]
    args += ["--perception", "oracle", "--controller", "scripted", "--latency-ms", "100"]
    clash = runner.invoke(app, [*args, "--speeds", "0.05"])
    assert clash.exit_code == 2 and "different run" in clash.output
    clash = runner.invoke(app, args)  # the protocol's own speeds are another run too
    assert clash.exit_code == 2 and "different run" in clash.output


@pytest.mark.parametrize(
    ("name", "speeds", "message"),
    [
        ("transfer", "0.05", "moving only"),
        ("moving", "fast", "m/s values"),
        ("moving", "0.05,0.9", "distinct values in [0, 0.5]"),
        ("moving", "0.05,0.05", "distinct values"),
    ],
)
def test_bad_speeds_are_refused_before_anything_runs(name, speeds, message, tmp_path) -> None:
    out = tmp_path / "x.json"
    result = runner.invoke(app, ["experiment", name, "--speeds", speeds, "--json", str(out)])
    assert result.exit_code == 2 and message in result.output and not out.exists()


def test_semantic_success_counts_named_targets_never_found_as_missed() -> None:
    outcomes = ["grasped"] * 9 + ["missed", "nothing to grasp", "nothing to grasp"]
    attempts = tuple(attempt("lemon", o) for o in outcomes)  # no ground truth
    summary = summarise([TrialRecord(0, "white", None, 12, 3, False, attempts)], SPECS["semantic"])
    assert summary.grasp_success == 0.9  # 9 of the 10 grasps made
    assert summary.named_targets == (9, 12) and summary.named_success == 0.75


def test_the_committed_report_is_rebuilt_exactly_from_its_jsons(tmp_path) -> None:
    from decograsp.experiments.report import REPORT, build_report
    from decograsp.experiments.seed_table import SEED_TABLE

    results = Path(__file__).resolve().parents[2] / "docs" / "results"
    for folder in (results, results / "history" / "test-seed-0"):
        if not (folder / REPORT).is_file():
            continue  # a report still being scored has no REPORT.md yet
        copy = tmp_path / folder.name
        shutil.copytree(folder, copy)
        (copy / REPORT).unlink()
        build_report(copy)
        assert (copy / REPORT).read_text() == (folder / REPORT).read_text()
        if (folder / SEED_TABLE).is_file():
            assert (copy / SEED_TABLE).read_text() == (folder / SEED_TABLE).read_text()
