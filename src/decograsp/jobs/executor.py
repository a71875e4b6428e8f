"""How independent jobs run: the backend settings, a job's failure, and :func:`run_jobs`.

A job function takes one picklable job and returns a picklable result; it must be a
module-level function (workers import it by name). Expensive set-up a job needs (models,
a simulated world) is made once per worker with :func:`worker_cache`. Results are handed
to ``on_result`` as they arrive, in completion order, with the job's index; a job that
raises, crashes its worker or runs past the timeout is a :class:`JobFailure` there, and
the other jobs go on.
"""

from __future__ import annotations

import os
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, TypeVar

from tqdm import tqdm

from decograsp.errors import ConfigError, JobsFailed

J = TypeVar("J")
R = TypeVar("R")

MAX_TIMEOUT_S = 7 * 24 * 3600.0  # a week: a longer limit is no limit (and may overflow a wait)

_CACHE: dict[tuple[str, str], Any] = {}


class BackendKind(StrEnum):
    """Where the jobs run."""

    local = "local"  # this process (1 worker) or local worker processes
    ray = "ray"  # Ray tasks on a running cluster, or on a local Ray instance


@dataclass(frozen=True)
class Backend:
    """How to run a set of jobs.

    Attributes:
        kind: Local processes or Ray.
        workers: Jobs at once. 1 with ``local``: in this process, as a serial run.
        threads: Torch / OpenMP / Mesa threads per worker; None: the cores shared out
            (at least 1 each), or torch's setting in this process for a serial run.
        address: A Ray cluster (``ray://host:10001`` or ``host:6379``); None: start a
            local Ray instance with ``workers * threads`` CPUs.
        timeout_s: A job running longer is stopped and recorded as failed (None: no limit).
    """

    kind: BackendKind = BackendKind.local
    workers: int = 1
    threads: int | None = None
    address: str | None = None
    timeout_s: float | None = None

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise ConfigError(f"--workers {self.workers}: at least 1")
        if self.threads is not None and self.threads < 1:
            raise ConfigError(f"--threads {self.threads}: at least 1 per worker")
        if self.timeout_s is not None and not 0 < self.timeout_s <= MAX_TIMEOUT_S:
            raise ConfigError(
                f"--job-timeout {self.timeout_s}: a positive number of seconds, at most "
                f"{MAX_TIMEOUT_S:g} (a week)"
            )
        if self.address is not None and self.kind != BackendKind.ray:
            raise ConfigError("--address names a Ray cluster: use it with --backend ray")

    @property
    def serial(self) -> bool:
        """One job at a time, in this process: exactly the run without workers."""
        return self.kind == BackendKind.local and self.workers == 1

    def check(self) -> None:
        """Fail now, before any work, where the backend cannot run: Ray missing or unreachable.

        Raises:
            MissingDependency: ``ray`` asked for and not installed.
            ConfigError: a cluster address that is malformed or does not answer.
        """
        if self.kind == BackendKind.ray:
            from decograsp.jobs.ray_backend import check_ray

            check_ray(self.address)

    def overdue(self, started: float) -> bool:
        """Whether a job started at ``started`` (``time.monotonic()``) is past the timeout."""
        return self.timeout_s is not None and time.monotonic() - started > self.timeout_s

    def wait_s(self, starts: Iterable[float]) -> float | None:
        """How long to wait for a result before the first of the running jobs is overdue."""
        if self.timeout_s is None:
            return None
        now = time.monotonic()
        return max(0.0, min(t + self.timeout_s - now for t in starts)) + 0.01

    def timed_out(self) -> JobFailure:
        """The failure of a job stopped at the timeout."""
        return JobFailure(f"timed out after {self.timeout_s:g} s")

    def worker_threads(self) -> int:
        """Threads each worker pins: as asked, else this machine's cores shared out."""
        if self.threads is not None:
            return self.threads
        return max(1, (os.cpu_count() or 1) // self.workers)


@dataclass(frozen=True)
class JobFailure:
    """A job that did not return: its error, as the worker (or the watchdog) saw it.

    Attributes:
        error: One line: the exception, the worker's exit, or the timeout.
        detail: The traceback, where there is one.
    """

    error: str
    detail: str = ""

    @classmethod
    def of(cls, e: BaseException) -> JobFailure:
        """The failure of a job that raised ``e``."""
        return cls(f"{type(e).__name__}: {e}", traceback.format_exc())


def attempt(fn: Callable[[J], R], job: J) -> R | JobFailure:
    """A worker's run of one job: its result, or its failure (the worker goes on)."""
    try:
        return fn(job)
    except BaseException as e:  # recorded for the parent, whatever it was
        return JobFailure.of(e)


def pin_threads(threads: int) -> None:
    """Limit this process to ``threads`` compute threads (torch, OpenMP, BLAS, Mesa).

    The environment variables only reach libraries loaded after this call: a worker calls
    it first thing. Torch, if already loaded, is set directly.
    """
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "LP_NUM_THREADS"):
        os.environ[var] = str(threads)
    os.environ.setdefault("MUJOCO_GL", "egl")  # the GL context itself is made lazily, per use
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(threads)


