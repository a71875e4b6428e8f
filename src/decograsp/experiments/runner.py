"""Run an experiment protocol on the simulated cell with the full vision loop.

Trial ``i`` of a run with seed ``s`` on a split draws its scene from
``default_rng(job_seed(split, s, i))`` (:mod:`decograsp.splits`; for each background the
same scene), so two perception or controller variants run on the same trials. Every
trial is scored from the simulator's ground truth (:mod:`decograsp.experiments.scoring`):
which instance each attempt targeted, what it lifted and removed, where every object
ended. Results are written atomically after every trial and a run resumes from its JSON
when it is started again with the same settings.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from PIL import Image
from tqdm import tqdm

from decograsp.cameras.sim import SimCamera
from decograsp.errors import ConfigError, UnreachableError
from decograsp.experiments import protocols
from decograsp.experiments.protocols import MAX_FAILURES, Protocol
from decograsp.experiments.scoring import (
    GRASPS,
    ON_TABLE,
    in_image,
    instance_of,
    object_fates,
    summarise,
    target_lifted,
    trial_goal,
)
from decograsp.loop.build import (
    ControllerKind,
    PerceptionKind,
    load_controller,
    load_perception,
    make_detector,
)
from decograsp.loop.system import GraspingSystem, LoopSettings
from decograsp.perception.tracking import largest_mask_ratio, named
from decograsp.robots.safety import CartesianTarget
from decograsp.robots.sim_ur5 import HOVER_Z, SimUR5
from decograsp.sim import layouts
from decograsp.sim.scene import SceneConfig
from decograsp.sim.world import HOME_Q, SimWorld
from decograsp.splits import Split, job_seed
from decograsp.storage import (
    SHIPPED_PERCEPTION,
    SHIPPED_POLICY,
    atomic_write_gif,
    atomic_write_json,
)
from decograsp.types import Attempt, Detection, Frame, StepTimes


@dataclass(frozen=True)
class RunSettings:
    """What a run uses besides the protocol (all recorded in its JSON)."""

    trials: int
    seed: int
    split: Split = "dev"
    perception: PerceptionKind = PerceptionKind.maskrcnn
    controller: ControllerKind = ControllerKind.policy
    ordering: Literal["mask_ratio", "none"] = "mask_ratio"
    latency_ms: float | None = None  # None: the loop's measured compute time (moving)
    descend: bool = False  # the paper's simultaneous z descent while tracking (moving)
    aim: bool = True  # aim the grasp at the target (system.py); False: the paper's rule
    perception_model: str = SHIPPED_PERCEPTION
    policy_model: str = SHIPPED_POLICY


def ground_truth_identity(camera: SimCamera) -> Callable[[Detection, Frame], str | None]:
    """The loop's ``identify`` in simulation: the instance a detection in a frame is."""

    def identify(chosen: Detection, frame: Frame) -> str | None:
        return instance_of(chosen, camera.instance_ids(frame), frame.instance_names)

    return identify


def _random_arm(robot: SimUR5, rng: np.random.Generator, perturb: float = 0.0) -> np.ndarray:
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


def run_task(
    protocol: Protocol,
    system: GraspingSystem,
    rng: np.random.Generator,
    present: Callable[[], list[str]],
    n_objects: int,
    ordering: Literal["mask_ratio", "none"] = "mask_ratio",
) -> list[Attempt]:
    """The attempts of one trial of ``protocol``'s task (simulated or real cell).

    Args:
        protocol: What to do: clear the table, grasp named classes, or one object.
        system: The loop.
        rng: The trial's generator (semantic targets, unordered clearing).
        present: The classes on the table now (simulation: ground truth; a real cell:
            what perception sees), for drawing semantic targets.
        n_objects: Objects on the table at the start (caps a clearing run's attempts).
        ordering: Clearing order: largest mask ratio first, or at random (ordering off).
    """
    if protocol.task == "clear":
        if ordering == "mask_ratio":
            choose = largest_mask_ratio
        else:  # ordering off: any detection, drawn at random
            choose = lambda d: d[int(rng.integers(len(d)))] if d else None  # noqa: E731
        return system.clear(choose, MAX_FAILURES, 2 * n_objects)
    if protocol.task == "semantic":
        attempts = []
        for _ in range(protocol.targets_per_trial):
            classes = present()
            if not classes:
                break
            wanted = classes[int(rng.integers(len(classes)))]
            attempts.append(system.grasp(named(wanted, system.robot.state().tcp), wanted))
        return attempts
    return [system.grasp(largest_mask_ratio)]


