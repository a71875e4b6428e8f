"""What every job backend shares: the backend settings, a job's failure, a worker's run.

:mod:`decograsp.jobs.executor` dispatches on :class:`Backend` to this process, local worker
processes (:mod:`decograsp.jobs.local`) or Ray (:mod:`decograsp.jobs.ray_backend`); both
backends build on this module, never on the dispatcher.
"""

from __future__ import annotations

import os
import sys
import time
import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from enum import StrEnum
from typing import TypeVar

from decograsp.errors import ConfigError

J = TypeVar("J")
R = TypeVar("R")

MAX_TIMEOUT_S = 7 * 24 * 3600.0  # a week: a longer limit is no limit (and may overflow a wait)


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
