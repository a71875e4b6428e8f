"""Run an experiment protocol on a real UR5 + RG2 + RealSense cell (``decograsp run-real``).

The loop is :class:`~decograsp.loop.system.GraspingSystem`, unchanged; only its parts differ
from the simulated runner's: a :class:`~decograsp.cameras.realsense.RealSenseCamera`
placed by the table calibration, Mask R-CNN detections, and a
:class:`~decograsp.robots.ur5_rtde.UR5Robot` with its RG2, which is a **dry run** unless
``execute`` is set (every motion is planned and logged, none is sent).

What the simulator does by itself, the operator does here: each trial starts when the
operator has set the scene the protocol describes and confirmed it. A grasp succeeds when
the RG2 reports an object gripped after the lift; the objects left at the end of a
clearing trial are what perception sees from home. A robot fault (protective stop, lost
connection, missed deadline) ends the run at once: the finished trials are already saved,
and the same command resumes at the interrupted trial once the operator has recovered
the arm.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from decograsp.cameras.realsense import RealSenseCamera
from decograsp.errors import ConfigError
from decograsp.experiments.records import RunReport
from decograsp.experiments.resume import resume_report
from decograsp.experiments.runner import TrialEnd, TrialStart, run_trials
from decograsp.experiments.settings import RealRunSettings
from decograsp.experiments.specs import ExperimentSpec, Task
from decograsp.loop.build import load_perception, needs_depth
from decograsp.loop.passes import ThreadedPasses
from decograsp.loop.system import GraspingSystem
from decograsp.loop.view import LoopView
from decograsp.perception.arm_filter import ArmFilter
from decograsp.perception.arm_silhouette import ArmSilhouette
from decograsp.perception.calibration import load_calibration
from decograsp.perception.depth import DepthFilter
from decograsp.perception.detect import SegmenterDetector
from decograsp.perception.mask_areas import FullMaskAreas, areas_for, areas_path, load_areas
from decograsp.policy.checkpoint import load_controller
from decograsp.robots.rg2 import RG2Gripper
from decograsp.robots.units import BaseFromTable
from decograsp.robots.ur5_rtde import UR5Robot
from decograsp.splits import trial_seed
from decograsp.types import Attempt, Detection


@dataclass(frozen=True)
class CellConfig:
    """The robot side of a cell's set-up (the camera side is the calibration file).

    Attributes:
        table_in_base: ``(x, y, z, yaw)`` of the table frame in the robot base frame:
            its origin (metres) and the angle of its x axis (radians). Teach it with the
            TCP on the board's origin and on a point along the board's x axis.
        home_q: Home joint configuration, radians, with the arm clear of the camera's view.
        speed: TCP speed of the moves, m/s (capped by the safety layer).
        disturbance_q: Joint configurations (radians) the disturbance protocol may force
            the arm to mid-approach; empty: that protocol cannot run on this cell.
    """

    table_in_base: tuple[float, float, float, float]
    home_q: tuple[float, ...]
    speed: float = 0.25
    disturbance_q: tuple[tuple[float, ...], ...] = ()

    @classmethod
    def load(cls, path: str | Path) -> CellConfig:
        """Read a cell file (see ``docs/real-robot.md`` for an example).

        The file holds ``table_in_base`` as ``{"x", "y", "z", "yaw_deg"}``, ``home_q_deg``
        (6 angles), and optionally ``speed`` and ``disturbance_q_deg`` (lists of 6).

        Raises:
            ConfigError: a missing, malformed or incomplete file.
        """
        path = Path(path)
        try:
            d = json.loads(path.read_text())
            t = d["table_in_base"]
            table = (float(t["x"]), float(t["y"]), float(t["z"]), math.radians(t["yaw_deg"]))
            home = tuple(math.radians(float(v)) for v in d["home_q_deg"])
            disturb = tuple(
                tuple(math.radians(float(v)) for v in q) for q in d.get("disturbance_q_deg", [])
            )
            speed = float(d.get("speed", 0.25))
        except FileNotFoundError:
            raise ConfigError(f"{path}: no such cell file") from None
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
            raise ConfigError(f"{path}: not a valid cell file ({type(e).__name__}: {e})") from None
        if len(home) != 6 or any(len(q) != 6 for q in disturb):
            raise ConfigError(f"{path}: joint configurations need 6 angles")
        if not all(math.isfinite(v) for v in (*table, *home, speed)):
            raise ConfigError(f"{path}: non-finite values")
        return cls(table, home, speed, disturb)

    @property
    def base_from_table(self) -> BaseFromTable:
        """The table -> base transform of the UR5 adapter."""
        return BaseFromTable.planar(*self.table_in_base)

    @property
    def base_in_table(self) -> tuple[tuple[float, float, float], float]:
        """The robot base's position and yaw in the table frame (the inverse transform)."""
        x, y, z, yaw = self.table_in_base
        c, s = math.cos(yaw), math.sin(yaw)
        return (-(c * x + s * y), -(-s * x + c * y), -z), -yaw


