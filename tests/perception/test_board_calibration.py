"""Calibrating from one image of the board (perception/board_calibration.py, board_capture)."""

import json

import pytest
from PIL import Image
from typer.testing import CliRunner

from decograsp.cameras.board_capture import ImageSource, SimSource, capture
from decograsp.cli import app
from decograsp.errors import ConfigError
from decograsp.objects.board import DICTIONARIES, MarkerBoard
from decograsp.perception.board_calibration import calibrate_from
from decograsp.perception.calibration import intrinsics_from_json, load_calibration
from decograsp.perception.mask_areas import areas_for, areas_path, load_areas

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
    camera = load_calibration(out)
    assert camera.T_table_camera.shape == (4, 4)
    # Beside it, the full-mask areas of the fitted camera: those of the exact one to 2 %.
    areas = load_areas(areas_path(out), camera)
    assert f"wrote {out} and {areas_path(out)}" in result.output
    exact = areas_for(shot.truth)
    for name in ("corn", "milk_carton", "orange"):
        assert areas.of(name) == pytest.approx(exact.of(name), rel=0.02), name


def test_an_unknown_aruco_dictionary_is_refused_where_the_board_is_made() -> None:
    with pytest.raises(ConfigError, match=r"unknown ArUco dictionary 'DICT_FOO': one of .*"):
        MarkerBoard(dictionary="DICT_FOO")
    with pytest.raises(ConfigError, match="DICT_4X4_50, DICT_4X4_100") as e:
        MarkerBoard.from_json({"dictionary": "DICT_9X9_5"})
    assert "DICT_APRILTAG_36h11" in str(e.value)
    with pytest.raises(ConfigError, match="do not fit DICT_4X4_50, which has 50 markers"):
        MarkerBoard(first_id=40)
    for fields, match in (
        ({"rows": "3"}, "rows '3'"),
        ({"marker_size": float("nan")}, "marker_size nan"),
        ({"pitch": [0.2]}, "pitch"),
        ({"dictionary": 4}, "unknown ArUco dictionary 4"),
    ):
        with pytest.raises(ConfigError, match=match):
            MarkerBoard.from_json(fields)
    with pytest.raises(ConfigError, match="JSON object"):
        MarkerBoard.from_json([1])  # type: ignore[arg-type]
    pytest.importorskip("cv2")
    board = MarkerBoard(dictionary="dict_apriltag_36H11")  # OpenCV's own spellings vary
    assert board.aruco_dictionary().bytesList.shape[0] == DICTIONARIES["DICT_APRILTAG_36h11"]


def test_intrinsics_no_camera_has_are_refused() -> None:
    good = {"width": 640, "height": 480, "fx": 600.0, "fy": 600.0, "cx": 320.0, "cy": 240.0}
    assert intrinsics_from_json(good).fx == 600.0
    for change, match in (
        ({"fx": -1.0}, "fx -1.0: a focal length above 0"),
        ({"cy": float("nan")}, "cy nan"),
        ({"width": 5}, "width 5"),
        ({"height": 480.5}, "height 480.5"),
        ({"skew": 0.0}, "exactly width, height"),
    ):
        with pytest.raises(ConfigError, match=match):
            intrinsics_from_json({**good, **change})
