"""Jobs as Ray tasks: on a running cluster (``--address``) or a local Ray instance.

Ray comes with the ``cluster`` extra (``pip install 'decograsp[cluster]'``). Each job is
one task asking for ``threads`` CPUs, so Ray never puts more jobs on a node than it has
cores for; at most ``workers`` run at once. A task pins its threads before it runs the job
and keeps what it caches for the next job in the same Ray worker process. Every node needs
decograsp installed and the model folders the jobs name (the same checkout, or
``DECOGRASP_HOME`` pointing at one: docs/scaling.md).
"""

from __future__ import annotations

import re
import socket
import time
from collections.abc import Callable, Sequence
from typing import Any

from decograsp.errors import ConfigError, MissingDependency
from decograsp.jobs.base import Backend, J, JobFailure, R, attempt, pin_threads


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise MissingDependency(
            "--backend ray needs Ray: pip install 'decograsp[cluster]' (or ray>=2.40)"
        ) from None
    return ray


def _run_one(fn: Callable[[Any], Any], job: Any, threads: int) -> Any:
    """The task: pin threads, run the job, hand back its result or its failure."""
    pin_threads(threads)
    return attempt(fn, job)


CONNECT_TIMEOUT_S = 5.0


def _probe(address: str) -> None:
    """Fail fast on an address nothing listens at (``ray.init`` retries it for minutes).

    Raises:
        ConfigError: ``address`` is not ``[ray://]host:port`` or refuses a TCP connection.
    """
    if address == "auto":  # Ray finds the local head itself, and says so if there is none
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        raise ConfigError(f"--address {address}: expected host:port or ray://host:port")
    try:
        socket.create_connection((host.strip("[]"), int(port)), CONNECT_TIMEOUT_S).close()
    except OSError as e:
        raise ConfigError(f"cannot reach the Ray cluster at {address}: {e}") from None


def check_ray(address: str | None) -> None:
    """Ray is installed, and ``address`` (if any) answers (see :meth:`Backend.check`)."""
    _import_ray()
    if address is not None:
        _probe(address)


def _connect(ray: Any, backend: Backend, threads: int) -> bool:
    """Join the cluster (or start a local instance); whether this call started Ray."""
    if backend.address is not None:
        _probe(backend.address)
    if ray.is_initialized():  # the caller's Ray (a script, a notebook, a test session)
        return False
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
    if backend.address is None:
        kwargs["num_cpus"] = backend.workers * threads
    try:
        ray.init(address=backend.address, **kwargs)
    except (ConnectionError, RuntimeError, ValueError) as e:
        where = backend.address or "a local Ray instance"
        raise ConfigError(f"cannot reach the Ray cluster at {where}: {e}") from None
    return True


def run_on_ray(
    fn: Callable[[J], R],
    jobs: Sequence[J],
    backend: Backend,
    on_result: Callable[[int, R | JobFailure], None],
) -> None:
    """Run the jobs as Ray tasks (see the module docstring)."""
    ray = _import_ray()
    threads = backend.worker_threads()
    started = _connect(ray, backend, threads)
    task = ray.remote(num_cpus=threads, max_retries=0)(_run_one)
    todo = list(range(len(jobs)))[::-1]
    running: dict[Any, tuple[int, float]] = {}  # task ref -> (job index, start time)
    try:
        while todo or running:
            while todo and len(running) < backend.workers:
                index = todo.pop()
                running[task.remote(fn, jobs[index], threads)] = (index, time.monotonic())
            done, _ = ray.wait(
                list(running),
                num_returns=1,
                timeout=backend.wait_s(t0 for _, t0 in running.values()),
            )
            for ref in done:
                index, _ = running.pop(ref)
                on_result(index, _result(ray, ref))
            for ref, (index, t0) in list(running.items()):
                if backend.overdue(t0):
                    ray.cancel(ref, force=True)
                    del running[ref]
                    on_result(index, backend.timed_out())
    finally:
        for ref in running:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def _result(ray: Any, ref: Any) -> Any:
    """A finished task's result, or the failure of a task whose worker crashed."""
    try:
        value = ray.get(ref)
    except Exception as e:  # the worker died (WorkerCrashedError) or Ray lost the task
        lines = [ln.strip() for ln in re.sub(r"\x1b\[[0-9;]*m", "", str(e)).splitlines()]
        cause = next((ln for ln in reversed(lines) if ln), "")
        return JobFailure(f"{type(e).__name__}: {cause}", str(e))
    return value  # the job's result, or the JobFailure the task recorded
