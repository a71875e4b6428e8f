"""Simulated trials as independent jobs: on local worker processes or Ray, as a serial run.

Trial ``i`` draws its scene from its seed alone and each trial resets its world, so a
trial's record does not depend on the worker that runs it or on the trials before it. A
worker builds one cell with the run's cell factory (a
:class:`~decograsp.experiments.sim_cell.SimCell`: the models loaded once, one world per
background) and runs the trials it is handed; the parent merges the
records in seed order and writes the run file after each, as a serial run does. A trial
whose worker fails is recorded in the run's ``failures`` and retried by the next run of
the same command.

A run whose latency is the measurement (moving objects with the measured loop latency)
keeps its cores to itself: with other workers beside it, its compute times, and so the
distance the object moves per step, would be those of a shared machine.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from decograsp.errors import ConfigError
from decograsp.experiments.records import Execution, RunReport, TrialFailure, TrialRecord
from decograsp.experiments.runner import Cell, add_trial, pending, run_trial
from decograsp.experiments.settings import RunSettings
from decograsp.experiments.specs import ExperimentSpec, Task
from decograsp.jobs.base import Backend, JobFailure
from decograsp.jobs.executor import run_jobs, worker_cache
from decograsp.types import StepTimes


def timing_sensitive(spec: ExperimentSpec, settings: RunSettings) -> bool:
    """Whether the run's results depend on its compute times (moving, measured latency)."""
    return spec.task == Task.moving and settings.latency_ms is None


def check_sharing(
    spec: ExperimentSpec, settings: RunSettings, backend: Backend, share_cores: bool
) -> None:
    """Refuse to run a timing-sensitive run beside other workers unless told to.

    Raises:
        ConfigError: a timing-sensitive run with workers, without ``share_cores``.
    """
    if timing_sensitive(spec, settings) and not backend.serial and not share_cores:
        raise ConfigError(
            f"{spec.name} with the measured latency times its loop: run it with --workers 1, "
            "fix the latency with --latency-ms, or pass --share-cores to measure it shared"
        )


# A run's cells: (spec, settings, video folder, video name) -> a cell; picklable (a class
# or a module-level function), since each worker makes its own.
CellFactory = Callable[[ExperimentSpec, RunSettings, Path | None, str | None], Cell]


@dataclass(frozen=True)
class TrialJob:
    """One trial of a run: everything a worker needs to run it."""

    make_cell: CellFactory
    spec: ExperimentSpec
    settings: RunSettings
    video_dir: str | None
    video_name: str | None
    background: str
    trial: int


def run_trial_job(job: TrialJob) -> tuple[TrialRecord, StepTimes]:
    """Run one trial on this worker's cell for the run (made at its first trial)."""
    video_dir = None if job.video_dir is None else Path(job.video_dir)
    cell = worker_cache(
        "sim-cell",
        repr((job.spec, job.settings, job.video_dir, job.video_name)),
        lambda: job.make_cell(job.spec, job.settings, video_dir, job.video_name),
    )
    times = StepTimes()
    return run_trial(job.spec, cell, job.trial, job.background, job.settings, times), times


def run_parallel(
    spec: ExperimentSpec,
    settings: RunSettings,
    report: RunReport,
    backend: Backend,
    make_cell: CellFactory,
    out: Path | None = None,
    video_dir: Path | None = None,
    progress: bool = True,
) -> RunReport:
    """The trials ``report`` does not hold yet, as jobs on ``backend``; merged in seed order.

    Each worker runs its trials on one cell from ``make_cell``.
    """
    todo = pending(spec, settings, report)
    if not todo:
        return report
    name = out.stem if out is not None else None
    folder = None if video_dir is None else str(video_dir)
    jobs = [TrialJob(make_cell, spec, settings, folder, name, bg, t) for bg, t in todo]
    report.executions.append(
        Execution(str(backend.kind), backend.workers, backend.worker_threads(), 0)
    )
    bar = tqdm(total=len(jobs), desc=spec.name, disable=not progress)

    def done(index: int, result: tuple[TrialRecord, StepTimes] | JobFailure) -> None:
        background, trial = todo[index]
        if isinstance(result, JobFailure):
            add_trial(spec, report, TrialFailure(background, trial, result.error), out)
        else:
            add_trial(spec, report, result[0], out, result[1])
        bar.update()

    with bar:
        run_jobs(run_trial_job, jobs, backend, done)
    return report
