"""The simulated cell of the trial runner, and ``run_sim``: an experiment in simulation.

Trial ``i`` of a run with seed ``s`` on a split draws its scene from
``default_rng(job_seed(split, s, i))`` (:mod:`decograsp.splits`; for each background the
same scene), so two perception or controller variants run on the same trials. Every
trial is scored from the simulator's ground truth: which instance each attempt targeted,
what it lifted and removed, where every object ended.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from PIL import Image

from decograsp.cameras.depth_noise import D435
from decograsp.cameras.sim import SimCamera
from decograsp.errors import ConfigError, UnreachableError
from decograsp.experiments.parallel import check_sharing, run_parallel
from decograsp.experiments.records import RunReport
from decograsp.experiments.resume import resume_report
from decograsp.experiments.runner import TrialEnd, TrialStart, run_trials
from decograsp.experiments.scoring import in_image, instance_of, object_fates
from decograsp.experiments.settings import RunSettings
from decograsp.experiments.specs import ExperimentSpec, Task
from decograsp.jobs.base import Backend
from decograsp.loop.build import (
    load_perception,
    make_detector,
    needs_depth,
    simulated_passes,
)
from decograsp.loop.clock import Clock, SimulatedClock, WallClock
from decograsp.loop.config import PerceptionKind
from decograsp.loop.system import GraspingSystem
from decograsp.loop.view import LoopView
from decograsp.policy.checkpoint import load_controller
from decograsp.robots.phases import Timeline
from decograsp.robots.safety import CartesianTarget
from decograsp.robots.sim_ur5 import HOVER_Z, SimUR5
from decograsp.sim import layouts
from decograsp.sim.scene import SceneConfig
from decograsp.sim.world import HOME_Q, SimWorld
from decograsp.splits import job_seed
from decograsp.storage import atomic_write_gif
from decograsp.types import Attempt, Detection, Frame

VIDEO_SIZE = 160  # px, the GIF of a run's first trial
VIDEO_PERIOD = 0.6  # simulated seconds between GIF frames


def ground_truth_identity(camera: SimCamera) -> Callable[[Detection, Frame], str | None]:
    """The loop's ``identify`` in simulation: the instance a detection in a frame is."""

    def identify(chosen: Detection, frame: Frame) -> str | None:
        return instance_of(chosen, camera.instance_ids(frame), frame.instance_names)

    return identify


def random_arm(robot: SimUR5, rng: np.random.Generator, perturb: float = 0.0) -> np.ndarray:
    """Joints with the TCP over the workspace at the hover height, any jaw yaw.

    ``perturb`` > 0 adds uniform joint noise (radians) to the first four joints: the
    TCP then sits at a height and tilt the policy never saw (the disturbance protocol).
    """
    for _ in range(20):
        target = CartesianTarget(
            float(rng.uniform(-0.22, 0.22)),
            float(rng.uniform(-0.22, 0.22)),
            HOVER_Z,
            float(rng.uniform(-math.pi / 2, math.pi / 2)),
        )
        try:
            q = robot.solve(target, HOME_Q)  # the home branch: elbow up, wrist down
        except UnreachableError:
            continue
        if perturb > 0:
            q = q + np.concatenate([rng.uniform(-perturb, perturb, 4), np.zeros(2)])
            z = robot.ik.site_pose(q)[0][2]
            if not (HOVER_Z - 0.02 <= z <= HOVER_Z + 0.1):
                continue
        return q
    return HOME_Q.copy()


