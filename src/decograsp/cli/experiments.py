"""``decograsp experiment NAME`` and ``decograsp experiments``: the paper's experiments.

Every option is range-checked as it is parsed, and every output (results JSON, video and
run folders) is checked writable before the first trial: a run cannot finish and then
lose its results to a bad path.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

from decograsp.cli.groups import option_group
from decograsp.cli.loop_options import TRAY, TrayOption, with_loop_options
from decograsp.cli.options import (
    THREADS,
    KinematicSteps,
    SplitOption,
    SplitSeed,
    Threads,
    TrainingSeed,
    ViewRequest,
    check_colour,
    finite,
    job_count,
    steps,
    with_scale_options,
    with_view_options,
)
from decograsp.errors import JobsFailed
from decograsp.experiments.records import RunReport, headline
from decograsp.experiments.settings import MAX_LATENCY_MS
from decograsp.experiments.specs import Ordering
from decograsp.jobs.base import Backend
from decograsp.loop.config import LoopConfig
from decograsp.policy import recipe
from decograsp.splits import Split

app = typer.Typer(
    help="All experiments at once, and the report beside the paper.", no_args_is_help=True
)


Rescore = Annotated[
    bool,
    typer.Option(
        "--rescore",
        help="Test split: score scenes that the results folder's ledger says were scored "
        "with other code (refused without it: take the next unused seed instead); the "
        "report marks such rows seen.",
    ),
]
ShareCores = Annotated[
    bool,
    typer.Option(
        "--share-cores",
        help="Moving with the measured latency: run beside other workers anyway (the "
        "latency measured is then a shared machine's).",
    ),
]


ExperimentName = Annotated[
    str, typer.Argument(help="transfer, disturbance, multi-object, clutter, semantic or moving.")
]
Trials = Annotated[int | None, job_count("Trials per condition (default: the protocol's).")]
TableColour = Annotated[
    str | None,
    typer.Option(
        callback=check_colour,
        help="Table colour for every trial: white, brown, green or 'r,g,b' in [0, 1] "
        "(default: the protocol's tables).",
    ),
]
ResultsFile = Annotated[
    Path | None, typer.Option("--json", help="Results file (resumed if it exists).")
]
VideoFolder = Annotated[Path | None, typer.Option(help="Folder for a GIF of the first trial.")]
OrderingOption = Annotated[
    Ordering, typer.Option(help="Clearing order: mask_ratio (paper) or none (random).")
]
LatencyMs = Annotated[
    float | None,
    finite(0.0, MAX_LATENCY_MS, "Moving: fixed loop latency, ms; default the measured one."),
]
Speeds = Annotated[
    str | None,
    typer.Option(
        help="Moving: comma-separated belt speeds in m/s, e.g. 0.04,0.05 (default: the "
        "protocol's 0-0.10); --trials is then per speed."
    ),
]


@with_view_options
@with_scale_options
@with_loop_options()
def experiment(
    name: ExperimentName,
    trials: Trials = None,
    seed: SplitSeed = 0,
    split: SplitOption = Split.dev,
    background: TableColour = None,
    json_out: ResultsFile = None,
    video: VideoFolder = None,
    ordering: OrderingOption = Ordering.mask_ratio,
    latency_ms: LatencyMs = None,
    speeds: Speeds = None,
    tray: TrayOption = TRAY,
    threads: Threads = THREADS,
    share_cores: ShareCores = False,
    rescore: Rescore = False,
    *,
    loop: LoopConfig,
    scale: Backend,
    watch: ViewRequest,
) -> None:
    """Run one of the paper's experiments in the simulator with the full vision loop.

    Grasps are scored on their targets from the simulator's ground truth, and every
    object's fate is recorded. Tune on the dev split (the default); the report uses the
    test split, once. Every trial is kept in --json as it ends: rerun to resume (failed
    trials are retried). --workers N runs N trials at once with the serial run's records
    (docs/scaling.md). Definitions: docs/experiments.md.
    """
    from decograsp.experiments.settings import RunSettings
    from decograsp.experiments.sim_cell import run_sim
    from decograsp.experiments.suite import check_run, variant

    spec = variant(name, speeds, background)
    trials = spec.trials if trials is None else trials
    settings = RunSettings(trials, seed, split, loop, ordering, latency_ms, tray)
    check_run(spec, settings)
    _check_outputs(json_out, video)
    with watch.open(serial=scale.serial) as view:
        report = run_sim(spec, settings, json_out, video, scale, share_cores, view, rescore)
    _finish(report)


def _check_outputs(json_out: Path | None, video: Path | None) -> None:
    """Refuse a results file or video folder that cannot be written, before any trial."""
    from decograsp.inputs import check_writable, check_writable_folder

    if json_out is not None:
        check_writable(json_out)
    if video is not None:
        check_writable_folder(video)


def _finish(report: RunReport) -> None:
    """Print the run's headline; failed trials then fail the command (rerun to retry)."""
    typer.echo(json.dumps(headline(report), indent=2))
    if report.failures:
        first = report.failures[0]
        raise JobsFailed(
            f"{len(report.failures)} trials failed (first: {first.background} trial "
            f"{first.trial}: {first.error}); rerun the same command to retry them"
        )


