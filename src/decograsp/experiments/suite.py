"""The experiment runs a command asks for: one spec with its variants, or the whole report.

``experiments run --all`` runs :data:`ALL_RUNS` on one test seed: every spec with the
shipped models, and multi-object and clutter in the paper's own loop (:data:`PAPER_LOOP`)
and with oracle masks (perception errors apart from control errors): the runs the
targets are set on. Then the paper's grasp rule (no aim) beside the aimed grasp, and the
variants that measure what a choice buys: moving with the z descent and at camera rate
(the template tracker, its passes on a device of their own or on the loop's cores),
clutter without the mask-ratio ordering and the scripted controller in the vision loop;
then the end-to-end baseline and the report.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from decograsp.errors import ConfigError, JobsFailed
from decograsp.experiments import specs
from decograsp.experiments.baseline_report import PAIRS
from decograsp.experiments.end_to_end import compare
from decograsp.experiments.end_to_end_state import EndToEndConfig
from decograsp.experiments.parallel import timing_sensitive
from decograsp.experiments.resume import resume_report
from decograsp.experiments.settings import RunSettings, varied
from decograsp.experiments.sim_cell import run_sim
from decograsp.experiments.specs import ExperimentSpec, Ordering, Task
from decograsp.jobs.base import Backend, JobFailure
from decograsp.jobs.executor import run_jobs
from decograsp.loop.config import PerceptionKind
from decograsp.perception.tracking.base import TrackerKind
from decograsp.policy.action import ControllerKind
from decograsp.sim.layouts import MAX_SLIDE_SPEED
from decograsp.sim.scene import parse_colour
from decograsp.splits import JOBS_PER_SEED, Split, job_seed

# The paper's loop: its grasp rule and stopping rule, none of the clearing options.
PAPER_LOOP: dict[str, object] = {
    "aim": False,
    "grasp_height": False,
    "landing": False,
    "memory": False,
    "tray": False,
}
# (run file stem, spec, settings that differ from the shipped defaults)
ALL_RUNS: tuple[tuple[str, str, dict[str, object]], ...] = (
    ("transfer", "transfer", {}),
    ("disturbance", "disturbance", {}),
    ("multi-object", "multi-object", {}),
    ("clutter", "clutter", {}),
    ("semantic", "semantic", {}),
    ("multi-object_paper", "multi-object", PAPER_LOOP),
    ("clutter_paper", "clutter", PAPER_LOOP),
    ("multi-object_oracle", "multi-object", {"perception": PerceptionKind.oracle}),
    ("clutter_oracle", "clutter", {"perception": PerceptionKind.oracle}),
    ("transfer_no_aim", "transfer", {"aim": False}),
    ("multi-object_no_aim", "multi-object", {"aim": False}),
    ("clutter_no_aim", "clutter", {"aim": False}),
    ("moving", "moving", {}),
    ("moving_descend", "moving", {"descend": True}),
    ("moving_no_aim", "moving", {"aim": False}),
    ("moving_template", "moving", {"tracker": TrackerKind.template}),
    (
        "moving_template_inline",
        "moving",
        {"tracker": TrackerKind.template, "inline_passes": True},
    ),
    ("clutter_no_order", "clutter", {"ordering": Ordering.none}),
    ("transfer_scripted", "transfer", {"controller": ControllerKind.scripted}),
)


def parse_speeds(text: str, spec: ExperimentSpec) -> tuple[float, ...]:
    """``--speeds`` as m/s values for the moving experiment.

    Raises:
        ConfigError: another experiment, or values that are not distinct speeds in range.
    """
    if spec.task != Task.moving:
        raise ConfigError(f"--speeds applies to moving only, not {spec.name}")
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise ConfigError(f"--speeds {text!r}: give m/s values like 0.04,0.05") from None
    bad = any(not (math.isfinite(v) and 0.0 <= v <= MAX_SLIDE_SPEED) for v in values)
    if bad or len(set(values)) != len(values):
        raise ConfigError(
            f"--speeds {text!r}: distinct values in [0, {MAX_SLIDE_SPEED}] m/s, e.g. 0.04,0.05"
        )
    return values


def variant(name: str, speeds: str | None = None, background: str | None = None) -> ExperimentSpec:
    """The spec ``name`` at other belt speeds or on one table colour.

    Raises:
        ConfigError: an unknown experiment, bad speeds or an unknown colour.
    """
    spec = specs.get(name)
    if speeds is not None:
        spec = replace(spec, speeds=parse_speeds(speeds, spec))
    if background is not None:
        parse_colour(background)  # one clear line for a bad colour, before any work
        spec = replace(spec, backgrounds=(background,))
    return spec


def check_run(spec: ExperimentSpec, settings: RunSettings) -> None:
    """Refuse a run the seed plan cannot hold, before anything is loaded.

    Raises:
        ConfigError: no trials, or more than a seed's jobs.
    """
    if settings.trials < 1:
        raise ConfigError("--trials must be at least 1")
    n = settings.trials * max(1, len(spec.speeds))
    if n > JOBS_PER_SEED:
        per_speed = f" x {len(spec.speeds)} speeds = {n}" if spec.speeds else ""
        raise ConfigError(
            f"--trials {settings.trials}{per_speed} trials per table: one --seed holds "
            f"at most {JOBS_PER_SEED}"
        )
    job_seed(settings.split, settings.seed, n - 1)


E2E_PAIRS = 3  # seed pairs of the end-to-end baseline per test seed


def baseline_configs(seed: int) -> list[EndToEndConfig]:
    """The report's end-to-end pairs for test seed ``seed``: training seeds 3s .. 3s + 2.

    Both agents at the comparison's defaults (the shipped policy's recipe; the pixel
    agent's settings chosen on dev, docs/experiments.md), evaluated on test-split episodes.
    """
    return [
        EndToEndConfig(seed=E2E_PAIRS * seed + k, eval_split=Split.test) for k in range(E2E_PAIRS)
    ]


def _baseline_job(job: tuple[EndToEndConfig, str]) -> dict[str, object]:
    cfg, folder = job
    return compare(cfg, Path(folder))


def run_baselines(
    out: Path,
    seed: int,
    backend: Backend,
    on_evaluation: Callable[[str, dict[str, object]], None],
) -> None:
    """The end-to-end pairs as jobs on ``backend`` (each resumable in its own folder).

    Raises:
        JobsFailed: a pair failed on its worker (rerun to resume it).
    """
    configs = baseline_configs(seed)
    folders = [out / PAIRS / f"seed-{cfg.seed}" for cfg in configs]
    if backend.serial:  # progress shown evaluation by evaluation
        for cfg, folder in zip(configs, folders, strict=True):
            compare(cfg, folder, on_evaluation)
        return
    failed = []

    def done(index: int, result: object) -> None:
        if isinstance(result, JobFailure):
            failed.append(f"seed {configs[index].seed}: {result.error}")

    jobs = [(cfg, str(folder)) for cfg, folder in zip(configs, folders, strict=True)]
    run_jobs(_baseline_job, jobs, backend, done)
    if failed:
        raise JobsFailed(f"end-to-end pairs failed ({'; '.join(failed)}); rerun to resume them")


def run_suite(
    out: Path,
    trials: int | None,
    seed: int,
    echo: Callable[[str], None],
    on_evaluation: Callable[[str, dict[str, object]], None],
    backend: Backend | None = None,
    rescore: bool = False,
) -> Path:
    """Every run of :data:`ALL_RUNS` on test seed ``seed``, the baseline, figures and report.

    Each run resumes from its file in ``out``; the end-to-end baseline from its own. With
    a parallel ``backend`` the static runs' trials run as its jobs; the runs that time
    their loop (moving, measured latency) and the baseline's training run alone here.
    Before the first trial of the first run, every run's settings and its file in ``out``
    (writable; if there, undamaged and of this run) are checked, and the videos folder.

    Raises:
        ConfigError: settings no run can use, an ``out`` that cannot be written, or a run
            file there that is damaged or holds another run.
        JobsFailed: trials failed on their workers (the report, built anyway, lists them).
    """
    from decograsp.experiments.breakdown import write_figures
    from decograsp.experiments.report import build_report
    from decograsp.inputs import check_writable_folder
    from decograsp.storage import SHIPPED_PERCEPTION, SHIPPED_POLICY

    check_writable_folder(out)
    check_writable_folder(out / "videos")
    runs = []
    for stem, name, extra in ALL_RUNS:
        spec = specs.get(name)
        base = RunSettings(spec.trials if trials is None else trials, seed, split=Split.test)
        settings = varied(base, **extra)
        check_run(spec, settings)
        resume_report(out / f"{stem}.json", spec, settings, spec.backgrounds, rescore)
        runs.append((stem, spec, settings))
    failed = 0
    for stem, spec, settings in runs:
        alone = timing_sensitive(spec, settings)
        run_on = Backend() if alone else backend
        echo(f"== {stem}" + (" (times its loop: alone, one trial at a time)" if alone else ""))
        ran = run_sim(
            spec, settings, out / f"{stem}.json", out / "videos", backend=run_on, rescore=rescore
        )
        failed += len(ran.failures)
    echo(f"== end-to-end: {E2E_PAIRS} seed pairs, PPO from pixels vs from poses")
    run_baselines(out, seed, backend or Backend(), on_evaluation)
    write_figures(out, SHIPPED_PERCEPTION, SHIPPED_POLICY, job_seed(Split.test, seed, 0))
    report = build_report(out)
    if failed:
        raise JobsFailed(f"{failed} trials failed (listed in {report}); rerun to retry them")
    return report
