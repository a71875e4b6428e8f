"""`run-real` end to end on fakes: the unchanged system.py loop, a dry run, no motion sent.

The RealSense fake serves frames rendered by the simulator (so the shipped Mask R-CNN sees
a real scene), the camera is placed by a calibration fitted from a rendered marker board,
and ur_rtde and the Compute Box are the faithful fakes of their documented behaviour.
"""

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from typer.testing import CliRunner

from decograsp.cameras.sim import SimCamera
from decograsp.cli import app
from decograsp.errors import CalibrationError, ConfigError, RobotError
from decograsp.experiments import specs
from decograsp.experiments.real import CellConfig, Drivers, cell_areas, run_real
from decograsp.experiments.settings import RealRunSettings
from decograsp.geometry import wrap_half_turn
from decograsp.loop.config import LoopConfig
from decograsp.objects.board import MarkerBoard
from decograsp.perception.calibration import calibrate_image, load_calibration, save_calibration
from decograsp.perception.mask_areas import FullMaskAreas, areas_for, areas_path, save_areas
from decograsp.perception.tracking.base import TrackerKind
from decograsp.robots.base import GRASP_Z, HOVER_Z
from decograsp.robots.units import BaseFromTable
from decograsp.sim import layouts
from decograsp.sim.scene import ROBOT_BASE_POS, ROBOT_BASE_YAW, SceneConfig
from decograsp.sim.world import SimWorld
from decograsp.types import ObjectPose
from fakes.compute_box import FakeComputeBox
from fakes.realsense import FakeRealSense
from fakes.ur_rtde import FakeUR

W, H = 640, 480  # a RealSense colour mode
TABLE_IN_BASE = (0.0, 0.42, 0.0, math.pi / 2)  # table frame in the robot base frame
CORN = ObjectPose(0.08, 0.05, 0.6)


