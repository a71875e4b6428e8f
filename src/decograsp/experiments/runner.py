"""The one trial runner: an experiment spec's trials on a :class:`Cell`, simulated or real.

For every condition (background, speed) and trial the cell sets the scene; the loop
(:class:`~decograsp.loop.system.GraspingSystem`) does the spec's task; the cell says what
happened; the trial is scored (:mod:`decograsp.experiments.scoring`) and the run file
written atomically, so an interrupted run resumes at the next trial when it is started
again with the same settings. The cells: :class:`~decograsp.experiments.sim_cell.SimCell`
(the scene drawn from the seed plan, ground truth decides) and
:class:`~decograsp.experiments.real.RealCell` (the operator sets the scene, the
gripper and perception say what happened).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Protocol

import numpy as np
from tqdm import tqdm

from decograsp.errors import ConfigError
from decograsp.experiments.records import (
    Execution,
    Latency,
    Percentiles,
    RunReport,
    TrialFailure,
    TrialRecord,
    read_run,
    write_run,
)
from decograsp.experiments.scoring import grasps, summarise, target_lifted, trial_goal
from decograsp.experiments.settings import RealRunSettings, RunSettings, settings_from_json
from decograsp.experiments.specs import MAX_FAILURES, ExperimentSpec, Ordering, Task
from decograsp.inputs import check_writable
from decograsp.loop.build import ControllerKind, PerceptionKind
from decograsp.loop.system import GraspingSystem
from decograsp.perception.choose import largest_mask_ratio, named
from decograsp.splits import job_seed
from decograsp.storage import model_folder
from decograsp.types import Attempt, StepTimes


@dataclass(frozen=True)
class TrialStart:
    """A trial's scene, as the cell set it.

    Attributes:
        rng: The trial's generator (scene, semantic targets, random orders, disturbance).
        objects: Objects on the table.
        split: The seed split the scene was drawn from (None: set by hand).
        layout_seed: The scene's seed (None: set by hand).
    """

    rng: np.random.Generator
    objects: int
    split: str | None = None
    layout_seed: int | None = None


@dataclass(frozen=True)
class TrialEnd:
    """What a cell knows at the end of a trial (see :class:`TrialRecord`)."""

    objects_left: int
    left_classes: tuple[str, ...] | None = None
    fates: dict[str, str] | None = None
    sim_seconds: float | None = None
    planned_motions: tuple[str, ...] | None = None


class Cell(Protocol):
    """A grasping cell the runner drives through the trials of a run."""

    backgrounds: tuple[str, ...]  # the conditions it runs every trial on

    def start(self, trial: int, background: str, speed: float | None) -> TrialStart:
        """Set the scene of one trial."""
        ...

    def system(self, on_step: Callable[[], None]) -> GraspingSystem:
        """The loop for this trial."""
        ...

    def present(self) -> list[str]:
        """The classes on the table now (semantic targets are drawn from them)."""
        ...

    def disturb(self, rng: np.random.Generator) -> None:
        """Force the arm to another joint configuration (the disturbance protocol)."""
        ...

    def stop(self) -> None:
        """Release what the trial held (cameras, recordings), also after a failure."""
        ...

    def tally(self, attempts: Sequence[Attempt], system: GraspingSystem) -> TrialEnd:
        """What is left and where everything ended, once the task is done."""
        ...


def run_task(
    spec: ExperimentSpec,
    system: GraspingSystem,
    rng: np.random.Generator,
    present: Callable[[], list[str]],
    n_objects: int,
    ordering: Ordering = Ordering.mask_ratio,
) -> list[Attempt]:
    """The attempts of one trial of ``spec``'s task.

    Args:
        spec: What to do: clear the table, grasp named classes, or one object.
        system: The loop.
        rng: The trial's generator (semantic targets, unordered clearing).
        present: The classes on the table now, for drawing semantic targets.
        n_objects: Objects on the table at the start (caps a clearing run's attempts).
        ordering: Clearing order: largest mask ratio first, or at random.
    """
    if spec.task == Task.clear:
        if ordering == Ordering.mask_ratio:
            choose = largest_mask_ratio
        else:  # ordering off: any detection, drawn at random
            choose = lambda d: d[int(rng.integers(len(d)))] if d else None  # noqa: E731
        return system.clear(choose, MAX_FAILURES, 2 * n_objects)
    if spec.task == Task.semantic:
        attempts = []
        for _ in range(spec.targets_per_trial):
            classes = present()
            if not classes:
                break
            wanted = classes[int(rng.integers(len(classes)))]
            attempts.append(system.grasp(named(wanted, system.robot.state().tcp), wanted))
        return attempts
    return [system.grasp(largest_mask_ratio)]


def run_trial(
    spec: ExperimentSpec,
    cell: Cell,
    trial: int,
    background: str,
    settings: RunSettings | RealRunSettings,
    times: StepTimes,
) -> TrialRecord:
    """One trial on ``cell``, scored; its steps' compute times are added to ``times``."""
    speed = spec.speeds[trial // settings.trials] if spec.speeds else None  # trials per speed
    start = cell.start(trial, background, speed)
    steps, disturbed = 0, False

    def on_step() -> None:
        nonlocal steps, disturbed
        steps += 1
        if steps == spec.disturb_at_step:
            cell.disturb(start.rng)
            disturbed = True

    try:
        system = cell.system(on_step)
        attempts = run_task(spec, system, start.rng, cell.present, start.objects, settings.ordering)
    finally:
        cell.stop()
    times.extend(system.times)
    end = cell.tally(attempts, system)
    record = TrialRecord(
        trial=trial,
        background=background,
        speed=speed,
        objects=start.objects,
        objects_left=end.objects_left,
        disturbed=disturbed,
        attempts=tuple(attempts),
        split=start.split,
        layout_seed=start.layout_seed,
        left_classes=end.left_classes,
        fates=end.fates,
        sim_seconds=end.sim_seconds,
        planned_motions=end.planned_motions,
    )
    closed = grasps(attempts)
    return replace(
        record,
        success=trial_goal(spec, record),
        grasp_attempts=len(closed),
        grasps_succeeded=sum(target_lifted(a) for a in closed),
    )


def run_trials(
    spec: ExperimentSpec,
    settings: RunSettings | RealRunSettings,
    cell: Cell,
    report: RunReport,
    out: Path | None = None,
    progress: bool = True,
) -> RunReport:
    """The trials ``report`` does not hold yet, on every condition; written after each."""
    import torch

    times = StepTimes()
    todo = pending(spec, settings, report)
    if todo:
        report.executions.append(Execution("local", 1, torch.get_num_threads(), 0))
    for background, trial in tqdm(todo, desc=spec.name, disable=not progress):
        record = run_trial(spec, cell, trial, background, settings, times)
        report.latency = latency_report(times)
        add_trial(spec, report, record, out)
    return report


def pending(
    spec: ExperimentSpec, settings: RunSettings | RealRunSettings, report: RunReport
) -> list[tuple[str, int]]:
    """The (background, trial) pairs ``report`` does not hold yet, in seed order."""
    n = settings.trials * max(1, len(spec.speeds))
    done = {(r.background, r.trial) for r in report.trials}
    return [(bg, t) for bg in report.backgrounds for t in range(n) if (bg, t) not in done]


def add_trial(
    spec: ExperimentSpec, report: RunReport, record: TrialRecord | TrialFailure, out: Path | None
) -> None:
    """Merge a finished (or failed) trial into ``report`` in seed order; write the run file.

    A finished trial counts to this invocation's execution (``report.executions[-1]``).
    """
    key = (record.background, record.trial)
    report.failures = [f for f in report.failures if (f.background, f.trial) != key]
    if isinstance(record, TrialFailure):
        report.failures.append(record)
    else:
        report.trials.append(record)
        report.trials.sort(key=lambda r: (report.backgrounds.index(r.background), r.trial))
        report.summary = summarise(report.trials, spec)
        last = report.executions[-1]
        report.executions[-1] = replace(last, trials=last.trials + 1)
    if out is not None:
        write_run(out, report)


def resume_report(
    out: Path | None,
    spec: ExperimentSpec,
    settings: RunSettings | RealRunSettings,
    backgrounds: tuple[str, ...],
) -> RunReport:
    """The run to continue: ``out``'s if it holds this very run, else a fresh one.

    The header records the split and the seeds of its scenes (a simulated run), the
    backgrounds and the speeds. Called before the first trial, it also checks that ``out``
    can be written (creating its folders), so no finished trial is lost to a bad path.

    Raises:
        ConfigError: ``out`` cannot be written, is damaged (never overwritten: one line
            says which file and what to do), or holds another experiment or settings.
    """
    fresh = RunReport(
        experiment=spec.name,
        title=spec.title,
        settings=json.loads(json.dumps(asdict(settings))),  # enums and tuples as JSON reads them
        paper=json.loads(json.dumps(spec.paper)),
        backgrounds=backgrounds,
        speeds=spec.speeds or None,
        models=run_models(settings),
    )
    if isinstance(settings, RunSettings):
        n = settings.trials * max(1, len(spec.speeds))
        last = job_seed(settings.split, settings.seed, n - 1)
        fresh.split = str(settings.split)
        fresh.layout_seeds = (job_seed(settings.split, settings.seed, 0), last)
    if out is None:
        return fresh
    check_writable(out)
    if not out.is_file():
        return fresh
    old = read_run(out)
    # A file written before a setting existed records what it ran with, not today's default.
    recorded = json.loads(json.dumps(asdict(settings_from_json(old.settings))))
    if (old.experiment, recorded, old.speeds, old.backgrounds) != (
        fresh.experiment,
        fresh.settings,
        fresh.speeds,
        fresh.backgrounds,
    ):
        raise ConfigError(
            f"{out} holds a different run ({old.experiment}, {old.settings}, "
            f"backgrounds {list(old.backgrounds)}); choose another --json path"
        )
    # A file from before the record: only a run without models is known to match.
    recorded = {} if old.models is None and not fresh.models else old.models
    if old.trials and recorded != fresh.models:
        raise ConfigError(
            f"{out} holds trials run with other model weights ({old.models or 'not recorded'}, "
            f"now {fresh.models}): their results would mix two models; choose another --json "
            "path, or move the file away to start over"
        )
    old.settings = fresh.settings
    old.models = fresh.models
    return old


def run_models(settings: RunSettings | RealRunSettings) -> dict[str, str]:
    """The sha256 of the weights a run's trials use, from each model folder's manifest.

    Raises:
        CheckpointError: a model folder with no valid manifest.
    """
    from decograsp.perception.checkpoint import SEGMENTER  # torchvision: only when run
    from decograsp.policy.checkpoint import POLICY

    models = {}
    if settings.controller == ControllerKind.policy:
        models["policy"] = POLICY.read_manifest(model_folder(settings.policy_model))["sha256"]
    if settings.perception == PerceptionKind.maskrcnn:
        folder = model_folder(settings.perception_model)
        models["segmenter"] = SEGMENTER.read_manifest(folder)["sha256"]
    return models


def percentiles(seconds: list[float]) -> Percentiles:
    """p50 / p90 / p99 of per-step compute times, in milliseconds."""
    if not seconds:
        return {}
    ms = 1000 * np.asarray(seconds)
    return {f"p{q}": round(float(np.percentile(ms, q)), 1) for q in (50, 90, 99)}


def latency_report(times: StepTimes) -> Latency:
    """``loop_ms`` (perception + policy, the latency target) and ``stage_ms`` percentiles."""
    return Latency(
        loop_ms=percentiles(times.loop),
        stage_ms={
            "frame": percentiles(times.frame),
            "perception": percentiles(times.perception),
            "policy": percentiles(times.policy),
        },
    )
