"""``decograsp demo``: the whole system clears a simulated table with the shipped models.

Camera -> Mask R-CNN -> PCA -> calibration -> PPO policy -> UR5 + RG2: one trial of the
multi-object protocol on the simulated cell (:class:`~decograsp.experiments.sim_cell.
SimCell`, run by :func:`~decograsp.experiments.runner.run_trial`, scored as the
experiments score), watched by a live table of attempts and recorded as a GIF, with a JSON
summary beside it.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image
from rich.console import Console
from rich.live import Live
from rich.table import Table

from decograsp.cameras.sim import SimCamera
from decograsp.errors import ConfigError
from decograsp.experiments import specs
from decograsp.experiments.records import TrialRecord
from decograsp.experiments.runner import TrialStart, run_trial
from decograsp.experiments.scoring import rates
from decograsp.experiments.settings import RunSettings
from decograsp.experiments.sim_cell import SimCell
from decograsp.loop.config import CLEARING, LoopConfig
from decograsp.loop.view import LoopView
from decograsp.splits import Split
from decograsp.storage import atomic_write_gif, atomic_write_json
from decograsp.types import Attempt, Detection, Frame, ObjectPose, RobotState, StepTimes

GIF_PERIOD = 0.2  # simulated seconds between the GIF's frames


@dataclass(frozen=True)
class DemoSettings:
    """What the demo runs.

    Attributes:
        objects: Objects scattered on the table.
        seed: The scene: the dev split's scene of this seed (:mod:`decograsp.splits`).
        background: Table colour.
        loop: The loop (:class:`~decograsp.loop.config.LoopConfig`).
        tray: The simulated cell's rim around the camera's view.
        gif_size: Side of the GIF's frames, px.
        viewer: MuJoCo's passive viewer beside the run (needs a display).
    """

    objects: int = 10
    seed: int = 0
    background: str = "white"
    loop: LoopConfig = field(default_factory=LoopConfig)
    tray: bool = CLEARING.tray
    gif_size: int = 240
    viewer: bool = False

    def __post_init__(self) -> None:
        if self.objects < 1 or self.seed < 0 or not (32 <= self.gif_size <= 1024):
            raise ConfigError(
                f"demo settings: objects >= 1, seed >= 0 and a GIF of 32-1024 px, got "
                f"objects={self.objects}, seed={self.seed}, gif_size={self.gif_size}"
            )


class LiveTable(LoopView):
    """The attempts as a live table, each event passed on to ``inner`` (e.g. Rerun).

    The class perception saw and the classes the gripper lifted are separate columns: a
    grasp that lifted a neighbour reads as such, not as a contradiction.
    """

    def __init__(self, live: Live, inner: LoopView | None = None) -> None:
        self.live, self.inner = live, inner or LoopView()
        self.attempts: list[Attempt] = []
        self.class_of: Callable[[str], str] = lambda name: name
        self.on_table: Callable[[], int] = lambda: 0

    def looked(self, frame: Frame, detections: Sequence[Detection]) -> None:
        """Passed on."""
        self.inner.looked(frame, detections)

    def chose(self, target: Detection) -> None:
        """Passed on."""
        self.inner.chose(target)

    def stepped(
        self, tracked: ObjectPose, arm: RobotState, action: np.ndarray, fired: bool
    ) -> None:
        """Passed on."""
        self.inner.stepped(tracked, arm, action, fired)

    def attempted(self, attempt: Attempt) -> None:
        """Passed on, and a row added to the table."""
        self.inner.attempted(attempt)
        self.attempts.append(attempt)
        self.live.update(self.table())

    def table(self) -> Table:
        """Every attempt so far: what perception saw, what was lifted, what that was."""
        table = Table(
            "attempt",
            "perceived as",
            "lifted",
            "outcome",
            "steps",
            "loop ms",
            title=f"{self.on_table()} objects left",
        )
        for k, a in enumerate(self.attempts, 1):
            lifted = a.lifted or ()
            hit = a.target_instance is not None and a.target_instance in lifted
            colour = "green" if hit else "yellow" if lifted else "red"
            verdict = "its target" if hit else "a neighbour" if lifted else str(a.outcome)
            table.add_row(
                str(k),
                a.target_class,
                ", ".join(self.class_of(n) for n in lifted) or "-",
                f"[{colour}]{verdict}",
                str(a.steps),
                f"{a.compute_ms}",
            )
        return table


class DemoCell(SimCell):
    """The simulated cell with the demo's GIF camera and, with a display, MuJoCo's viewer."""

    def __init__(
        self,
        spec: specs.ExperimentSpec,
        settings: RunSettings,
        demo: DemoSettings,
        table: LiveTable,
    ) -> None:
        super().__init__(spec, settings, view=table)
        self.demo, self.table = demo, table
        self.gif_frames: list[Image.Image] = []

    def start(self, trial: int, background: str, speed: float | None) -> TrialStart:
        """Set the scene; the GIF and the viewer watch the world from now on."""
        start = super().start(trial, background, speed)
        size, world = self.demo.gif_size, self.world
        self.table.class_of, self.table.on_table = world.class_of, self._left
        self.gif = SimCamera(world, width=size, height=size, segmentation=False)
        self.viewer = _open_viewer(world) if self.demo.viewer else None

        def observe() -> None:
            self.gif_frames.append(Image.fromarray(self.gif.read().rgb))
            if self.viewer is not None:
                self.viewer.sync()

        world.observe(observe, period=GIF_PERIOD)
        return start

    def _left(self) -> int:
        return len(self.world.objects_on_table())

    def stop(self) -> None:
        """Stop watching; close the cameras and the viewer."""
        super().stop()
        self.gif.close()
        if self.viewer is not None:
            self.viewer.close()


def run_demo(
    settings: DemoSettings,
    out: Path,
    console: Console | None = None,
    view: LoopView | None = None,
) -> dict[str, Any]:
    """Clear a table of ``settings.objects`` objects; write ``demo.gif`` and ``summary.json``.

    ``view`` watches the loop too (:mod:`decograsp.loop.view`, e.g. Rerun).
    """
    console = console or Console()
    n, background = settings.objects, settings.background
    spec = replace(
        specs.get("multi-object"),
        name="demo",
        trials=1,
        backgrounds=(background,),
        n_objects=(n, n),
    )
    run = RunSettings(1, settings.seed, Split.dev, settings.loop, tray=settings.tray)
    times = StepTimes()
    t0 = time.perf_counter()
    with Live(console=console, transient=False) as live:
        table = LiveTable(live, view)
        cell = DemoCell(spec, run, settings, table)
        live.update(table.table())
        trial = run_trial(spec, cell, 0, background, run, times)
    wall = time.perf_counter() - t0
    summary = _summary(settings, trial, times, cell.world.time, wall)
    atomic_write_gif(out / "demo.gif", cell.gif_frames, frame_seconds=0.1)
    atomic_write_json(out / "summary.json", summary)
    ok, grasps = summary["grasps"]
    if trial.fault is not None:
        console.print(f"[red]the trial stopped: {trial.fault}")
    console.print(
        f"{ok}/{grasps} grasps lifted their target, {summary['objects_left']} objects not "
        f"removed; {summary['picks_per_hour']} picks per simulated hour; loop median "
        f"{summary['loop_ms_median']} ms; {cell.world.time:.0f} s simulated in {wall:.0f} s; "
        f"wrote {out}/demo.gif and summary.json"
    )
    return summary


def _summary(
    settings: DemoSettings, trial: TrialRecord, times: StepTimes, sim_s: float, wall_s: float
) -> dict[str, Any]:
    """The demo's ``summary.json``: its settings, rates, every object's fate and attempt."""
    score = rates([trial], specs.get("multi-object"))
    ms = 1000 * np.asarray(times.loop) if times.loop else np.zeros(1)
    return {
        "settings": json.loads(json.dumps(asdict(settings))),
        "grasps": list(score.grasps),
        "grasp_attempts": score.grasps[1],
        "grasp_success": score.grasp_success,
        "lifted_any": score.lifted_any,
        "objects_left": trial.objects_left,
        "remove_completion": trial.success,
        "fates": trial.fates,
        "fault": trial.fault,
        "loop_ms_median": round(float(np.median(ms)), 1),
        "sim_seconds": round(sim_s, 2),
        "picks_per_hour": score.picks_per_hour,
        "phase_seconds": score.phase_seconds,
        "wall_seconds": round(wall_s, 2),
        "attempts": [a.as_dict() for a in trial.attempts],
    }


def _open_viewer(world: Any) -> Any:
    """MuJoCo's passive viewer, when a display exists (else a clear message, no viewer)."""
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        Console(stderr=True).print("[yellow]--viewer needs a display; running headless")
        return None
    import mujoco.viewer

    return mujoco.viewer.launch_passive(world.model, world.data)
