"""``decograsp demo``: the whole system clears a simulated table with the shipped models.

Camera -> Mask R-CNN -> PCA -> calibration -> PPO policy -> UR5 + RG2, exactly the loop of
:mod:`decograsp.loop.system`, with a live table of attempts, a GIF and a JSON summary.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image
from rich.console import Console
from rich.live import Live
from rich.table import Table

from decograsp.cameras.depth_noise import D435
from decograsp.cameras.sim import SimCamera
from decograsp.errors import ConfigError
from decograsp.experiments import specs
from decograsp.experiments.records import TrialRecord
from decograsp.experiments.scoring import in_image, object_fates, rates
from decograsp.experiments.sim_cell import ground_truth_identity
from decograsp.experiments.specs import MAX_FAILURES
from decograsp.loop.build import (
    CLEARING,
    ControllerKind,
    PerceptionKind,
    load_controller,
    load_perception,
    loop_settings,
    make_detector,
    needs_depth,
)
from decograsp.loop.system import GraspingSystem
from decograsp.loop.view import LoopView
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim import layouts
from decograsp.sim.scene import SceneConfig
from decograsp.sim.world import SimWorld
from decograsp.storage import (
    SHIPPED_PERCEPTION,
    SHIPPED_POLICY,
    atomic_write_gif,
    atomic_write_json,
)
from decograsp.types import Attempt


@dataclass(frozen=True)
class DemoSettings:
    """What the demo runs."""

    objects: int = 10
    seed: int = 0
    background: str = "white"
    perception: PerceptionKind = PerceptionKind.maskrcnn
    controller: ControllerKind = ControllerKind.policy
    perception_model: str = SHIPPED_PERCEPTION
    policy_model: str = SHIPPED_POLICY
    gif_size: int = 240
    viewer: bool = False
    depth_filter: bool = False
    arm_filter: bool = False
    grasp_height: bool = CLEARING.grasp_height
    landing: bool = CLEARING.landing
    memory: bool = CLEARING.memory
    tray: bool = CLEARING.tray

    def __post_init__(self) -> None:
        if self.objects < 1 or self.seed < 0 or not (32 <= self.gif_size <= 1024):
            raise ConfigError(
                f"demo settings: objects >= 1, seed >= 0 and a GIF of 32-1024 px, got "
                f"objects={self.objects}, seed={self.seed}, gif_size={self.gif_size}"
            )


def _table(attempts: list[Attempt], left: int) -> Table:
    table = Table(
        "attempt", "target", "result", "lifted", "steps", "loop ms", title=f"{left} objects left"
    )
    for k, a in enumerate(attempts, 1):
        hit = a.target_instance is not None and a.target_instance in (a.lifted or ())
        colour = "green" if hit else "yellow" if a.lifted else "red"
        lifted = ", ".join(a.lifted or ()) or "-"
        table.add_row(
            str(k),
            a.target_class,
            a.outcome,
            f"[{colour}]{lifted}",
            str(a.steps),
            f"{a.compute_ms}",
        )
    return table


def run_demo(
    settings: DemoSettings,
    out: Path,
    console: Console | None = None,
    view: LoopView | None = None,
) -> dict[str, Any]:
    """Clear a table of ``settings.objects`` objects; write ``demo.gif`` and ``summary.json``.

    ``view`` watches the loop (:mod:`decograsp.loop.view`, e.g. Rerun).
    """
    console = console or Console()
    world = SimWorld(SceneConfig(background=settings.background, tray=settings.tray))
    layout = layouts.scattered(
        world, np.random.default_rng(settings.seed), n_objects=settings.objects
    )
    layouts.apply(world, layout)
    robot = SimUR5(world)
    segmenter = load_perception(settings.perception, settings.perception_model)
    camera = SimCamera(
        world,
        segmentation=settings.perception == "oracle",
        depth=needs_depth(segmenter, settings),
        depth_noise=D435,  # what the real cell's RealSense gives the loop
        noise_seed=[settings.seed, 1],
    )
    gif_camera = SimCamera(
        world, width=settings.gif_size, height=settings.gif_size, segmentation=False
    )
    frames: list[Image.Image] = []
    viewer = _open_viewer(world) if settings.viewer else None

    def observe() -> None:
        frames.append(Image.fromarray(gif_camera.read().rgb))
        if viewer is not None:
            viewer.sync()

    world.observe(observe, period=0.2)
    system = GraspingSystem(
        camera,
        make_detector(
            segmenter,
            world,
            camera,
            settings.depth_filter,
            settings.arm_filter,
        ),
        load_controller(settings.controller, settings.policy_model),
        robot,
        settings=loop_settings(settings),
        identify=ground_truth_identity(camera),
        view=view,
    )
    names = [o.name for o in world.objects_on_table()]
    attempts: list[Attempt] = []
    t0 = time.perf_counter()
    with Live(_table(attempts, len(names)), console=console, transient=False) as live:

        def show(attempt: Attempt) -> None:
            attempts.append(attempt)
            live.update(_table(attempts, len(world.objects_on_table())))

        system.clear(max_failures=MAX_FAILURES, max_attempts=2 * settings.objects, on_attempt=show)
    wall = time.perf_counter() - t0
    world.observe(None)
    for c in (camera, gif_camera):
        c.close()
    if viewer is not None:
        viewer.close()
    fates = object_fates(names, attempts, world.object_state, in_image(camera.model))
    left = sum(not f.removed for f in fates.values())
    trial = TrialRecord(
        0, settings.background, None, len(names), left, False, tuple(attempts), fates=fates
    )
    score = rates([trial], specs.get("multi-object"))
    ok, grasps = score.grasps
    ms = 1000 * np.asarray(system.times.loop) if system.times.loop else np.zeros(1)
    summary = {
        "settings": json.loads(json.dumps(asdict(settings))),
        "grasp_attempts": grasps,
        "grasp_success": score.grasp_success,
        "lifted_any": score.lifted_any,
        "objects_left": left,
        "remove_completion": left == 0,
        "fates": fates,
        "loop_ms_median": round(float(np.median(ms)), 1),
        "sim_seconds": round(world.time, 2),
        "wall_seconds": round(wall, 2),
        "attempts": [a.as_dict() for a in attempts],
    }
    atomic_write_gif(out / "demo.gif", frames, frame_seconds=0.1)
    atomic_write_json(out / "summary.json", summary)
    console.print(
        f"{ok}/{grasps} grasps lifted their target, {left} objects not removed; loop median "
        f"{summary['loop_ms_median']} ms; {world.time:.0f} s simulated in {wall:.0f} s; "
        f"wrote {out}/demo.gif and summary.json"
    )
    return summary


def _open_viewer(world: SimWorld) -> Any:
    """MuJoCo's passive viewer, when a display exists (else a clear message, no viewer)."""
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        Console(stderr=True).print("[yellow]--viewer needs a display; running headless")
        return None
    import mujoco.viewer

    return mujoco.viewer.launch_passive(world.model, world.data)
