"""The loop recorded for Rerun, and read back with Rerun's own loader."""

import json
import sys

import pytest
from typer.testing import CliRunner

from decograsp.cli import app
from decograsp.errors import ConfigError, MissingDependency

runner = CliRunner()
rr = pytest.importorskip("rerun")  # the viz extra; the test extra installs it


def _entities(path) -> dict[str, list]:
    """Entity path -> its chunks, from the file, through rerun's RRD reader."""
    from rerun.chunk import RrdReader

    out: dict[str, list] = {}
    for chunk in RrdReader(path).stream().collect().stream():
        out.setdefault(chunk.entity_path, []).append(chunk)
    return out


def _column(chunks: list, name: str) -> list:
    return [v for c in chunks for v in c.to_record_batch().column(name).to_pylist()]


@pytest.mark.slow
def test_a_demo_recording_holds_every_look_choice_step_and_attempt(tmp_path) -> None:
    record = tmp_path / "demo.rrd"
    args = ["demo", "--objects", "2", "--seed", "1", "--out", str(tmp_path), "--gif-size", "32"]
    result = runner.invoke(app, [*args, "--record", str(record)])
    assert result.exit_code == 0, result.output
    assert record.is_file() and not (tmp_path / "demo.rrd.partial").exists()
    summary = json.loads((tmp_path / "summary.json").read_text())
    entities = _entities(record)
    for path in (
        "/camera/image",
        "/camera/masks",
        "/camera/detections",
        "/camera/axes",
        "/camera/target",
        "/table/tcp",
        "/table/tracked",
        "/table/target",
        "/policy/action/x",
        "/policy/action/theta",
        "/policy/trigger",
        "/attempts",
    ):
        assert path in entities, path
    lines = [t for row in _column(entities["/attempts"], "TextLog:text") for t in row]
    # One line per attempt, in order, with its outcome; then the look that found nothing.
    assert lines[-1] == "nothing to grasp"
    for line, attempt in zip(lines[:-1], summary["attempts"], strict=True):
        assert attempt["target_class"] in line and attempt["outcome"] in line
    fired = [v for row in _column(entities["/policy/trigger"], "Scalars:scalars") for v in row]
    assert sum(fired) == sum(a["outcome"] in ("grasped", "missed") for a in summary["attempts"])
    steps = sum(a["steps"] for a in summary["attempts"])
    assert len(fired) == steps  # one row per control step
    images = sum(c.num_rows for c in entities["/camera/image"])
    assert images >= steps  # a frame per step, and the looks that chose


def test_without_rerun_one_line_says_how_to_install_it(tmp_path, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "rerun", None)
    result = runner.invoke(
        app, ["demo", "--objects", "1", "--out", str(tmp_path), "--record", str(tmp_path / "a.rrd")]
    )
    assert result.exit_code != 0
    assert "pip install 'decograsp[viz]'" in result.output
    from decograsp.view.rerun_view import RerunView

    with pytest.raises(MissingDependency, match="viz"):
        RerunView(record=tmp_path / "b.rrd")


def test_a_recording_is_an_rrd_file_and_watches_one_loop(tmp_path, monkeypatch) -> None:
    from decograsp.view.rerun_view import RerunView

    for name in ("DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(name, raising=False)
    with pytest.raises(ConfigError, match="needs a display"):
        RerunView(live=True)
    with pytest.raises(ConfigError, match=r"ends in \.rrd"):
        RerunView(record=tmp_path / "a.gif")
    with pytest.raises(ConfigError, match=r"a viewer \(live\) or a file"):
        RerunView()
    result = runner.invoke(
        app,
        ["experiment", "transfer", "--workers", "2", "--record", str(tmp_path / "t.rrd")],
    )
    assert result.exit_code != 0 and "--workers 1" in result.output
    assert not (tmp_path / "t.rrd").exists()