class SimCell:
    """The simulated UR5 + RG2 cell: one world per background, a fresh scene per trial.

    Args:
        spec: The experiment (scene family, objects, speeds, start configurations).
        settings: The run's settings (split, seed, perception, loop variants).
        video_dir: Folder for a GIF of each background's first trial (None: no GIFs).
        video_name: Stem of the GIFs: ``<video_name>_<background>.gif``.
        view: Watches every trial's loop (:mod:`decograsp.loop.view`); None: nobody.
    """

    def __init__(
        self,
        spec: ExperimentSpec,
        settings: RunSettings,
        video_dir: Path | None = None,
        video_name: str | None = None,
        view: LoopView | None = None,
    ) -> None:
        self.spec, self.settings, self.view = spec, settings, view
        self.video_dir, self.video_name = video_dir, video_name or spec.name
        self.backgrounds = spec.backgrounds
        self.stops_on_fault = False  # each trial resets its world: the run goes on
        loop = settings.loop
        self.controller = load_controller(loop.controller, loop.policy_model)
        self.segmenter = load_perception(loop.perception, loop.perception_model)
        self._worlds: dict[str, SimWorld] = {}

    def start(self, trial: int, background: str, speed: float | None) -> TrialStart:
        """Draw the trial's scene from the seed plan and set it."""
        p, s = self.spec, self.settings
        world = self._worlds.get(background) or SimWorld(SceneConfig(background, tray=s.tray))
        self._worlds[background] = world
        self.world, self.background = world, background
        layout_seed = job_seed(s.split, s.seed, trial)
        rng = np.random.default_rng(layout_seed)
        self.robot = SimUR5(world, profile=s.loop.profile)
        layout = self._layout(rng, speed)
        arm = random_arm(self.robot, rng) if p.random_arm_start else None
        layouts.apply(world, layout, arm_q=arm)
        self.frames: list[Image.Image] = []
        self.video: SimCamera | None = None
        if self.video_dir is not None and trial == 0:
            self.video = SimCamera(world, width=VIDEO_SIZE, height=VIDEO_SIZE, segmentation=False)
            video = self.video
            world.observe(
                lambda: self.frames.append(Image.fromarray(video.read().rgb)), VIDEO_PERIOD
            )
        self.camera = SimCamera(
            world,
            segmentation=s.loop.perception == PerceptionKind.oracle,
            depth=needs_depth(self.segmenter, s.loop),
            depth_noise=D435,  # what the real cell's RealSense gives the loop
            noise_seed=[layout_seed, 1],
        )
        self.names = [o.name for o in world.objects_on_table()]
        self.t_start = world.time
        return TrialStart(rng, len(self.names), str(s.split), layout_seed)

    def _layout(self, rng: np.random.Generator, speed: float | None) -> layouts.Layout:
        p, world = self.spec, self.world
        if p.layout == layouts.LayoutKind.single:
            return layouts.single(world, rng, class_name=p.class_name)
        if p.layout == layouts.LayoutKind.moving:
            return layouts.moving(
                world, rng, class_name=p.class_name or "toy_mouse", speed=speed or 0.0
            )
        n = int(rng.integers(p.n_objects[0], p.n_objects[1] + 1))
        return layouts.make_layout(p.layout, world, rng, n_objects=n)

    def system(self, on_step: Callable[[], None]) -> GraspingSystem:
        """The loop on this trial's world; a moving scene runs on for the compute time."""
        s, moving = self.settings, self.spec.task == Task.moving
        # Streamed at camera rate, the world runs while the loop computes.
        latency = None if s.latency_ms is None else s.latency_ms / 1000
        clock: Clock = (
            SimulatedClock(self.world.settle, latency) if moving or s.loop.stream else WallClock()
        )
        detector = make_detector(self.segmenter, self.world, self.camera, s.loop)
        system = GraspingSystem(
            self.camera,
            detector,
            self.controller,
            self.robot,
            clock=clock,
            config=s.loop.for_scene(moving),
            on_step=on_step,
            identify=ground_truth_identity(self.camera),
            passes=simulated_passes(s.loop.tracker, detector),
            view=self.view,
        )
        self.robot.timeline = Timeline(lambda: self.cell_seconds(system))
        return system

    def cell_seconds(self, system: GraspingSystem) -> float:
        """The trial's time on a real cell's clock, seconds.

        The arm's motions as simulated, plus the loop's compute where the world was not
        made to wait for it (still scenes).
        """
        waited = system.clock.waited_s
        return self.world.time - self.t_start - waited + system.eyes.compute_s

    def present(self) -> list[str]:
        """The classes on the table (ground truth)."""
        return sorted({o.class_name for o in self.world.objects_on_table()})

    def disturb(self, rng: np.random.Generator) -> None:
        """Force the arm to a perturbed configuration the policy never saw."""
        self.robot.set_joints(random_arm(self.robot, rng, perturb=0.15))

    def stop(self) -> None:
        """Stop recording and close the trial's cameras."""
        self.world.observe(None)
        self.camera.close()
        if self.video is not None:
            self.video.close()

    def tally(self, attempts: Sequence[Attempt], system: GraspingSystem) -> TrialEnd:
        """Every object's fate, from the world's ground truth; the GIF of a first trial."""
        if self.frames and self.video_dir is not None:
            gif = self.video_dir / f"{self.video_name}_{self.background}.gif"
            atomic_write_gif(gif, self.frames, 0.15)
        world, sim_seconds = self.world, self.cell_seconds(system)
        fates = object_fates(self.names, attempts, world.object_state, in_image(self.camera.model))
        on_table = [n for n in self.names if fates[n].on_table]
        return TrialEnd(
            objects_left=len(on_table),
            left_classes=tuple(sorted(world.class_of(n) for n in on_table)),
            fates=fates,
            sim_seconds=round(sim_seconds, 2),
            phase_seconds={k: round(v, 2) for k, v in self.robot.timeline.stop().items()},
        )


def run_sim(
    spec: ExperimentSpec,
    settings: RunSettings,
    out: Path | None = None,
    video_dir: Path | None = None,
    backend: Backend | None = None,
    share_cores: bool = False,
    view: LoopView | None = None,
    rescore: bool = False,
    *,
    progress: bool = True,
) -> RunReport:
    """Run (or resume, from ``out``) an experiment on the simulated cell.

    GIFs are named after ``out`` (variants of one spec keep their own) or the spec. With
    a parallel ``backend`` the trials run as jobs (:mod:`decograsp.experiments.parallel`);
    a trial that fails there is in the report's ``failures``. ``view`` watches the loop
    (:mod:`decograsp.loop.view`; one loop, so serial runs only). ``rescore``: test scenes
    scored before with other code may be scored again (the run is marked seen).

    Raises:
        ConfigError: ``out`` holds a different run, a timing-sensitive run would share
            its cores without ``share_cores``, a view of a parallel run, or test scenes
            the ledger refuses (:mod:`decograsp.experiments.ledger`).
    """
    backend = backend or Backend()
    if view is not None and not backend.serial:
        raise ConfigError("a view watches one loop: run with --workers 1")
    check_sharing(spec, settings, backend, share_cores)
    report = resume_report(out, spec, settings, spec.backgrounds, rescore)
    if not backend.serial:
        return run_parallel(spec, settings, report, backend, SimCell, out, video_dir, progress)
    cell = SimCell(spec, settings, video_dir, out.stem if out is not None else None, view)
    return run_trials(spec, settings, cell, report, out, progress)
