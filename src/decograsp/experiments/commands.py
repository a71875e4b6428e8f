"""Command-line front of the experiments: ``decograsp experiment NAME`` (registered in cli.py)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from decograsp.experiments.records import headline
from decograsp.experiments.specs import Ordering
from decograsp.loop.build import ControllerKind, PerceptionKind
from decograsp.splits import Split

if TYPE_CHECKING:
    pass


def experiment(
    name: Annotated[
        str,
        typer.Argument(help="transfer, disturbance, multi-object, clutter, semantic or moving."),
    ],
    trials: Annotated[
        int | None, typer.Option(help="Trials per condition (default: the protocol's).")
    ] = None,
    seed: Annotated[
        int, typer.Option(help="Seed of the scenes, 0-999 (trial i: split base + seed*1000 + i).")
    ] = 0,
    split: Annotated[
        Split,
        typer.Option(help="dev (tuning, replays) or test (reporting, once): disjoint scenes."),
    ] = Split.dev,
    background: Annotated[
        str | None,
        typer.Option(
            help="Table colour for every trial: white, brown, green or 'r,g,b' in [0, 1] "
            "(default: the protocol's tables)."
        ),
    ] = None,
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Results file (resumed if it exists).")
    ] = None,
    video: Annotated[Path | None, typer.Option(help="Folder for a GIF of the first trial.")] = None,
    perception: Annotated[
        PerceptionKind, typer.Option(help="maskrcnn (shipped model) or oracle (true masks).")
    ] = PerceptionKind.maskrcnn,
    controller: Annotated[
        ControllerKind, typer.Option(help="policy (shipped PPO) or scripted.")
    ] = ControllerKind.policy,
    ordering: Annotated[
        Ordering, typer.Option(help="Clearing order: mask_ratio (paper) or none (random).")
    ] = Ordering.mask_ratio,
    latency_ms: Annotated[
        float | None, typer.Option(help="Moving: fixed loop latency; default the measured one.")
    ] = None,
    descend: Annotated[
        bool,
        typer.Option("--descend", help="Moving: descend while tracking (the paper's variant)."),
    ] = False,
    aim: Annotated[
        bool,
        typer.Option(
            help="Aim the grasp at the tracked target (--no-aim: the paper's rule, straight "
            "down from where the trigger left the gripper)."
        ),
    ] = True,
    speeds: Annotated[
        str | None,
        typer.Option(
            help="Moving: comma-separated belt speeds in m/s, e.g. 0.04,0.05 (default: the "
            "protocol's 0-0.10); --trials is then per speed."
        ),
    ] = None,
    perception_model: Annotated[Path, typer.Option(help="Segmenter folder.")] = Path(
        "models/perception"
    ),
    policy_model: Annotated[Path, typer.Option(help="Policy folder.")] = Path("models/policy"),
) -> None:
    """Run one of the paper's experiments in the simulator with the full vision loop.

    Grasps are scored on their targets from the simulator's ground truth, and every
    object's fate is recorded. Tune and replay on the dev split (the default); the report
    uses the test split, once. Every trial is recorded in --json as soon as it ends;
    rerunning the same command resumes an interrupted run. Definitions: docs/experiments.md.
    """
    import torch

    from decograsp.experiments.settings import RunSettings
    from decograsp.experiments.sim_cell import run_sim
    from decograsp.experiments.suite import check_run, variant

    spec = variant(name, speeds, background)
    settings = RunSettings(
        trials=spec.trials if trials is None else trials,
        seed=seed,
        split=split,
        perception=perception,
        controller=controller,
        ordering=ordering,
        latency_ms=latency_ms,
        descend=descend,
        aim=aim,
        perception_model=str(perception_model),
        policy_model=str(policy_model),
    )
    check_run(spec, settings)
    torch.set_num_threads(2)
    report = run_sim(spec, settings, json_out, video)
    typer.echo(json.dumps(headline(report), indent=2))


def run_all(
    out: Annotated[Path, typer.Option(help="Folder for the run JSONs, videos and REPORT.md.")],
    all_runs: Annotated[
        bool, typer.Option("--all", help="Run every experiment (required).")
    ] = False,
    trials: Annotated[
        int | None,
        typer.Option(help="Trials per condition for every run (default: each protocol's)."),
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of the scenes (test split).")] = 0,
) -> None:
    """Run every experiment with the shipped models and the baseline; write OUT/REPORT.md.

    Every run draws the test split's scenes (decograsp.splits): the report is scored once,
    on scenes nothing was tuned on. The end-to-end baseline (PPO from pixels vs from poses)
    runs last. Long: hours on a laptop CPU at the protocols' trial counts. Each run is
    resumable (its JSON is kept trial by trial, the baseline at every evaluation), so
    interrupt and rerun at will.
    """
    import torch

    from decograsp.experiments.suite import run_suite

    if not all_runs:
        raise typer.BadParameter("pass --all (single experiments: `decograsp experiment NAME`)")
    torch.set_num_threads(2)
    typer.echo(f"wrote {run_suite(out, trials, seed, typer.echo, _echo_evaluation)}")


def end_to_end(
    out: Annotated[Path, typer.Option(help="Folder for end_to_end.json (resumed if there).")],
    timesteps: Annotated[
        int | None,
        typer.Option(help="Training steps of each agent [default: 40000, the shipped policy's]."),
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of both agents' training.")] = 0,
    eval_every: Annotated[
        int | None, typer.Option(help="Steps between evaluations [default: 4096].")
    ] = None,
    eval_episodes: Annotated[
        int | None,
        typer.Option(help="Fixed episodes per evaluation, the same for both [default: 30]."),
    ] = None,
) -> None:
    """PPO from pixels against PPO from poses: the paper's data-efficiency claim.

    Both agents train on the same environment with the same PPO settings and step budget;
    the result (success against training episodes, and the ratio of episodes each needs
    to reach 80 %) goes to OUT/end_to_end.json, which `experiments report` shows. About
    25 min on 2 CPU cores at the defaults; interrupt and rerun to resume.
    """
    import torch

    from decograsp.experiments.end_to_end import EndToEndConfig, compare
    from decograsp.experiments.report import END_TO_END

    given = {"timesteps": timesteps, "eval_every": eval_every, "eval_episodes": eval_episodes}
    cfg = EndToEndConfig(seed=seed, **{k: v for k, v in given.items() if v is not None})
    cfg.check()
    torch.set_num_threads(2)
    result = compare(cfg, out, _echo_evaluation)
    typer.echo(f"wrote {out / END_TO_END}: episodes to 80 %: {result['episodes_to_level']}")


def _echo_evaluation(observation: str, entry: dict[str, object]) -> None:
    typer.echo(
        f"{observation}: {entry['timesteps']} steps, {entry['episodes']} episodes, "
        f"success {entry['success_rate']}, {entry['wall_seconds']} s"
    )


def report(folder: Annotated[Path, typer.Argument(help="Folder holding the run JSONs.")]) -> None:
    """Rebuild FOLDER/REPORT.md from the run JSONs in it."""
    from decograsp.experiments.report import build_report

    if not folder.is_dir():
        raise typer.BadParameter(f"{folder} is not a folder")
    typer.echo(f"wrote {build_report(folder)}")


def run_real(
    task: Annotated[
        str,
        typer.Argument(help="Experiment: transfer, disturbance, multi-object, clutter, ..."),
    ],
    robot_ip: Annotated[str, typer.Option(help="UR controller address.")],
    gripper_ip: Annotated[str, typer.Option(help="OnRobot Compute Box address.")],
    calibration: Annotated[Path, typer.Option(help="File from `decograsp calibrate`.")],
    cell: Annotated[
        Path, typer.Option(help="Cell file: table frame in the base, home joints (JSON).")
    ],
    json_out: Annotated[
        Path, typer.Option("--json", help="Results file (resumed if it exists).")
    ] = Path("real_run.json"),
    trials: Annotated[
        int | None, typer.Option(help="Trials per condition (default: the protocol's).")
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of the semantic targets and orders.")] = 0,
    execute: Annotated[
        bool,
        typer.Option(
            "--execute/--dry-run",
            help="Move the robot. Default --dry-run: plan and log every motion, send none.",
        ),
    ] = False,
    yes: Annotated[
        bool, typer.Option("--yes", help="Do not wait for Enter before each trial.")
    ] = False,
    perception_model: Annotated[Path, typer.Option(help="Segmenter folder.")] = Path(
        "models/perception"
    ),
    policy_model: Annotated[Path, typer.Option(help="Policy folder.")] = Path("models/policy"),
) -> None:
    """Run an experiment protocol on a real UR5 + RG2 + RealSense cell.

    A dry run until --execute is given: the whole loop runs on live camera frames and
    every planned motion is printed and logged (to the --json file's .log), but nothing
    moves. Before each trial set the scene the prompt describes and press Enter. A robot
    fault stops the run; rerun the same command after recovering the arm to resume.
    Read docs/real-robot.md first.
    """
    import logging

    import torch

    from decograsp.experiments import specs
    from decograsp.experiments.real import CellConfig
    from decograsp.experiments.real import run_real as run
    from decograsp.experiments.settings import RealRunSettings

    torch.set_num_threads(2)
    protocol = specs.get(task)
    settings = RealRunSettings(
        trials=protocol.trials if trials is None else trials,
        seed=seed,
        robot_ip=robot_ip,
        gripper_ip=gripper_ip,
        calibration=str(calibration),
        execute=execute,
        perception_model=str(perception_model),
        policy_model=str(policy_model),
    )
    if settings.trials < 1:
        raise typer.BadParameter("--trials must be at least 1")
    json_out.parent.mkdir(parents=True, exist_ok=True)
    logging.basicConfig(
        level=logging.INFO,
        format="%(asctime)s %(name)s %(levelname)s %(message)s",
        handlers=[logging.StreamHandler(), logging.FileHandler(json_out.with_suffix(".log"))],
    )
    mode = "EXECUTING: the robot will move" if execute else "dry run: nothing will move"
    typer.secho(f"{task} on {robot_ip} ({mode})", fg="red" if execute else "green")

    def prompt(message: str) -> None:
        typer.echo(message)
        if not yes:
            typer.prompt("set the scene, then press Enter", default="", show_default=False)

    report = run(protocol, settings, CellConfig.load(cell), json_out, prompt)
    typer.echo(json.dumps(headline(report), indent=2))
