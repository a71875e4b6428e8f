"""Calibrating from one image of the board (perception/calibrate.py, cameras/board_capture.py)."""

import json

import pytest
from PIL import Image
from typer.testing import CliRunner

from decograsp.cameras.board_capture import ImageSource, SimSource, capture
from decograsp.cli import app
from decograsp.objects.board import MarkerBoard
from decograsp.perception.calibrate import calibrate_from
from decograsp.perception.calibration import load_calibration

runner = CliRunner()


def test_calibrate_from_a_photo_matches_the_simulator(tmp_path) -> None:
    pytest.importorskip("cv2")
    board = MarkerBoard()
    shot = capture(SimSource(), board)
    sim = calibrate_from(shot, board, tmp_path / "sim.json")
    assert sim.truth_mm is not None and max(sim.truth_mm) < 5.0
    assert sim.seen.ids == board.ids and sim.path.is_file()
    photo = tmp_path / "board.png"
    Image.fromarray(shot.rgb).save(photo)
    real = calibrate_from(
        capture(ImageSource(photo, shot.intrinsics), board), board, tmp_path / "photo.json"
    )
    assert real.truth_mm is None  # a photo knows no exact camera
    assert real.report == sim.report
    k = shot.intrinsics
    (tmp_path / "k.json").write_text(
        json.dumps({f: getattr(k, f) for f in ("width", "height", "fx", "fy", "cx", "cy")})
    )
    out = tmp_path / "cli.json"
    args = ["calibrate", "--image", str(photo), "--out", str(out)]
    missing = runner.invoke(app, args)
    assert missing.exit_code == 2 and "--intrinsics" in missing.output
    result = runner.invoke(app, [*args, "--intrinsics", str(tmp_path / "k.json")])
    assert result.exit_code == 0, result.output
    assert "against the simulator" not in result.output and f"wrote {out}" in result.output
    assert load_calibration(out).T_table_camera.shape == (4, 4)