@dataclass(frozen=True)
class Drivers:
    """Vendor modules to use instead of the installed SDKs (tests pass fakes).

    Attributes:
        rtde: ``(rtde_control, rtde_receive)``.
        modbus: ``(host, port, timeout) -> client`` for the Compute Box.
        realsense: The ``pyrealsense2`` module.
    """

    rtde: tuple[Any, Any] | None = None
    modbus: Callable[[str, int, float], Any] | None = None
    realsense: Any = None


def open_cell(
    settings: RealRunSettings,
    cell: CellConfig,
    drivers: Drivers | None = None,
    depth: bool | None = None,
) -> tuple[RealSenseCamera, UR5Robot]:
    """Connect the camera (checked against the calibration) and the arm with its gripper.

    ``depth``: stream depth (default: when the depth filter or the grasp planner asks).

    Raises:
        CalibrationError: the calibration file is unusable or for another camera mode.
        CameraError / RobotError / GripperError: a device that does not answer.
    """
    drivers = drivers or Drivers()
    placed = load_calibration(settings.calibration)
    k = placed.intrinsics
    camera = RealSenseCamera(
        placed.T_table_camera,
        width=k.width,
        height=k.height,
        rs_module=drivers.realsense,
        depth=needs_depth(None, settings) if depth is None else depth,
    )
    camera.connect()
    try:
        load_calibration(settings.calibration, camera.model.intrinsics)
        gripper = (
            RG2Gripper(settings.gripper_ip, client_factory=drivers.modbus)
            if drivers.modbus
            else RG2Gripper(settings.gripper_ip)
        )
        robot = UR5Robot(
            settings.robot_ip,
            gripper,
            cell.base_from_table,
            np.array(cell.home_q),
            speed=cell.speed,
            execute=settings.execute,
            rtde=drivers.rtde,
        )
        robot.connect()
    except BaseException:
        camera.close()
        raise
    return camera, robot


def instructions(protocol: ExperimentSpec, speed: float | None) -> str:
    """What the operator sets up before a trial."""
    text = protocol.title
    if protocol.class_name:
        text += f" (object: {protocol.class_name})"
    if speed is not None:
        text += f"; move it at {100 * speed:.0f} cm/s"
    return text


def cell_areas(settings: RealRunSettings, camera: RealSenseCamera) -> FullMaskAreas:
    """The full-mask areas M written beside the calibration file, else the same computed.

    ``decograsp calibrate`` writes them for its camera; an operator may replace them.
    """
    path = areas_path(settings.calibration)
    return load_areas(path, camera.model) if path.exists() else areas_for(camera.model)


