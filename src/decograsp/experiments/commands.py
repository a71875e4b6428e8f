"""Command-line front of the experiments: ``decograsp experiment NAME`` (registered in cli.py)."""

from __future__ import annotations

import json
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer


class PerceptionChoice(StrEnum):
    """Where the loop's detections come from."""

    maskrcnn = "maskrcnn"
    oracle = "oracle"


class ControllerChoice(StrEnum):
    """What turns observations into actions."""

    policy = "policy"
    scripted = "scripted"


class OrderingChoice(StrEnum):
    """Target order of clearing tasks."""

    mask_ratio = "mask_ratio"
    none = "none"


def experiment(
    name: Annotated[
        str,
        typer.Argument(help="transfer, disturbance, multi-object, clutter, semantic or moving."),
    ],
    trials: Annotated[
        int | None, typer.Option(help="Trials per condition (default: the protocol's).")
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of the scenes (trial i uses seed*1000+i).")] = 0,
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Results file (resumed if it exists).")
    ] = None,
    video: Annotated[Path | None, typer.Option(help="Folder for a GIF of the first trial.")] = None,
    perception: Annotated[
        PerceptionChoice, typer.Option(help="maskrcnn (shipped model) or oracle (true masks).")
    ] = PerceptionChoice.maskrcnn,
    controller: Annotated[
        ControllerChoice, typer.Option(help="policy (shipped PPO) or scripted.")
    ] = ControllerChoice.policy,
    ordering: Annotated[
        OrderingChoice, typer.Option(help="Clearing order: mask_ratio (paper) or none (random).")
    ] = OrderingChoice.mask_ratio,
    latency_ms: Annotated[
        float | None, typer.Option(help="Moving: fixed loop latency; default the measured one.")
    ] = None,
    descend: Annotated[
        bool,
        typer.Option("--descend", help="Moving: descend while tracking (the paper's variant)."),
    ] = False,
    perception_model: Annotated[Path, typer.Option(help="Segmenter folder.")] = Path(
        "models/perception"
    ),
    policy_model: Annotated[Path, typer.Option(help="Policy folder.")] = Path("models/policy"),
) -> None:
    """Run one of the paper's experiments in the simulator with the full vision loop.

    Every trial is recorded in --json as soon as it ends; rerunning the same command
    resumes an interrupted run. Definitions: docs/experiments.md.
    """
    import torch

    from decograsp.experiments import protocols
    from decograsp.experiments.runner import Runner, RunSettings

    torch.set_num_threads(2)
    protocol = protocols.get(name)
    settings = RunSettings(
        trials=protocol.trials if trials is None else trials,
        seed=seed,
        perception=perception.value,  # type: ignore[arg-type]
        controller=controller.value,  # type: ignore[arg-type]
        ordering=ordering.value,  # type: ignore[arg-type]
        latency_ms=latency_ms,
        descend=descend,
        perception_model=str(perception_model),
        policy_model=str(policy_model),
    )
    if settings.trials < 1:
        raise typer.BadParameter("--trials must be at least 1")
    report = Runner(protocol, settings, video).run(json_out)
    typer.echo(
        json.dumps({k: v for k, v in report.items() if k not in ("trials", "settings")}, indent=2)
    )