def worker_cache(kind: str, key: str, make: Callable[[], R]) -> R:
    """``make()`` once per worker process and ``(kind, key)`` (models, worlds, samplers).

    ``key`` names what ``make`` depends on (e.g. the repr of frozen settings). A worker
    keeps one object of each kind: a new key (the next run of a suite on a long-lived Ray
    worker) drops the old one.
    """
    k = (kind, key)
    if k not in _CACHE:
        drop_cached(kind)
        _CACHE[k] = make()
    return _CACHE[k]  # type: ignore[no-any-return]


def drop_cached(kind: str) -> list[Any]:
    """Forget this process's cached ``kind`` objects and return them (to close them)."""
    keys = [k for k in _CACHE if k[0] == kind]
    return [_CACHE.pop(k) for k in keys]


def run_jobs(
    fn: Callable[[J], R],
    jobs: Sequence[J],
    backend: Backend,
    on_result: Callable[[int, R | JobFailure], None],
) -> None:
    """Run ``fn`` on every job on ``backend``; ``on_result(index, result)`` as each ends.

    A serial backend runs the jobs in order in this process and lets a job's exception
    propagate (today's behaviour); with workers, a failure is handed on as a
    :class:`JobFailure` and the other jobs go on.

    Raises:
        ConfigError: Ray asked for but not installed, or a cluster that does not answer.
    """
    if backend.serial:
        for i, job in enumerate(jobs):
            on_result(i, fn(job))
        return
    if not jobs:
        return
    if backend.kind == BackendKind.ray:
        from decograsp.jobs.ray_backend import run_on_ray

        run_on_ray(fn, jobs, backend, on_result)
        return
    from decograsp.jobs.local import run_in_processes

    run_in_processes(fn, jobs, backend, on_result)


def gather(
    fn: Callable[[J], R],
    jobs: Sequence[J],
    backend: Backend,
    what: str,
    progress: bool = True,
) -> list[R]:
    """Every job's result, in job order, with a progress bar of ``what`` (e.g. "episodes").

    Raises:
        JobsFailed: some jobs failed; the message counts them and names the first.
    """
    results: dict[int, R | JobFailure] = {}
    with tqdm(total=len(jobs), desc=what, disable=not progress) as bar:

        def done(i: int, result: R | JobFailure) -> None:
            results[i] = result
            bar.update()

        run_jobs(fn, jobs, backend, done)
    failed = {i: r for i, r in results.items() if isinstance(r, JobFailure)}
    if failed:
        first = min(failed)
        raise JobsFailed(
            f"{len(failed)} of {len(jobs)} {what} failed ({what} #{first}: "
            f"{failed[first].error}); rerun to retry"
        )
    return [r for _, r in sorted(results.items()) if not isinstance(r, JobFailure)]
