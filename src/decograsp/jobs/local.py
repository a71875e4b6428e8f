"""Jobs in local worker processes, watched: a crash or a hang fails one job, not the run.

Workers are started fresh (``spawn``: no copied GL context, torch state or open files),
pin their threads before importing anything heavy, and stay up for many jobs, so what a
job caches (:func:`~decograsp.jobs.executor.worker_cache`) is made once per worker. The
parent hands out one job per idle worker and waits on the workers' pipes and process
handles at once: a result comes back, a worker dies (its job fails with the exit code and
a new worker takes its place), or a job runs past the timeout (its worker is killed and
replaced).
"""

from __future__ import annotations

import multiprocessing as mp
import time
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any

from decograsp.jobs.base import Backend, J, JobFailure, R, attempt, pin_threads


def _serve(conn: Connection, threads: int) -> None:
    """A worker's life: pin threads, then run jobs until the pipe closes."""
    pin_threads(threads)
    while True:
        try:
            message = conn.recv()
        except EOFError:
            return
        fn, job = message
        conn.send(attempt(fn, job))


class _Worker:
    """One worker process and the job it is running."""

    def __init__(self, context: Any, threads: int) -> None:
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_serve, args=(child, threads), daemon=True)
        self.process.start()
        child.close()
        self.job: int | None = None
        self.started = 0.0

    def give(self, index: int, fn: Callable[[Any], Any], job: Any) -> None:
        self.conn.send((fn, job))
        self.job, self.started = index, time.monotonic()

    def stop(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(timeout=5)
        self.conn.close()


def run_in_processes(
    fn: Callable[[J], R],
    jobs: Sequence[J],
    backend: Backend,
    on_result: Callable[[int, R | JobFailure], None],
) -> None:
    """Run the jobs on ``backend.workers`` local processes (see the module docstring)."""
    context = mp.get_context("spawn")
    threads = backend.worker_threads()

    def fresh() -> _Worker:
        return _Worker(context, threads)

    todo = list(range(len(jobs)))[::-1]  # popped from the end: job order
    workers = [fresh() for _ in range(min(backend.workers, len(jobs)))]

    def give_next(w: _Worker) -> None:
        if todo:
            index = todo.pop()
            w.give(index, fn, jobs[index])

    try:
        for w in workers:
            give_next(w)
        while any(w.job is not None for w in workers):
            busy = [w for w in workers if w.job is not None]
            ready = wait(
                [w.conn for w in busy] + [w.process.sentinel for w in busy],
                timeout=backend.wait_s(w.started for w in busy),
            )
            for k, w in enumerate(workers):
                if w.job is None:
                    continue
                index, failure = w.job, None
                message = _receive(w) if w.conn in ready else _NOTHING
                if message is not _NOTHING:
                    w.job = None
                    on_result(index, message)  # the result, or the job's JobFailure
                elif w.process.sentinel in ready or w.conn in ready:
                    w.process.join(timeout=5)  # the exit code is known once it is reaped
                    failure = JobFailure(f"worker died (exit code {w.process.exitcode})")
                elif backend.overdue(w.started):
                    failure = backend.timed_out()
                else:
                    continue
                if failure is not None:  # the worker is gone or stuck: replace it
                    w.stop()
                    workers[k] = w = fresh()
                    on_result(index, failure)
                give_next(w)
    finally:
        for w in workers:
            w.stop()


_NOTHING = object()  # no answer: the pipe closed under a dying worker


def _receive(w: _Worker) -> Any:
    """The worker's answer, or ``_NOTHING`` when its pipe closed (it died mid-job)."""
    try:
        return w.conn.recv()
    except (EOFError, OSError):
        return _NOTHING
