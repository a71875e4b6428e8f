"""Options shared by several commands, declared once; ``--threads`` applied in one place.

Each alias is a whole option (name, type, help); a command gives it its default. The
vocabularies are the library's own enums (:class:`~decograsp.splits.Split`,
:class:`~decograsp.sim.layouts.LayoutKind`, ...), used directly as option types.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from decograsp.errors import CheckpointError
from decograsp.jobs.executor import Backend, BackendKind
from decograsp.sim.layouts import LayoutKind
from decograsp.splits import Split
from decograsp.storage import model_folder

# ------------------------------------------------------------------ torch threads
POLICY_THREADS = 1  # a 6-512-512 MLP: threads cost more than they give
THREADS = 2  # rendering, Mask R-CNN, the whole loop: the 2 cores the project targets


def _apply_threads(threads: int) -> int:
    """Set torch's CPU threads as the command line is parsed (0: leave torch's default)."""
    if threads:
        import torch

        torch.set_num_threads(threads)
    return threads


Threads = Annotated[
    int,
    typer.Option(
        min=0,
        callback=_apply_threads,
        help="Torch CPU threads (0: torch's default, one per core); per worker with "
        "--workers or --backend ray.",
    ),
]
"""``--threads``: applied by its callback, so a command only declares it with its default."""

# ------------------------------------------------------------------ scale-out (docs/scaling.md)
Workers = Annotated[
    int,
    typer.Option(
        min=1,
        help="Jobs at once: local worker processes, or Ray tasks with --backend ray "
        "(1: one at a time in this process).",
    ),
]
BackendOption = Annotated[
    BackendKind,
    typer.Option(
        "--backend", help="local (processes on this machine) or ray (a Ray cluster or instance)."
    ),
]
Address = Annotated[
    str | None,
    typer.Option(
        help="With --backend ray: the cluster (host:6379, ray://host:10001 or auto); "
        "default: a local Ray instance."
    ),
]
JobTimeout = Annotated[
    float | None,
    typer.Option(
        "--job-timeout", help="Seconds before a parallel job is stopped and recorded as failed."
    ),
]


def backend_of(
    ctx: typer.Context,
    workers: int,
    backend: BackendKind,
    address: str | None,
    job_timeout: float | None,
) -> Backend:
    """The backend the scale-out options ask for.

    Each worker pins ``--threads`` threads where the command line gives it, else the cores
    shared out; asking for more threads than cores is allowed, with a warning. Ray missing
    or a cluster that does not answer fails here, before any work.
    """
    source = ctx.get_parameter_source("threads")  # typer's own click: compared by name
    asked = source is not None and source.name == "COMMANDLINE"
    threads = ctx.params.get("threads") if asked else None
    chosen = Backend(backend, workers, threads or None, address, job_timeout)
    chosen.check()
    cores = os.cpu_count() or 1
    if not chosen.serial and chosen.address is None and workers * chosen.worker_threads() > cores:
        typer.secho(
            f"warning: {workers} workers x {chosen.worker_threads()} threads on {cores} cores",
            err=True,
            fg=typer.colors.YELLOW,
        )
    return chosen


# ------------------------------------------------------------------ seeds and splits
SceneSeed = Annotated[int, typer.Option(help="Seed of the layout; same seed, same scene.")]
TrainingSeed = Annotated[
    int, typer.Option(help="Training seed, 0-999999 (the dev and test splits lie above).")
]
SplitSeed = Annotated[
    int, typer.Option(help="Seed of the scored scenes or episodes, 0-999 (decograsp.splits).")
]
SplitOption = Annotated[
    Split,
    typer.Option(
        "--split",
        help="dev (choosing between models) or test (model cards): disjoint scenes/episodes.",
    ),
]

# ------------------------------------------------------------------ scenes
Background = Annotated[
    str, typer.Option(help="Table colour: white, brown, green, or 'r,g,b' in [0, 1].")
]
Layout = Annotated[LayoutKind, typer.Option(help="Scene layout to sample.")]
Width = Annotated[int, typer.Option(help="Image width, px.")]
Height = Annotated[int, typer.Option(help="Image height, px.")]
Viewer = Annotated[
    bool, typer.Option("--viewer", help="Open MuJoCo's interactive viewer (needs a display).")
]

# ------------------------------------------------------------------ models and reports
PerceptionModel = Annotated[
    Path, typer.Option("--model", help="Segmenter folder (weights + config.json).")
]
PolicyModel = Annotated[Path, typer.Option("--model", help="Policy folder.")]
SegmenterFolder = Annotated[Path, typer.Option(help="Segmenter folder.")]
PolicyFolder = Annotated[Path, typer.Option(help="Policy folder.")]
ShipTo = Annotated[Path, typer.Option("--out", help="Model folder to write.")]
Score = Annotated[float, typer.Option(help="Detection score threshold (as deployed).")]
JsonOut = Annotated[Path | None, typer.Option("--json", help="Write the report here.")]
Evals = Annotated[
    list[Path], typer.Option("--eval", help="Test-split evaluation JSONs to record (repeatable).")
]
RunFolder = Annotated[Path, typer.Option("--run", help="Training run folder (with model/).")]
Machine = Annotated[str, typer.Option(help="Where it was trained, for the card.")]
Resume = Annotated[bool, typer.Option("--resume", help="Continue the run in --out.")]


def ship_path(path: Path) -> Path:
    """A model folder to write: the shipped one where ``path`` names it, else ``path`` as given.

    The loaders resolve folders to read through :func:`decograsp.storage.model_folder`
    themselves, so the defaults (``models/perception``, ``models/policy``) work from any
    working directory; this does the same for the folder ``ship`` writes.
    """
    try:
        return model_folder(path)
    except CheckpointError:
        return path