class RealCell:
    """A real UR5 + RG2 + RealSense cell: the operator sets each scene.

    Connects on ``with`` (:func:`open_cell`), not on construction.

    Args:
        spec: The experiment (what the operator is asked to set up).
        settings: The run's settings (addresses, calibration, dry run or not).
        cell: The robot side of the cell's set-up.
        prompt: Shows a trial's set-up and returns once the operator has set the scene.
        drivers: Vendor modules to use instead of the installed SDKs (tests).
        view: Watches the loop (:mod:`decograsp.loop.view`); None: nobody.
    """

    backgrounds = ("real",)
    stops_on_fault = True  # a protective stop ends the run: no further commands

    def __init__(
        self,
        spec: ExperimentSpec,
        settings: RealRunSettings,
        cell: CellConfig,
        prompt: Callable[[str], None],
        drivers: Drivers | None = None,
        view: LoopView | None = None,
    ) -> None:
        self.spec, self.settings, self.cell = spec, settings, cell
        self.prompt, self.drivers, self.view = prompt, drivers, view
        self.n_trials = settings.trials * max(1, len(spec.speeds))
        loop = settings.loop
        self.segmenter = load_perception(loop.perception, loop.perception_model)
        self.controller = load_controller(loop.controller, loop.policy_model)
        self.passes: ThreadedPasses | None = None

    def __enter__(self) -> RealCell:
        depth = needs_depth(self.segmenter, self.settings.loop)
        self.camera, self.robot = open_cell(self.settings, self.cell, self.drivers, depth)
        assert self.segmenter is not None  # Mask R-CNN perception always has one
        loop = self.settings.loop
        phantoms = DepthFilter(self.camera.model) if loop.depth_filter else None
        on_arm = None
        if loop.arm_filter:
            base_pos, base_yaw = self.cell.base_in_table
            on_arm = ArmFilter(ArmSilhouette(self.camera.model, base_pos, base_yaw))
        self.detector = SegmenterDetector(
            self.segmenter,
            self.camera.model,
            phantoms,
            on_arm,
            cell_areas(self.settings, self.camera),
        )
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            self.robot.close()
        finally:
            self.camera.close()

    def _seen(self) -> list[Detection]:
        return self.detector.detect(self.camera.read())

    def start(self, trial: int, background: str, speed: float | None) -> TrialStart:
        """Home the arm, have the operator set the scene, count what perception sees."""
        rng = np.random.default_rng(trial_seed(self.settings.seed, trial))
        self.robot.home()
        self.prompt(f"trial {trial + 1}/{self.n_trials}: {instructions(self.spec, speed)}")
        return TrialStart(rng, len(self._seen()))

    def system(self, on_step: Callable[[], None]) -> GraspingSystem:
        """The loop on the live camera and the arm (real time).

        With the template tracker, Mask R-CNN runs on a worker thread beside the loop and
        each step's motion is streamed (``speedL``).
        """
        loop = self.settings.loop
        self.passes = ThreadedPasses(self.detector) if loop.stream else None
        return GraspingSystem(
            self.camera,
            self.detector,
            self.controller,
            self.robot,
            config=loop.for_scene(self.spec.task == Task.moving),
            on_step=on_step,
            passes=self.passes,
            view=self.view,
        )

    def present(self) -> list[str]:
        """The classes perception sees now."""
        return sorted({d.class_name for d in self._seen()})

    def disturb(self, rng: np.random.Generator) -> None:
        """Force the arm to one of the cell file's disturbance configurations."""
        q = self.cell.disturbance_q[int(rng.integers(len(self.cell.disturbance_q)))]
        self.robot.set_joints(np.array(q))

    def stop(self) -> None:
        """Wait for a detection pass still running; after a fault the arm is not moved."""
        if self.passes is not None:
            self.passes.close()
            self.passes = None

    def tally(self, attempts: Sequence[Attempt], system: GraspingSystem) -> TrialEnd:
        """What the hardware knows: perception's count from home, the planned motions.

        Targets, lifted objects and fates are the simulator's: null here.
        """
        self.robot.home()
        left = len(self._seen())
        planned = tuple(self.robot.planned_motions)
        self.robot.planned_motions.clear()
        return TrialEnd(objects_left=left, planned_motions=planned)


def log_to(path: Path) -> None:
    """Log every planned or sent motion (and the run's events) to ``path`` and stderr."""
    path.parent.mkdir(parents=True, exist_ok=True)
    logging.basicConfig(
        level=logging.INFO,
        format="%(asctime)s %(name)s %(levelname)s %(message)s",
        handlers=[logging.StreamHandler(), logging.FileHandler(path)],
    )


def run_real(
    spec: ExperimentSpec,
    settings: RealRunSettings,
    cell: CellConfig,
    out: Path,
    prompt: Callable[[str], None],
    drivers: Drivers | None = None,
    view: LoopView | None = None,
) -> RunReport:
    """Run (or resume) ``spec``'s trials on the cell; the run file is saved after each.

    ``prompt`` is called with the set-up of each trial and returns when the operator has
    set the scene (the CLI waits for Enter); ``view`` watches the loop
    (:mod:`decograsp.loop.view`).

    Raises:
        ConfigError: a protocol the cell cannot run (disturbance without
            ``disturbance_q``), or ``out`` holding another run.
        RobotError: a fault; the trials finished before it are in ``out``.
    """
    if spec.disturb_at_step is not None and not cell.disturbance_q:
        raise ConfigError(
            "the disturbance protocol forces the arm to another joint configuration "
            "mid-approach: list some in the cell file's disturbance_q_deg"
        )
    report = resume_report(out, spec, settings, RealCell.backgrounds)
    with RealCell(spec, settings, cell, prompt, drivers, view) as real:
        return run_trials(spec, settings, real, report, out, progress=False)
