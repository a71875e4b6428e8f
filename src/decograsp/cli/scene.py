"""The simulated cell: ``decograsp scene``, ``catalog`` and ``demo``.

Each command checks its output (the PNG, the demo's folder) is writable before it builds
a world, so a bad ``--out`` costs nothing.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from decograsp.cli.loop_options import TRAY, TrayOption, with_loop_options
from decograsp.cli.options import (
    THREADS,
    Background,
    Height,
    Layout,
    SceneSeed,
    Threads,
    Viewer,
    ViewRequest,
    Width,
    finite,
    with_view_options,
)
from decograsp.inputs import check_writable, check_writable_folder
from decograsp.loop.config import LoopConfig
from decograsp.objects.catalog import CATALOG_COLUMNS, ObjectSet, catalog_rows
from decograsp.sim.layouts import MAX_SLIDE_SPEED, LayoutKind, PathKind
from decograsp.splits import SEEDS_PER_SPLIT

MAX_OBJECTS = 100  # far above what a table holds: the layout says how many fit


def scene(
    layout: Layout = LayoutKind.scattered,
    background: Background = "white",
    seed: SceneSeed = 0,
    out: Annotated[Path, typer.Option(help="PNG to write: the render beside its labels.")] = (
        Path("scene.png")
    ),
    n_objects: Annotated[
        int | None,
        typer.Option(
            min=1,
            max=MAX_OBJECTS,
            help="Objects to place (default: 10-13 scattered, 6-10 cluster).",
        ),
    ] = None,
    speed: Annotated[float, finite(0.0, MAX_SLIDE_SPEED, "Moving layout: speed in m/s.")] = 0.05,
    path: Annotated[PathKind, typer.Option(help="Moving layout: path shape.")] = PathKind.straight,
    width: Width = 600,
    height: Height = 600,
    viewer: Viewer = False,
) -> None:
    """Sample a seeded scene, render the overhead camera, and overlay the ground-truth masks."""
    if viewer and not os.environ.get("DISPLAY"):
        raise typer.BadParameter("--viewer needs a display (DISPLAY is not set)")
    if not viewer:
        check_writable(out)
    from decograsp.cli.snapshot import lay_out, render_scene_png

    world, lay = lay_out(background, width, height, layout, seed, n_objects, speed, path)
    if viewer:
        import mujoco.viewer

        mujoco.viewer.launch(world.model, world.data)
        return
    n = render_scene_png(world, out)
    typer.echo(f"wrote {out} ({lay.kind}, {n} objects on the table, seed {seed})")


def _object_set(value: str) -> ObjectSet | None:
    """``--set``: one of the catalog's sets, or ``all`` (None)."""
    if value == "all":
        return None
    if value not in tuple(ObjectSet):
        choices = ", ".join(repr(v) for v in ("all", *(s.value for s in ObjectSet)))
        raise ValueError(f"{value!r} is not one of {choices}")
    return ObjectSet(value)


def catalog(
    object_set: Annotated[
        ObjectSet | None,
        typer.Option(
            "--set",
            parser=_object_set,
            metavar=f"<all|{'|'.join(ObjectSet)}>",
            show_default=False,
            help="Which classes to list (default: all).",
        ),
    ] = None,
    markdown: Annotated[bool, typer.Option("--markdown", help="Print a Markdown table.")] = False,
) -> None:
    """List the object classes: set, size, mass, full top-view mask area M, source."""
    rows = catalog_rows(object_set)
    if markdown:
        typer.echo("| " + " | ".join(CATALOG_COLUMNS) + " |")
        typer.echo("|" + "---|" * len(CATALOG_COLUMNS))
        for r in rows:
            typer.echo("| " + " | ".join(r) + " |")
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(*CATALOG_COLUMNS)
    for r in rows:
        table.add_row(*r)
    Console().print(table)


@with_view_options
@with_loop_options()
def demo(
    objects: Annotated[
        int, typer.Option(min=1, max=MAX_OBJECTS, help="Objects to scatter on the table.")
    ] = 10,
    seed: Annotated[
        int,
        typer.Option(
            min=0, max=SEEDS_PER_SPLIT - 1, help="The scene: the dev split's scene of this seed."
        ),
    ] = 0,
    background: Background = "white",
    out: Annotated[Path, typer.Option(help="Folder for demo.gif and summary.json.")] = Path(
        "demo_out"
    ),
    gif_size: Annotated[int, typer.Option(min=32, max=1024, help="GIF frame size, px.")] = 240,
    viewer: Viewer = False,
    tray: TrayOption = TRAY,
    threads: Threads = THREADS,
    *,
    loop: LoopConfig,
    watch: ViewRequest,
) -> None:
    """Clear a simulated table with the whole system and the shipped models.

    Camera -> Mask R-CNN -> PCA pose -> PPO policy -> UR5 + RG2, re-perceiving every
    control step (the paper's Algorithm 1): one trial of the multi-object protocol on a
    table of --objects scattered objects; prints each attempt live and writes a GIF.
    --view rerun / --record FILE.rrd show or record every look, choice and step.
    """
    from decograsp.demo import DemoSettings, run_demo

    check_writable_folder(out)
    settings = DemoSettings(objects, seed, background, loop, tray, gif_size, viewer)
    with watch.open() as view:
        run_demo(settings, out, view=view)