@app.command("run")
@with_scale_options
def run_all(
    out: Annotated[Path, typer.Option(help="Folder for the run JSONs, videos and REPORT.md.")],
    all_runs: Annotated[
        bool, typer.Option("--all", help="Run every experiment (required).")
    ] = False,
    trials: Annotated[
        int | None, job_count("Trials per condition for every run (default: each protocol's).")
    ] = None,
    seed: SplitSeed = 0,
    rescore: Rescore = False,
    threads: Threads = THREADS,
    *,
    scale: Backend,
) -> None:
    """Run every experiment with the shipped models and the baseline; write OUT/REPORT.md.

    Every run draws the test split's scenes of test seed --seed (decograsp.splits): the
    report is scored once, on scenes nothing was tuned on. OUT's ledger (test_seeds.json,
    written out as TEST_SEEDS.md) refuses scenes scored before with other code unless
    --rescore, and a seed other than each experiment's next unused one. The end-to-end
    baseline (PPO from pixels vs from poses) runs last. Long: hours on a laptop CPU at the
    protocols' trial counts; --workers N or --backend ray runs the static runs' trials N
    at once (docs/scaling.md). Each run is resumable (its JSON is kept trial by trial, the
    baseline at every evaluation), so interrupt and rerun at will.
    """
    from decograsp.experiments.suite import run_suite

    if not all_runs:
        raise typer.BadParameter("pass --all (single experiments: `decograsp experiment NAME`)")
    path = run_suite(out, trials, seed, typer.echo, _echo_evaluation, scale, rescore)
    typer.echo(f"wrote {path}")


def _baseline_config(**given: Any) -> Any:
    """The comparison's :class:`EndToEndConfig` (options not given keep its defaults)."""
    from decograsp.experiments.end_to_end_state import EndToEndConfig

    fixed = {"seed", "split", "kinematic_steps"}
    cfg = EndToEndConfig(
        seed=given["seed"],
        eval_split=given["split"].value,
        kinematic=given["kinematic_steps"],
        **{k: v for k, v in given.items() if k not in fixed and v is not None},
    )
    cfg.check()
    return cfg


# The comparison's settings, one option each: the command takes ``cfg: EndToEndConfig``.
with_baseline_options = option_group(
    "cfg",
    {
        "timesteps": (
            Annotated[
                int | None,
                steps("Training steps of each agent [default: 40960, the shipped policy's]."),
            ],
            None,
        ),
        "seed": (TrainingSeed, 0),
        "eval_every": (
            Annotated[int | None, steps("Steps between evaluations [default: 4096].")],
            None,
        ),
        "eval_episodes": (
            Annotated[
                int | None,
                job_count("Fixed episodes per evaluation, the same for both [default: 30]."),
            ],
            None,
        ),
        "split": (
            Annotated[
                Split,
                typer.Option(
                    help="The evaluations' episodes: dev to tune the pixel agent, test to report."
                ),
            ],
            Split.dev,
        ),
        "kinematic_steps": (KinematicSteps, recipe.KINEMATIC),
        "pixel_timesteps": (
            Annotated[int | None, steps("The pixel agent's own budget (default: --timesteps).")],
            None,
        ),
        "pixel_episodes_ratio": (
            Annotated[
                float | None,
                typer.Option(
                    min=0.1,
                    max=1000.0,
                    help="The pixel agent's budget in episodes: this many times the pose "
                    "agent's episodes to 80 % [default: 10]; --pixel-timesteps overrides it.",
                ),
            ],
            None,
        ),
        "pixel_lr": (
            Annotated[
                float | None,
                typer.Option(
                    min=1e-7, max=1e-2, help="The pixel agent's base learning rate (default 5e-4)."
                ),
            ],
            None,
        ),
        "pixel_network": (
            Annotated[
                str | None,
                typer.Option(help="The pixel agent's CNN: nature (SB3's, default) or small."),
            ],
            None,
        ),
        "frame_stack": (
            Annotated[
                int | None,
                typer.Option(min=1, max=8, help="Images stacked per observation (default 1)."),
            ],
            None,
        ),
        "image_size": (
            Annotated[
                int | None,
                typer.Option(min=36, max=256, help="Side of the square image (default 96)."),
            ],
            None,
        ),
    },
    _baseline_config,
)


@app.command("end-to-end")
@with_baseline_options
def end_to_end(
    out: Annotated[Path, typer.Option(help="Folder for end_to_end.json (resumed if there).")],
    threads: Threads = THREADS,
    *,
    cfg: Any,
) -> None:
    """PPO from pixels against PPO from poses: the paper's data-efficiency claim.

    Both agents train on the same environment with the same PPO settings (and, unless the
    pixel agent's options say otherwise, the same step budget); the result (success
    against training episodes, and the ratio of episodes each needs to reach 80 %) goes to
    OUT/end_to_end.json, which `experiments report` shows. About 25 min on 2 CPU cores at
    the defaults; interrupt and rerun to resume. Tune the pixel agent's options on
    `--split dev`, then run the chosen ones once on `--split test` (docs/experiments.md).
    """
    from decograsp.experiments.baseline_report import END_TO_END
    from decograsp.experiments.end_to_end import compare
    from decograsp.inputs import check_writable_folder

    check_writable_folder(out)
    result = compare(cfg, out, _echo_evaluation)
    typer.echo(f"wrote {out / END_TO_END}: episodes to 80 %: {result['episodes_to_level']}")


def _echo_evaluation(observation: str, entry: dict[str, object]) -> None:
    typer.echo(
        f"{observation}: {entry['timesteps']} steps, {entry['episodes']} episodes, "
        f"success {entry['success_rate']}, {entry['wall_seconds']} s"
    )


@app.command("report")
def report(folder: Annotated[Path, typer.Argument(help="Folder holding the run JSONs.")]) -> None:
    """Rebuild FOLDER/REPORT.md from the run JSONs in it."""
    from decograsp.experiments.report import build_report
    from decograsp.inputs import check_writable_folder

    if not folder.is_dir():
        raise typer.BadParameter(f"{folder} is not a folder")
    check_writable_folder(folder)
    typer.echo(f"wrote {build_report(folder)}")