class Runner:
    """Runs the trials of one protocol under one set of run settings."""

    def __init__(self, protocol: Protocol, settings: RunSettings, video_dir: Path | None = None):
        self.protocol, self.settings, self.video_dir = protocol, settings, video_dir
        self.video_name = protocol.name  # GIFs are <video_name>_<background>.gif
        self.controller = load_controller(settings.controller, settings.policy_model)
        self.segmenter = load_perception(settings.perception, settings.perception_model)
        self.times = StepTimes()

    # -------------------------------------------------------------------- one world
    def _system(
        self, world: SimWorld, robot: SimUR5, camera: SimCamera, on_step: Callable[[], None] | None
    ) -> GraspingSystem:
        s = self.settings
        latency = None if s.latency_ms is None else s.latency_ms / 1000
        moving = self.protocol.task == "moving"
        return GraspingSystem(
            camera,
            make_detector(self.segmenter, world, camera),
            self.controller,
            robot,
            wait=world.settle if moving else None,
            settings=LoopSettings(latency=latency, descend=moving and s.descend, aim=s.aim),
            on_step=on_step,
            identify=ground_truth_identity(camera),
        )

    def run_trial(self, world: SimWorld, trial: int, background: str) -> dict[str, Any]:
        """One trial; returns its record."""
        p, s = self.protocol, self.settings
        layout_seed = job_seed(s.split, s.seed, trial)
        rng = np.random.default_rng(layout_seed)
        robot = SimUR5(world)
        speed = p.speeds[trial // s.trials] if p.speeds else None  # trials per speed
        layout = self._layout(world, rng, speed)
        arm = _random_arm(robot, rng) if p.random_arm_start else None
        layouts.apply(world, layout, arm_q=arm)
        frames: list[Image.Image] = []
        record_video = self.video_dir is not None and trial == 0
        video_cam = (
            SimCamera(world, width=160, height=160, segmentation=False) if record_video else None
        )
        if video_cam is not None:
            world.observe(lambda: frames.append(Image.fromarray(video_cam.read().rgb)), 0.6)
        step = {"n": 0, "disturbed": False}

        def on_step() -> None:
            step["n"] += 1
            if p.disturb_at_step is not None and step["n"] == p.disturb_at_step:
                robot.set_joints(_random_arm(robot, rng, perturb=0.15))
                step["disturbed"] = True

        camera = SimCamera(world, segmentation=s.perception == "oracle")
        system = self._system(world, robot, camera, on_step)
        model = camera.model
        names = [o.name for o in world.objects_on_table()]
        n_objects = len(names)
        t_start = world.time
        try:
            attempts = run_task(
                p,
                system,
                rng,
                lambda: sorted({o.class_name for o in world.objects_on_table()}),
                n_objects,
                s.ordering,
            )
        finally:
            world.observe(None)
            camera.close()
            if video_cam is not None:
                video_cam.close()
        self.times.extend(system.times)
        if frames and self.video_dir is not None:
            atomic_write_gif(self.video_dir / f"{self.video_name}_{background}.gif", frames, 0.15)
        # Simulated time: the arm's motions as simulated, plus the loop's compute time
        # where the world was not made to wait for it (static scenes).
        sim_seconds = world.time - t_start - system.waited_s + system.compute_s
        records = [a.as_dict() for a in attempts]
        fates = object_fates(names, records, world.object_state, in_image(model))
        on_table = [n for n in names if fates[n] in ON_TABLE]
        record = {
            "trial": trial,
            "background": background,
            "split": s.split,
            "layout_seed": layout_seed,
            "speed": speed,
            "objects": n_objects,
            "objects_left": len(on_table),
            "left_classes": sorted(world.class_of(n) for n in on_table),
            "disturbed": step["disturbed"],
            "fates": fates,
            "sim_seconds": round(sim_seconds, 2),
            "attempts": records,
        }
        grasps = [a for a in records if a["outcome"] in GRASPS]
        record["success"] = trial_goal(p, record)
        record["grasp_attempts"] = len(grasps)
        record["grasps_succeeded"] = sum(target_lifted(a) for a in grasps)
        return record

    def _layout(self, world: SimWorld, rng: np.random.Generator, speed: float | None) -> Any:
        p = self.protocol
        if p.layout == "single":
            return layouts.single(world, rng, class_name=p.class_name)
        if p.layout == "moving":
            return layouts.moving(
                world, rng, class_name=p.class_name or "toy_mouse", speed=speed or 0.0
            )
        n = int(rng.integers(p.n_objects[0], p.n_objects[1] + 1))
        return layouts.make_layout(p.layout, world, rng, n_objects=n)

    # ----------------------------------------------------------------------- the run
    def run(self, out: Path | None = None, progress: bool = True) -> dict[str, Any]:
        """All trials on every background; resumes from ``out`` if it holds this run."""
        p, s = self.protocol, self.settings
        if out is not None:
            self.video_name = out.stem  # variants of one protocol keep their own GIFs
        report = resume_report(out, p, s)
        done = {(r["background"], r["trial"]) for r in report["trials"]}
        n = s.trials * max(1, len(p.speeds))
        todo = [(bg, t) for bg in p.backgrounds for t in range(n) if (bg, t) not in done]
        worlds: dict[str, SimWorld] = {}
        for bg, trial in tqdm(todo, desc=p.name, disable=not progress):
            world = worlds.setdefault(bg, SimWorld(SceneConfig(background=bg)))
            report["trials"].append(self.run_trial(world, trial, bg))
            report.update(summarise(report["trials"], p))
            report.update(latency_report(self.times))
            if out is not None:
                atomic_write_json(out, report)
        return report


def resume_report(out: Path | None, p: Protocol, settings: Any) -> dict[str, Any]:
    """The run JSON to continue: ``out``'s if it holds this very run, else a fresh one.

    The header records the split and the seeds of its scenes (where the settings have
    them), the backgrounds and the speeds.

    Raises:
        ConfigError: ``out`` holds another experiment or other settings.
    """
    header: dict[str, Any] = {
        "experiment": p.name,
        "title": p.title,
        "settings": json.loads(json.dumps(asdict(settings))),  # tuples as JSON reads them
        "paper": p.paper,
        "backgrounds": list(p.backgrounds),
    }
    if p.speeds:
        header["speeds"] = list(p.speeds)
    split = getattr(settings, "split", None)
    if split is not None:
        n = settings.trials * max(1, len(p.speeds))
        header["split"] = split
        header["layout_seeds"] = [
            job_seed(split, settings.seed, 0),
            job_seed(split, settings.seed, n - 1),
        ]
    if out is not None and out.is_file():
        old = json.loads(out.read_text())
        own = protocols.get(p.name)
        same = (
            old.get("experiment") == p.name
            and old.get("settings") == header["settings"]
            and old.get("speeds", list(own.speeds) or None) == header.get("speeds")
            and old.get("backgrounds", list(own.backgrounds)) == header["backgrounds"]
        )
        if not same:
            raise ConfigError(
                f"{out} holds a different run ({old.get('experiment')}, {old.get('settings')}, "
                f"backgrounds {old.get('backgrounds')}); choose another --json path"
            )
        return old
    return {**header, "trials": []}


def percentiles(seconds: list[float]) -> dict[str, float]:
    """p50 / p90 / p99 of per-step compute times, in milliseconds."""
    if not seconds:
        return {}
    ms = 1000 * np.asarray(seconds)
    return {f"p{q}": round(float(np.percentile(ms, q)), 1) for q in (50, 90, 99)}


def latency_report(times: StepTimes) -> dict[str, Any]:
    """``loop_ms`` (perception + policy, the latency target) and ``stage_ms`` percentiles."""
    return {
        "loop_ms": percentiles(times.loop),
        "stage_ms": {
            "frame": percentiles(times.frame),
            "perception": percentiles(times.perception),
            "policy": percentiles(times.policy),
        },
    }
