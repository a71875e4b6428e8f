"""How independent jobs run: the backend settings, a job's failure, and :func:`run_jobs`.

A job function takes one picklable job and returns a picklable result; it must be a
module-level function (workers import it by name). Expensive set-up a job needs (models,
a simulated world) is made once per worker with :func:`worker_cache`. Results are handed
to ``on_result`` as they arrive, in completion order, with the job's index; a job that
raises, crashes its worker or runs past the timeout is a :class:`JobFailure` there, and
the other jobs go on.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from tqdm import tqdm

from decograsp.errors import JobsFailed
from decograsp.jobs.base import Backend, BackendKind, J, JobFailure, R

_CACHE: dict[tuple[str, str], Any] = {}


def check_backend(backend: Backend) -> None:
    """Fail now, before any work, where the backend cannot run: Ray missing or unreachable.

    Raises:
        MissingDependency: ``ray`` asked for and not installed.
        ConfigError: a cluster address that is malformed or does not answer.
    """
    if backend.kind == BackendKind.ray:
        from decograsp.jobs.ray_backend import check_ray

        check_ray(backend.address)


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
