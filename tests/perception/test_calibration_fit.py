"""Table calibration from an ArUco board, checked against the simulator's exact camera."""

import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from typer.testing import CliRunner

from decograsp.cameras.sim import SimCamera
from decograsp.cli import app
from decograsp.errors import CalibrationError, ConfigError
from decograsp.objects.board import MarkerBoard
from decograsp.perception.board import find_board
from decograsp.perception.calibration import (
    calibrate_image,
    fit_camera,
    load_calibration,
    mapping_difference_mm,
    save_calibration,
)
from decograsp.sim.scene import CAMERA_NAME, SceneConfig
from decograsp.sim.world import SimWorld

runner = CliRunner()


def board_view(
    board: MarkerBoard, shift: tuple[float, float, float] = (0, 0, 0), tilt_deg: float = 0.0
) -> tuple[np.ndarray, SimCamera]:
    """Render ``board`` on the simulated table, with the camera moved and tilted."""
    world = SimWorld(SceneConfig(board=board, roster=("corn",)))
    m = world.model
    cam = m.camera(CAMERA_NAME).id
    m.cam_pos[cam] += shift
    tilt = np.zeros(4)
    mujoco.mju_axisAngle2Quat(tilt, np.array([1.0, 0.6, 0.2]) / 1.18, math.radians(tilt_deg))
    q = np.zeros(4)
    mujoco.mju_mulQuat(q, m.cam_quat[cam].copy(), tilt)
    m.cam_quat[cam] = q
    mujoco.mj_forward(m, world.data)
    camera = SimCamera(world, segmentation=False)
    return camera.read().rgb, camera


def test_a_moved_and_tilted_camera_is_recovered_within_1_mm() -> None:
    board = MarkerBoard()
    rgb, camera = board_view(board, shift=(0.03, -0.02, 0.04), tilt_deg=2.5)
    truth = camera.model
    k = truth.intrinsics
    fitted, report, seen = calibrate_image(rgb, board, k)
    assert len(seen.ids) >= 10 and report.rms_px < 0.5
    assert report.camera_height_m == pytest.approx(truth.T_table_camera[2, 3], abs=1e-3)
    for z in (0.0, 0.03, 0.08):  # the table and objects' mid-heights
        assert mapping_difference_mm(fitted, truth, k.width, k.height, z) <= 1.0
    # The nominal (unmoved) camera is several mm off: the test can tell a fit from none.
    nominal = SimCamera(SimWorld(SceneConfig(roster=("corn",))), segmentation=False).model
    assert mapping_difference_mm(nominal, truth, k.width, k.height) > 10.0


def test_untrustworthy_fits_are_refused() -> None:
    board = MarkerBoard()
    rgb, camera = board_view(board)
    k = camera.model.intrinsics
    seen = find_board(rgb, board)
    with pytest.raises(CalibrationError, match="only 8 corners"):
        fit_camera(seen.pixels[:8], seen.table[:8], k)
    row = MarkerBoard(columns=4, rows=1)  # one row of markers: nearly a line
    rgb_row, _ = board_view(row)
    seen_row = find_board(rgb_row, row)
    with pytest.raises(CalibrationError, match="nearly on a line"):
        fit_camera(seen_row.pixels, seen_row.table, k)
    noisy = seen.pixels + np.random.default_rng(0).normal(0, 3.0, seen.pixels.shape)
    with pytest.raises(CalibrationError, match="reprojection error"):
        fit_camera(noisy, seen.table, k)
    bad = seen.pixels.copy()
    bad[0, 0] = np.nan
    with pytest.raises(CalibrationError, match="non-finite"):
        fit_camera(bad, seen.table, k)
    with pytest.raises(CalibrationError, match="intrinsics are for"):
        calibrate_image(rgb[:400], board, k)


def test_markers_of_another_board_are_ignored_not_used() -> None:
    other = MarkerBoard(first_id=20)
    rgb, camera = board_view(other)
    seen = find_board(rgb, MarkerBoard())
    assert seen.ids == () and seen.foreign_ids == other.ids
    with pytest.raises(CalibrationError, match="only 0 corners"):
        calibrate_image(rgb, MarkerBoard(), camera.model.intrinsics)


def test_calibration_file_round_trip_and_refusals(tmp_path: Path) -> None:
    board = MarkerBoard()
    rgb, camera = board_view(board, shift=(0.01, 0.0, 0.0))
    k = camera.model.intrinsics
    fitted, report, _ = calibrate_image(rgb, board, k)
    path = save_calibration(tmp_path / "cal.json", fitted, report, board.as_json())
    loaded = load_calibration(path, k)
    assert np.allclose(loaded.T_table_camera, fitted.T_table_camera)
    assert loaded.intrinsics == k
    with pytest.raises(CalibrationError, match="no such calibration file"):
        load_calibration(tmp_path / "missing.json")
    truncated = tmp_path / "truncated.json"
    truncated.write_text(path.read_text()[:100])
    with pytest.raises(CalibrationError, match="not a valid calibration file"):
        load_calibration(truncated)
    other = type(k)(640, 480, 600.0, 600.0, 319.5, 239.5)
    with pytest.raises(CalibrationError, match="calibrate again in this mode"):
        load_calibration(path, other)
    d = json.loads(path.read_text())
    d["T_table_camera"][0][0] = 2.0
    sheared = tmp_path / "sheared.json"
    sheared.write_text(json.dumps(d))
    with pytest.raises(CalibrationError, match="not a rigid transform"):
        load_calibration(sheared)


def test_board_layout_checks_and_json_round_trip() -> None:
    board = MarkerBoard(columns=3, rows=2, centre=(0.05, -0.02))
    assert MarkerBoard.from_json(json.loads(json.dumps(board.as_json()))) == board
    corners = board.corners()
    assert set(corners) == set(board.ids) and corners[0].shape == (4, 2)
    tl = corners[0][0]  # top-left marker's top-left corner: smallest x, largest y
    assert tl[0] == pytest.approx(0.05 - 0.16 - 0.03) and tl[1] == pytest.approx(
        -0.02 + 0.08 + 0.03
    )
    with pytest.raises(ConfigError, match="no white margin"):
        MarkerBoard(marker_size=0.12)
    with pytest.raises(ConfigError, match="at least 4 markers"):
        MarkerBoard(columns=1, rows=3)
    with pytest.raises(ConfigError, match="unknown marker board fields"):
        MarkerBoard.from_json({"colums": 3})


def test_calibrate_cli_on_the_simulator(tmp_path: Path) -> None:
    out = tmp_path / "cal.json"
    result = runner.invoke(app, ["calibrate", "--sim", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "against the simulator's exact camera" in result.output
    assert load_calibration(out).T_table_camera.shape == (4, 4)
    png = tmp_path / "board.png"
    result = runner.invoke(app, ["calibrate", "--print-board", str(png)])
    assert result.exit_code == 0 and png.stat().st_size > 1000
    result = runner.invoke(app, ["calibrate", "--sim", "--realsense"])
    assert result.exit_code == 2 and "exactly one of" in result.output
    bad = tmp_path / "board.json"
    bad.write_text("{not json")
    result = runner.invoke(app, ["calibrate", "--sim", "--board", str(bad)])
    assert result.exit_code == 2 and "--board" in result.output
