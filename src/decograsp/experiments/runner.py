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

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Protocol

import numpy as np
from tqdm import tqdm

from decograsp.experiments import ledger
from decograsp.experiments.records import (
    Execution,
    Latency,
    RunReport,
    TrialFailure,
    TrialRecord,
    write_run,
)
from decograsp.experiments.resume import scoring_of
from decograsp.experiments.scoring import grasps, summarise, target_lifted, trial_goal
from decograsp.experiments.settings import RealRunSettings, RunSettings
from decograsp.experiments.specs import MAX_FAILURES, ExperimentSpec, Ordering, Task
from decograsp.loop.system import GraspingSystem
from decograsp.perception.choose import largest_mask_ratio, named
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
    phase_seconds: dict[str, float] | None = None
    planned_motions: tuple[str, ...] | None = None


class Cell(Protocol):
    """A grasping cell the runner drives through the trials of a run."""

    backgrounds: tuple[str, ...]  # the conditions it runs every trial on
    stops_on_fault: bool  # a trial's fault ends the run (a real arm), once it is recorded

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
    attempts: list[Attempt] | None = None,
) -> list[Attempt]:
    """The attempts of one trial of ``spec``'s task.

    Args:
        spec: What to do: clear the table, grasp named classes, or one object.
        system: The loop.
        rng: The trial's generator (semantic targets, unordered clearing).
        present: The classes on the table now, for drawing semantic targets.
        n_objects: Objects on the table at the start (caps a clearing run's attempts).
        ordering: Clearing order: largest mask ratio first, or at random.
        attempts: Where each attempt is appended as it ends (kept if the trial raises).
    """
    attempts = [] if attempts is None else attempts
    if spec.task == Task.clear:
        if ordering == Ordering.mask_ratio:
            choose = largest_mask_ratio
        else:  # ordering off: any detection, drawn at random
            choose = lambda d: d[int(rng.integers(len(d)))] if d else None  # noqa: E731
        system.clear(choose, MAX_FAILURES, 2 * n_objects, on_attempt=attempts.append)
        return attempts
    if spec.task == Task.semantic:
        for _ in range(spec.targets_per_trial):
            classes = present()
            if not classes:
                break
            wanted = classes[int(rng.integers(len(classes)))]
            attempts.append(system.grasp(named(wanted, system.robot.state().tcp), wanted))
        return attempts
    attempts.append(system.grasp(largest_mask_ratio))
    return attempts


def run_trial(
    spec: ExperimentSpec,
    cell: Cell,
    trial: int,
    background: str,
    settings: RunSettings | RealRunSettings,
    times: StepTimes,
) -> TrialRecord:
    """One trial on ``cell``, scored; its steps' compute times are added to ``times``.

    A trial that raises (a safety stop, a physics fault, any error of the loop) is a
    failed trial, recorded with its ``fault`` and the attempts it finished: what a real
    cell's operator would write down. Only the process dying leaves it unrecorded.

    Raises:
        FaultedTrial: the trial faulted on a cell that ``stops_on_fault`` (its record
            attached, the error as its cause).
    """
    speed = spec.speeds[trial // settings.trials] if spec.speeds else None  # trials per speed
    start = cell.start(trial, background, speed)
    steps, disturbed = 0, False
    attempts: list[Attempt] = []
    system: GraspingSystem | None = None
    fault: str | None = None
    error: Exception | None = None

    def on_step() -> None:
        nonlocal steps, disturbed
        steps += 1
        if steps == spec.disturb_at_step:
            cell.disturb(start.rng)
            disturbed = True

    try:
        system = cell.system(on_step)
        run_task(spec, system, start.rng, cell.present, start.objects, settings.ordering, attempts)
    except Exception as e:  # every fault is a result, listed by its cause
        fault, error = f"{type(e).__name__}: {e}".splitlines()[0][:300], e
    finally:
        cell.stop()
    end = TrialEnd(objects_left=start.objects)
    if system is not None:
        times.extend(system.times)
        if system.passes is not None:
            times.passes += system.passes.seconds
        try:
            end = cell.tally(attempts, system)
        except Exception:  # a broken world after a fault: nothing more is known
            if fault is None:
                raise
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
        phase_seconds=end.phase_seconds,
        planned_motions=end.planned_motions,
        fault=fault,
    )
    closed = grasps(attempts)
    record = replace(
        record,
        success=fault is None and trial_goal(spec, record),
        grasp_attempts=len(closed),
        grasps_succeeded=sum(target_lifted(a) for a in closed),
    )
    if error is not None and cell.stops_on_fault:
        raise FaultedTrial(record) from error
    return record


class FaultedTrial(Exception):
    """A trial's fault that ends the run, carrying the trial's record to keep."""

    def __init__(self, record: TrialRecord) -> None:
        super().__init__(record.fault)
        self.record = record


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

    todo = pending(spec, settings, report)
    if todo:
        report.executions.append(Execution("local", 1, torch.get_num_threads(), 0))
    for background, trial in tqdm(todo, desc=spec.name, disable=not progress):
        times = StepTimes()
        try:
            record = run_trial(spec, cell, trial, background, settings, times)
        except FaultedTrial as stop:  # recorded as failed, then the run ends with the fault
            add_trial(spec, report, stop.record, out, times)
            assert stop.__cause__ is not None
            raise stop.__cause__ from None
        add_trial(spec, report, record, out, times)
    return report


def pending(
    spec: ExperimentSpec, settings: RunSettings | RealRunSettings, report: RunReport
) -> list[tuple[str, int]]:
    """The (background, trial) pairs ``report`` does not hold yet, in seed order."""
    n = settings.trials * max(1, len(spec.speeds))
    done = {(r.background, r.trial) for r in report.trials}
    return [(bg, t) for bg in report.backgrounds for t in range(n) if (bg, t) not in done]


def add_trial(
    spec: ExperimentSpec,
    report: RunReport,
    record: TrialRecord | TrialFailure,
    out: Path | None,
    times: StepTimes | None = None,
) -> None:
    """Merge a finished (or failed) trial into ``report`` in seed order; write the run file.

    A finished trial counts to this invocation's execution (``report.executions[-1]``),
    and its step ``times`` to the run's counts, so that the latency covers every
    invocation of a resumed run. A test-split run's scoring is entered in the ledger of
    ``out``'s folder (:mod:`decograsp.experiments.ledger`).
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
        if times is not None:
            count_steps(report.step_counts, times)
            report.latency = latency_of(report.step_counts)
    if out is not None:
        if report.test_seed is not None:
            ledger.record(out.parent, scoring_of(report, out.name))
        write_run(out, report)


def count_steps(counts: dict[str, dict[str, int]], times: StepTimes) -> None:
    """Add ``times`` to ``counts``: per stage, steps by their time to 0.1 ms."""
    for stage, seconds in times.stages().items():
        bucket = counts.setdefault(stage, {})
        for s in seconds:
            key = f"{1000 * s:.1f}"
            bucket[key] = bucket.get(key, 0) + 1


def latency_of(counts: dict[str, dict[str, int]]) -> Latency:
    """``loop_ms`` (perception + policy, the latency target) and ``stage_ms`` percentiles."""
    stages = {}
    for stage, bucket in counts.items():
        if bucket:
            ms = np.repeat(np.array([float(k) for k in bucket]), list(bucket.values()))
            stages[stage] = {f"p{q}": round(float(np.percentile(ms, q)), 1) for q in (50, 90, 99)}
    loop = stages.pop("loop", {})
    return Latency(loop_ms=loop, stage_ms=stages)
