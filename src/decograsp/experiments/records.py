"""The typed records of an experiment run, and their JSON form (one function each way).

A run file holds a :class:`RunReport`: the header (what ran, with which settings, on which
scenes), every :class:`TrialRecord` with its attempts (:class:`~decograsp.types.Attempt`,
the loop's own record), the :class:`Summary` of rates (:mod:`decograsp.experiments.scoring`
defines each) and the loop's latency percentiles. The runners, the report and the demo all
use these types; :func:`run_to_json` and :func:`run_from_json` are the only places that
know the file layout: the header, summary and latency fields at the top level beside
``trials``, every field written (null: unknown, or not applicable to the task).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, TypeVar

from decograsp.errors import ConfigError
from decograsp.inputs import read_json
from decograsp.storage import atomic_write_json
from decograsp.types import Attempt, Fate

# What JSON can hold: settings and the paper's figures are kept as such.
JSON = str | int | float | bool | None | list["JSON"] | dict[str, "JSON"]
Count = tuple[int, int]  # (k, n): a count and its denominator
Percentiles = dict[str, float]  # "p50", "p90", "p99" -> milliseconds


@dataclass(frozen=True)
class TrialRecord:
    """One trial: the scene, every attempt, and what ground truth says happened.

    Attributes:
        trial: Index within its condition's run (the seed plan's job index).
        background: Table colour of the scene ("real" on a real cell).
        speed: Belt speed of a moving trial, m/s.
        objects: Objects on the table at the start.
        objects_left: Objects still on the table at the end (a real cell: what
            perception sees from home).
        disturbed: The arm was forced to another configuration mid-approach.
        attempts: Every grasp attempt, in order.
        success: The trial reached its goal (:func:`~decograsp.experiments.scoring.trial_goal`).
        grasp_attempts: Attempts in which the gripper closed.
        grasps_succeeded: Of those, grasps that lifted their target.
        split: The seed split the scene was drawn from (None on a real cell).
        layout_seed: The scene's seed (None on a real cell).
        left_classes: Classes of the objects left (simulation).
        fates: Instance -> fate (:class:`~decograsp.types.Fate`; simulation).
        sim_seconds: Simulated duration: arm motion plus the loop's compute (simulation).
        phase_seconds: Those seconds by phase of a pick (:mod:`decograsp.robots.phases`).
        planned_motions: Every motion sent or, in a dry run, planned (a real cell).
        fault: Why the trial ended early, when it raised (``SafetyViolation: ...``, a
            physics fault): a failed trial, counted in every rate; None: it ran to its end.
    """

    trial: int
    background: str
    speed: float | None
    objects: int
    objects_left: int
    disturbed: bool
    attempts: tuple[Attempt, ...]
    success: bool = False
    grasp_attempts: int = 0
    grasps_succeeded: int = 0
    split: str | None = None
    layout_seed: int | None = None
    left_classes: tuple[str, ...] | None = None
    fates: dict[str, Fate] | None = None
    sim_seconds: float | None = None
    phase_seconds: dict[str, float] | None = None
    planned_motions: tuple[str, ...] | None = None
    fault: str | None = None

    def __post_init__(self) -> None:
        if self.fates is not None:  # a run file's strings
            object.__setattr__(self, "fates", {n: Fate(f) for n, f in self.fates.items()})


@dataclass(frozen=True)
class Rates:
    """The rates of :data:`~decograsp.experiments.scoring.DEFINITIONS` over some trials.

    Every rate comes with its counts; a rate that does not apply to the task is None.
    """

    n_trials: int
    success_rate: float
    grasp_success: float
    grasps: Count
    lifted_any: float
    no_grasp_rate: float
    no_grasps: Count
    remove_completion: float | None = None
    cleared: Count | None = None
    strict_completion: float | None = None
    strictly_cleared: Count | None = None
    named_success: float | None = None
    named_targets: Count | None = None
    sim_seconds: float | None = None
    picks_per_hour: float | None = None
    picks: int | None = None
    phase_seconds: dict[str, float] | None = None
    fates: dict[str, int] | None = None
    faults: dict[str, int] | None = None

    def counts(self, rate: str) -> tuple[int, int] | None:
        """``(k, n)`` behind ``rate``: its own counts, or the trials a success rate is of."""
        if getattr(self, rate, None) is None:
            return None
        if rate == "success_rate":
            return round(self.success_rate * self.n_trials), self.n_trials
        count = getattr(self, _COUNTS.get(rate, ""), None)
        return None if count is None else (count[0], count[1])


_COUNTS = {  # a rate -> the field holding its counts
    "grasp_success": "grasps",
    "no_grasp_rate": "no_grasps",
    "remove_completion": "cleared",
    "strict_completion": "strictly_cleared",
    "named_success": "named_targets",
}


@dataclass(frozen=True)
class Summary(Rates):
    """The rates over a whole run, and broken down by condition."""

    per_background: dict[str, Rates] | None = None
    per_speed: dict[str, Rates] | None = None  # "0.05" -> the rates at 5 cm/s
    recovery_rate: float | None = None
    n_disturbed: int | None = None
    undisturbed_failures: Count | None = None


@dataclass(frozen=True)
class Latency:
    """Percentiles of the loop's compute per control step, milliseconds.

    ``stage_ms`` holds ``frame``, ``perception`` and ``policy`` per step; with detection
    passes at their own rate also ``pass`` (each Mask R-CNN pass) and ``age`` (how old
    the detection a step's action rests on is when the action is sent).
    """

    loop_ms: Percentiles = field(default_factory=dict)  # perception + policy
    stage_ms: dict[str, Percentiles] = field(default_factory=dict)


@dataclass(frozen=True)
class TrialFailure:
    """A trial that did not finish on its worker; a rerun of the command retries it.

    Attributes:
        background: Its condition's table.
        trial: Its index (as in :class:`TrialRecord`).
        error: One line: the exception, the worker's exit or the timeout.
    """

    background: str
    trial: int
    error: str


@dataclass(frozen=True)
class Execution:
    """How one invocation of a run executed its trials (a resumed run adds one each time).

    Attributes:
        backend: ``local`` or ``ray``.
        workers: Trials at once (1: in the command's own process).
        threads: Torch / OpenMP threads per worker.
        trials: Trials this invocation finished.
    """

    backend: str
    workers: int
    threads: int
    trials: int


@dataclass
class RunReport:
    """One run of one experiment: header, trials (appended as they end), summary.

    Attributes:
        experiment: The spec's name.
        title: The spec's title.
        settings: The run's settings as recorded (what a resumed run must match).
        paper: The paper's figures for this experiment.
        backgrounds: The tables the trials ran on.
        speeds: Belt speeds of a moving experiment.
        split: The seed split of the scenes (None on a real cell).
        layout_seeds: First and last scene seed.
        trials: Every finished trial.
        summary: The rates over ``trials`` (None before the first).
        latency: Compute-time percentiles over every control step.
        failures: Trials whose worker failed, not yet retried (not in ``trials``).
        executions: Backend, workers and threads of each invocation that ran trials.
        models: The sha256 of the weights each trial ran with, by model folder kind
            (``policy``, ``segmenter``; none for the scripted controller or the true
            masks); None in files written before it was recorded.
        step_counts: Every step's time by stage, to 0.1 ms, counted (``"12.3"`` -> steps),
            over every invocation of the run: ``latency`` is computed from it.
        test_seed: The test seed of a test-split run (None: another split).
        source: Fingerprint of the code that made the results
            (:func:`~decograsp.experiments.ledger.measured_source`).
        commit: The git commit it ran at (``+dirty``: uncommitted changes).
        scored_at: When its test scenes were admitted to the ledger (UTC).
        seen: Its scenes were scored before with other code (``--rescore``).
    """

    experiment: str
    title: str
    settings: dict[str, JSON]
    paper: dict[str, JSON]
    backgrounds: tuple[str, ...]
    speeds: tuple[float, ...] | None = None
    split: str | None = None
    layout_seeds: Count | None = None
    trials: list[TrialRecord] = field(default_factory=list)
    summary: Summary | None = None
    latency: Latency = field(default_factory=Latency)
    failures: list[TrialFailure] = field(default_factory=list)
    executions: list[Execution] = field(default_factory=list)
    models: dict[str, str] | None = None
    step_counts: dict[str, dict[str, int]] = field(default_factory=dict)
    test_seed: int | None = None
    source: str | None = None
    commit: str | None = None
    scored_at: str | None = None
    seen: bool = False


def _plain(value: Any) -> JSON:
    """A record as JSON values: dataclasses as objects, tuples as lists."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


def run_to_json(report: RunReport) -> dict[str, JSON]:
    """The run file's content (the layout the module docstring describes)."""
    out = {f.name: _plain(getattr(report, f.name)) for f in fields(report)}
    summary, latency = out.pop("summary") or {}, out.pop("latency")
    return {**out, **summary, **latency}


T = TypeVar("T")
_LISTS = ("trials", "failures", "executions")  # RunReport's lists (appended to)


def _build(cls: type[T], d: Mapping[str, Any], **nested: Any) -> T:
    """``cls`` from the JSON object ``d``: lists back to tuples, missing fields defaulted."""
    kwargs: dict[str, Any] = {}
    for f in fields(cls):
        if f.name in nested:
            kwargs[f.name] = nested[f.name]
        elif f.name in d:
            v = d[f.name]
            kwargs[f.name] = tuple(v) if isinstance(v, list) and f.name not in _LISTS else v
    return cls(**kwargs)


def run_from_json(d: Mapping[str, Any]) -> RunReport:
    """A run file's :class:`RunReport` (older files lack some fields: they read as None).

    Raises:
        ConfigError: not a run file.
    """
    if "experiment" not in d or "trials" not in d:
        raise ConfigError("not an experiment run file (no experiment or trials)")
    trials = [
        _build(TrialRecord, t, attempts=tuple(_build(Attempt, a) for a in t["attempts"]))
        for t in d["trials"]
    ]
    summary = None
    if "n_trials" in d:
        nested = {
            k: {c: _build(Rates, r) for c, r in d[k].items()}
            for k in ("per_background", "per_speed")
            if d.get(k) is not None
        }
        summary = _build(Summary, d, **nested)
    latency = _build(Latency, d)
    failures = [_build(TrialFailure, f) for f in d.get("failures", [])]
    executions = [_build(Execution, e) for e in d.get("executions", [])]
    return _build(
        RunReport,
        d,
        trials=trials,
        summary=summary,
        latency=latency,
        failures=failures,
        executions=executions,
    )


def headline(report: RunReport) -> dict[str, JSON]:
    """The run file without its trials and settings: what the commands print."""
    d = run_to_json(report)
    return {k: v for k, v in d.items() if k not in ("trials", "settings")}


RESUME_FIX = "move it away (or delete it) to start the run over, or give another --json path"


def read_run(path: str | Path, fix: str = RESUME_FIX) -> RunReport:
    """Load a run file.

    Args:
        path: The file.
        fix: What the user can do about a damaged one (for the message).

    Raises:
        ConfigError: one line naming the file, what is wrong and ``fix``: unreadable, not
            JSON (a truncated copy, an edit), not an object, or not a run's records.
    """
    return parse_run(read_json(path, "results JSON", fix), path, fix)


def parse_run(d: Mapping[str, Any], path: str | Path, fix: str = RESUME_FIX) -> RunReport:
    """The run file ``path``'s content ``d`` as a :class:`RunReport` (see :func:`read_run`)."""
    try:
        return run_from_json(d)
    except KeyError as e:
        problem = f"a record without its {e} field"
    except (ConfigError, TypeError, ValueError, AttributeError) as e:
        problem = str(e)  # a field of the wrong type, or not a run file at all
    raise ConfigError(f"results JSON {path} is not a run's records ({problem}); {fix}")


def write_run(path: str | Path, report: RunReport) -> Path:
    """Write a run file atomically."""
    return atomic_write_json(path, run_to_json(report))