@pytest.fixture(scope="module")
def cell(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Calibration, cell file and the rendered scene (corn on the white table)."""
    folder = tmp_path_factory.mktemp("cell")
    board = MarkerBoard()
    board_world = SimWorld(SceneConfig(width=W, height=H, board=board, roster=("corn",)))
    with SimCamera(board_world, segmentation=False) as camera:
        k = camera.model.intrinsics
        fitted, report, _ = calibrate_image(camera.read().rgb, board, k)
    calibration = save_calibration(folder / "calibration.json", fitted, report, board.as_json())
    x, y, z, yaw = TABLE_IN_BASE
    cell_file = folder / "cell.json"
    cell_file.write_text(
        json.dumps(
            {
                "table_in_base": {"x": x, "y": y, "z": z, "yaw_deg": math.degrees(yaw)},
                "home_q_deg": [0, -90, 90, -90, -90, 0],
            }
        )
    )
    world = SimWorld(SceneConfig(width=W, height=H))
    layouts.apply(
        world, layouts.single(world, np.random.default_rng(0), class_name="corn", pose=CORN)
    )
    with SimCamera(world, segmentation=False, depth=True) as camera:
        frame = camera.read()
    (corn,) = world.objects_on_table()
    return {
        "corn": corn.pose,
        "calibration": calibration,
        "cell": cell_file,
        "rgb": frame.rgb,
        "depth": frame.depth,
        "intrinsics": (k.fx, k.fy, k.cx, k.cy),
        "folder": folder,
    }


def drivers(cell: dict, **ur: object) -> tuple[Drivers, FakeUR, FakeRealSense]:
    frame = BaseFromTable.planar(*TABLE_IN_BASE)
    fake_ur = FakeUR(frame, start=(0.0, -0.2, HOVER_Z, 0.0), **ur)
    camera = FakeRealSense(
        script=["ok"] * 500,
        source=lambda: cell["rgb"],
        intrinsics=cell["intrinsics"],
        depth_source=lambda: cell["depth"],
    )
    return (
        Drivers(rtde=fake_ur.modules(), modbus=FakeComputeBox(), realsense=camera),
        fake_ur,
        camera,
    )


def settings(cell: dict, **kw: object) -> RealRunSettings:
    base = {
        "trials": 1,
        "seed": 0,
        "robot_ip": "ur",
        "gripper_ip": "box",
        "calibration": str(cell["calibration"]),
    }
    loop = {k: kw.pop(k) for k in list(kw) if k in LoopConfig.__dataclass_fields__}
    return RealRunSettings(**{**base, **kw}, loop=LoopConfig(**loop))  # type: ignore[arg-type]


@pytest.mark.parametrize("arm_filter", [False, True])
def test_dry_run_plans_a_grasp_on_the_object_and_sends_no_motion(
    cell: dict, arm_filter: bool
) -> None:
    fakes, fake_ur, camera = drivers(cell)
    prompts: list[str] = []
    out = cell["folder"] / f"transfer_{arm_filter}.json"
    paper = {"grasp_height": False, "landing": False, "memory": False}  # the paper's grasp
    report = run_real(
        specs.get("transfer"),
        settings(cell, arm_filter=arm_filter, **paper),
        CellConfig.load(cell["cell"]),
        out,
        prompts.append,
        fakes,
    )
    assert prompts == ["trial 1/1: " + specs.get("transfer").title + " (object: corn)"]
    trial = report.trials[0]
    attempt = trial.attempts[0]
    assert attempt.target_class == "corn" and attempt.outcome == "missed"  # no grip
    motions = list(trial.planned_motions or ())
    grip = motions.index("gripper grip")
    descent = json.loads(motions[grip - 1].split(" v=")[0].removeprefix("moveL "))
    x, y, z, yaw = BaseFromTable.planar(*TABLE_IN_BASE).table_pose(descent)
    # The planned grasp: on the corn (its body is 5 cm across; the policy triggers within
    # about 2 cm of the centre, and the closing jaws centre the object), jaws across its
    # long axis (tool yaw = object theta, modulo a half turn), at the grasp height.
    corn = cell["corn"]
    assert math.hypot(x - corn.x, y - corn.y) < 0.025
    assert z == pytest.approx(GRASP_Z)
    assert abs(wrap_half_turn(yaw - corn.theta)) < math.radians(10)  # the env's yaw convention
    sent = {"moveL", "moveJ", "RTDEControlInterface", "setWatchdog"}
    assert not sent & set(fake_ur.calls)  # a dry run never takes control of the arm
    assert camera.stopped and json.loads(out.read_text())["n_trials"] == 1


def test_with_the_grasp_planner_the_real_cell_streams_depth_and_grips_at_mid_height(
    cell: dict,
) -> None:
    from decograsp.objects.catalog import get_class

    fakes, _, camera = drivers(cell)
    on = {"grasp_height": True, "landing": True, "memory": True}
    report = run_real(
        specs.get("transfer"),
        settings(cell, **on),
        CellConfig.load(cell["cell"]),
        cell["folder"] / "transfer_planned.json",
        lambda _: None,
        fakes,
    )
    assert camera.depth_size is not None  # depth was streamed for the planner
    motions = list(report.trials[0].planned_motions or ())
    descent = json.loads(motions[motions.index("gripper grip") - 1].split(" v=")[0][6:])
    z = BaseFromTable.planar(*TABLE_IN_BASE).table_pose(descent)[2]
    top = get_class("corn").bounds()[2]  # measured through the fake SDK's 1 mm counts
    assert z == pytest.approx(max(GRASP_Z, top / 2), abs=0.003)


def test_with_the_template_tracker_the_real_cell_streams_its_steps_and_grips_on_the_object(
    cell: dict,
) -> None:
    fakes, fake_ur, _ = drivers(cell)
    paper = {"grasp_height": False, "landing": False, "memory": False}
    out = cell["folder"] / "transfer_template.json"
    report = run_real(
        specs.get("transfer"),
        settings(cell, tracker=TrackerKind.template, **paper),
        CellConfig.load(cell["cell"]),
        out,
        lambda _: None,
        fakes,
    )
    motions = list(report.trials[0].planned_motions or ())
    grip = motions.index("gripper grip")
    assert any(m.startswith("speedL") for m in motions[:grip])  # the steps were streamed
    # carried down and closed: the lift starts where the close left the TCP, on the corn
    lift = json.loads(motions[grip + 1].split(" v=")[0].removeprefix("moveL "))
    x, y, _, _ = BaseFromTable.planar(*TABLE_IN_BASE).table_pose(lift)
    corn = cell["corn"]
    assert math.hypot(x - corn.x, y - corn.y) < 0.025
    assert not {"moveL", "speedL", "RTDEControlInterface"} & set(fake_ur.calls)  # dry run
    assert json.loads(out.read_text())["settings"]["loop"]["tracker"] == "template"


def test_the_cell_file_places_the_arm_twin_where_the_base_is() -> None:
    # the simulated cell's geometry, written as a cell file would hold it
    cell = CellConfig((-0.42, 0.0, 0.0, math.pi / 2), (0.0,) * 6)
    (x, y, z), yaw = cell.base_in_table
    assert (x, y, z) == pytest.approx(ROBOT_BASE_POS, abs=1e-12)
    assert yaw == pytest.approx(ROBOT_BASE_YAW)
    # and in general: the base origin maps to the table point base_in_table names
    other = CellConfig(TABLE_IN_BASE, (0.0,) * 6)
    pos, _ = other.base_in_table
    R, t = np.array(other.base_from_table.rotation), np.array(other.base_from_table.translation)
    assert R @ np.array(pos) + t == pytest.approx(np.zeros(3), abs=1e-12)


@pytest.mark.slow
def test_a_fault_stops_the_run_counts_its_trial_as_failed_and_resumes_after_it(cell: dict) -> None:
    out = cell["folder"] / "resumed.json"
    cfg = CellConfig.load(cell["cell"])
    protocol = specs.get("transfer")
    fakes, fake_ur, _ = drivers(cell)

    def prompt(message: str) -> None:
        if message.startswith("trial 2/"):
            fake_ur.protective = True  # a protective stop as the second trial starts

    with pytest.raises(RobotError, match="protective"):
        run_real(protocol, settings(cell, trials=3), cfg, out, prompt, fakes)
    done = json.loads(out.read_text())
    assert done["n_trials"] == 2  # the finished trial is kept, the faulted one recorded
    faulted = done["trials"][1]
    assert "protective" in faulted["fault"] and not faulted["success"]
    assert done["success_rate"] <= 0.5  # a failed trial in the rate, not left out
    fakes, _, _ = drivers(cell)  # the operator recovered the arm
    prompts: list[str] = []
    report = run_real(protocol, settings(cell, trials=3), cfg, out, prompts.append, fakes)
    assert [p.split(":")[0] for p in prompts] == ["trial 3/3"]  # resumed, not restarted
    assert [t.trial for t in report.trials] == [0, 1, 2]
    assert report.trials[2].objects == 1  # perception saw the corn


def test_refusals_before_any_motion(cell: dict, tmp_path: Path) -> None:
    cfg = CellConfig.load(cell["cell"])
    fakes, fake_ur, _ = drivers(cell)
    with pytest.raises(ConfigError, match="disturbance_q_deg"):
        run_real(specs.get("disturbance"), settings(cell), cfg, tmp_path / "d.json", print, fakes)
    fakes = Drivers(
        rtde=fakes.rtde,
        modbus=fakes.modbus,
        realsense=FakeRealSense(width=1280, height=720, intrinsics=(900, 900, 640, 360)),
    )
    with pytest.raises(CalibrationError, match="calibrate again in this mode"):
        run_real(specs.get("transfer"), settings(cell), cfg, tmp_path / "t.json", print, fakes)
    assert "moveL" not in fake_ur.calls
    bad = tmp_path / "cell.json"
    bad.write_text('{"table_in_base": {"x": 0}}')
    with pytest.raises(ConfigError, match="not a valid cell file"):
        CellConfig.load(bad)


def test_run_real_cli_needs_its_files_and_says_so(cell: dict, tmp_path: Path) -> None:
    result = CliRunner().invoke(
        app,
        [
            "run-real",
            "transfer",
            "--robot-ip",
            "ur",
            "--gripper-ip",
            "box",
            "--calibration",
            str(tmp_path / "missing.json"),
            "--cell",
            str(cell["cell"]),
            "--json",
            str(tmp_path / "r.json"),
            "--yes",
        ],
    )
    assert result.exit_code == 2 and "no such calibration file" in result.output


def test_the_real_cell_takes_its_areas_from_beside_the_calibration(cell: dict) -> None:
    camera = SimpleNamespace(model=load_calibration(cell["calibration"]))
    computed = cell_areas(settings(cell), camera)  # no file yet: computed for the camera
    assert computed.pixels == areas_for(camera.model).pixels
    corn = computed.of("corn")
    edited = FullMaskAreas(W, H, {**computed.pixels, "corn": 2 * corn})  # an operator's edit
    path = save_areas(areas_path(cell["calibration"]), edited)
    try:
        assert cell_areas(settings(cell), camera).of("corn") == 2 * corn
    finally:
        path.unlink()


def test_a_dry_run_is_recorded_for_rerun(cell: dict) -> None:
    pytest.importorskip("rerun")
    from rerun.chunk import RrdReader

    from decograsp.view.rerun_view import RerunView

    fakes, _, _ = drivers(cell)
    record = cell["folder"] / "transfer.rrd"
    with RerunView(record=record) as view:
        report = run_real(
            specs.get("transfer"),
            settings(cell),
            CellConfig.load(cell["cell"]),
            cell["folder"] / "transfer_recorded.json",
            lambda _: None,
            fakes,
            view=view,
        )
    chunks = list(RrdReader(record).stream().collect().stream())
    paths = {c.entity_path for c in chunks}
    assert {"/camera/image", "/camera/target", "/table/tcp", "/policy/trigger"} <= paths
    lines = [
        t
        for c in chunks
        if c.entity_path == "/attempts"
        for row in c.to_record_batch().column("TextLog:text").to_pylist()
        for t in row
    ]
    (attempt,) = report.trials[0].attempts
    assert lines == [f"corn: {attempt.outcome} after {attempt.steps} steps"]
