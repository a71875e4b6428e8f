"""The job executor: local worker processes and Ray give the serial results; faults stay local."""

import os
import sys
import time

import pytest
from typer.testing import CliRunner

from decograsp.cli import app
from decograsp.errors import ConfigError, MissingDependency
from decograsp.jobs.base import Backend, BackendKind, JobFailure
from decograsp.jobs.executor import run_jobs, worker_cache


def square(x: int) -> tuple[int, int]:
    calls = worker_cache("test", "calls", lambda: [0])
    calls[0] += 1  # made once per worker: counts the jobs this worker ran
    return x * x, os.getpid()


def threads_seen(_: int) -> tuple[str, int]:
    import torch

    return os.environ["OMP_NUM_THREADS"], torch.get_num_threads()


def misbehave(x: int) -> int:
    if x == 1:
        raise ValueError("bad job")
    if x == 2:
        os._exit(3)  # the worker dies under the job
    if x == 3:
        time.sleep(60)  # hangs past the timeout
    return x


def collect(fn, jobs, backend) -> dict[int, object]:
    out: dict[int, object] = {}
    run_jobs(fn, jobs, backend, lambda i, r: out.__setitem__(i, r))
    return out


def test_serial_runs_in_this_process_in_order() -> None:
    seen: list[int] = []
    run_jobs(square, [3, 1, 2], Backend(), lambda i, r: seen.append(i))
    assert seen == [0, 1, 2]
    with pytest.raises(ValueError, match="bad job"):  # a serial run fails as it always did
        run_jobs(misbehave, [1], Backend(), lambda i, r: None)


def test_local_workers_give_the_serial_results_from_other_processes() -> None:
    out = collect(square, list(range(6)), Backend(workers=2, threads=1))
    assert [out[i][0] for i in range(6)] == [i * i for i in range(6)]
    pids = {r[1] for r in out.values()}
    assert os.getpid() not in pids and len(pids) == 2
    assert set(collect(threads_seen, [0, 1], Backend(workers=2, threads=1)).values()) == {("1", 1)}


def test_a_failing_crashing_or_hanging_job_is_recorded_and_the_others_finish() -> None:
    out = collect(misbehave, [0, 1, 2, 3, 4, 5], Backend(workers=2, threads=1, timeout_s=8))
    assert [out[i] for i in (0, 4, 5)] == [0, 4, 5]
    failures = {i: r for i, r in out.items() if isinstance(r, JobFailure)}
    assert set(failures) == {1, 2, 3}
    assert "ValueError: bad job" in failures[1].error and "Traceback" in failures[1].detail
    assert "exit code 3" in failures[2].error
    assert "timed out after 8 s" in failures[3].error


def test_bad_settings_are_refused_in_one_line() -> None:
    with pytest.raises(ConfigError, match="at least 1"):
        Backend(workers=0)
    with pytest.raises(ConfigError, match="with --backend ray"):
        Backend(address="10.0.0.1:6379")


def test_ray_tasks_give_the_serial_results_and_record_failures(local_ray) -> None:
    # Ray workers import job functions by module name; this test module is not installed.
    local_ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    backend = Backend(BackendKind.ray, workers=2, threads=1, timeout_s=15)
    out = collect(square, list(range(4)), backend)
    assert [out[i][0] for i in range(4)] == [0, 1, 4, 9]
    assert os.getpid() not in {r[1] for r in out.values()}
    assert set(collect(threads_seen, [0, 1], backend).values()) == {("1", 1)}
    out = collect(misbehave, [0, 1, 2, 3, 4], backend)
    assert out[0] == 0 and out[4] == 4
    assert "bad job" in out[1].error and isinstance(out[2], JobFailure)
    assert "timed out after 15 s" in out[3].error


def test_a_cluster_that_does_not_answer_is_one_clear_error() -> None:
    pytest.importorskip("ray")
    backend = Backend(BackendKind.ray, workers=1, address="127.0.0.1:1")
    with pytest.raises(ConfigError, match=r"cannot reach the Ray cluster at 127\.0\.0\.1:1"):
        run_jobs(square, [1], backend, lambda i, r: None)
    with pytest.raises(ConfigError, match="expected host:port"):
        run_jobs(square, [1], Backend(BackendKind.ray, address="headnode"), lambda i, r: None)


def test_the_command_line_says_so_in_one_line_before_any_work(tmp_path) -> None:
    pytest.importorskip("ray")
    command = ["data", "generate", "--out", str(tmp_path / "d"), "--images", "2"]
    result = CliRunner().invoke(app, [*command, "--backend", "ray", "--address", "127.0.0.1:1"])
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert result.output.startswith("error: cannot reach the Ray cluster at 127.0.0.1:1")
    assert not (tmp_path / "d").exists()
    result = CliRunner().invoke(app, [*command, "--address", "127.0.0.1:6379"])
    assert result.exit_code == 2 and "use it with --backend ray" in result.output


def test_ray_missing_is_one_clear_error(monkeypatch) -> None:
    import builtins

    real_import = builtins.__import__

    def no_ray(name, *args, **kwargs):
        if name == "ray":
            raise ImportError("no ray")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(MissingDependency, match=r"decograsp\[cluster\]"):
        run_jobs(square, [1], Backend(BackendKind.ray, workers=2), lambda i, r: None)
