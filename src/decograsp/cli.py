"""The ``decograsp`` command line: thin commands over the library.

User mistakes (bad arguments, impossible layouts, missing files) end with one line on
stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from enum import StrEnum
from pathlib import Path
from typing import Annotated, ParamSpec, TypeVar

import typer

from decograsp.errors import DecograspError
from decograsp.splits import Split, check_split, check_training_seed

app = typer.Typer(
    help="decograsp: robotic grasping with perception (Mask R-CNN + PCA) and control (PPO) "
    "trained separately. Simulated UR5 + RG2 cell in MuJoCo.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def main() -> None:
    """Simulated grasping cell, perception, policy and experiments of decograsp.

    Start with ``decograsp scene --help``. Every command that samples takes ``--seed``;
    the same seed gives the same scene, byte for byte.
    """


P = ParamSpec("P")
R = TypeVar("R")


def _friendly(fn: Callable[P, R]) -> Callable[P, R]:
    """Turn decograsp's own errors into one line and exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        try:
            return fn(*args, **kwargs)
        except DecograspError as e:
            typer.secho(f"error: {e}", err=True, fg=typer.colors.RED)
            raise typer.Exit(2) from None

    return wrapper


class LayoutChoice(StrEnum):
    """Scene layouts of ``decograsp scene``."""

    single = "single"
    scattered = "scattered"
    cluster = "cluster"
    moving = "moving"


class PathChoice(StrEnum):
    """Paths of a moving object."""

    straight = "straight"
    circular = "circular"
    random = "random"


@app.command()
@_friendly
def scene(
    layout: Annotated[LayoutChoice, typer.Option(help="Scene layout to sample.")] = (
        LayoutChoice.scattered
    ),
    background: Annotated[
        str, typer.Option(help="Table colour: white, brown, green, or 'r,g,b' in [0, 1].")
    ] = "white",
    seed: Annotated[int, typer.Option(help="Seed of the layout sampler.")] = 0,
    out: Annotated[Path, typer.Option(help="PNG to write: the render beside its labels.")] = (
        Path("scene.png")
    ),
    n_objects: Annotated[
        int | None, typer.Option(help="Objects to place (default: 10-13 scattered, 6-10 cluster).")
    ] = None,
    speed: Annotated[float, typer.Option(help="Moving layout: speed in m/s.")] = 0.05,
    path: Annotated[PathChoice, typer.Option(help="Moving layout: path shape.")] = (
        PathChoice.straight
    ),
    width: Annotated[int, typer.Option(help="Image width, px.")] = 600,
    height: Annotated[int, typer.Option(help="Image height, px.")] = 600,
    viewer: Annotated[
        bool, typer.Option("--viewer", help="Open MuJoCo's interactive viewer (needs a display).")
    ] = False,
) -> None:
    """Sample a seeded scene, render the overhead camera, and overlay the ground-truth masks."""
    if viewer and not os.environ.get("DISPLAY"):
        raise typer.BadParameter("--viewer needs a display (DISPLAY is not set)")
    import numpy as np

    from decograsp.cameras.snapshot import render_scene_png
    from decograsp.sim import layouts
    from decograsp.sim.scene import SceneConfig
    from decograsp.sim.world import SimWorld

    world = SimWorld(SceneConfig(background=background, width=width, height=height))
    rng = np.random.default_rng(seed)
    kwargs: dict[str, object] = {}
    if layout in (LayoutChoice.scattered, LayoutChoice.cluster) and n_objects is not None:
        kwargs["n_objects"] = n_objects
    if layout is LayoutChoice.moving:
        kwargs.update(speed=speed, path=path.value)
    lay = layouts.make_layout(layout.value, world, rng, **kwargs)
    layouts.apply(world, lay)
    if viewer:
        import mujoco.viewer

        mujoco.viewer.launch(world.model, world.data)
        return
    n = render_scene_png(world, out)
    typer.echo(f"wrote {out} ({lay.kind}, {n} objects on the table, seed {seed})")


class SetChoice(StrEnum):
    """Object sets of the catalog."""

    all = "all"
    train = "train"
    world = "world"


@app.command()
@_friendly
def catalog(
    object_set: Annotated[SetChoice, typer.Option("--set", help="Which classes to list.")] = (
        SetChoice.all
    ),
    markdown: Annotated[bool, typer.Option("--markdown", help="Print a Markdown table.")] = False,
) -> None:
    """List the object classes: set, size, mass, full top-view mask area M, source."""
    from rich.console import Console
    from rich.table import Table

    from decograsp.objects.catalog import CATALOG
    from decograsp.objects.mask_area import full_mask_area

    header = (
        "class",
        "set",
        "L x W x H (mm)",
        "mass (kg)",
        "M (px, 600x600)",
        "round/square",
        "modelled on",
    )
    rows = []
    for c in CATALOG.values():
        if object_set is not SetChoice.all and c.set != object_set.value:
            continue
        hx, hy, top = c.bounds()
        rows.append(
            (
                c.name,
                c.set,
                f"{2000 * hx:.0f} x {2000 * hy:.0f} x {1000 * top:.0f}",
                f"{c.mass:.3f}",
                f"{full_mask_area(c.name):.0f}",
                "yes" if c.symmetric else "",
                c.source,
            )
        )
    if markdown:
        typer.echo("| " + " | ".join(header) + " |")
        typer.echo("|" + "---|" * len(header))
        for r in rows:
            typer.echo("| " + " | ".join(r) + " |")
        return
    table = Table(*header)
    for r in rows:
        table.add_row(*r)
    Console().print(table)


@app.command()
@_friendly
def demo(
    objects: Annotated[int, typer.Option(help="Objects to scatter on the table.")] = 10,
    seed: Annotated[int, typer.Option(help="Seed of the layout.")] = 0,
    background: Annotated[str, typer.Option(help="Table colour (white, brown, green).")] = "white",
    out: Annotated[Path, typer.Option(help="Folder for demo.gif and summary.json.")] = Path(
        "demo_out"
    ),
    perception: Annotated[
        str, typer.Option(help="maskrcnn (shipped segmenter) or oracle (true masks).")
    ] = "maskrcnn",
    controller: Annotated[str, typer.Option(help="policy (shipped PPO) or scripted.")] = "policy",
    gif_size: Annotated[int, typer.Option(help="GIF frame size, px.")] = 240,
    viewer: Annotated[
        bool, typer.Option("--viewer", help="Show MuJoCo's viewer (needs a display).")
    ] = False,
) -> None:
    """Clear a simulated table with the whole system and the shipped models.

    Camera -> Mask R-CNN -> PCA pose -> PPO policy -> UR5 + RG2, re-perceiving every
    control step (the paper's Algorithm 1); prints each attempt live and writes a GIF.
    """
    import torch

    from decograsp.demo import DemoSettings, run_demo

    if perception not in ("maskrcnn", "oracle") or controller not in ("policy", "scripted"):
        raise typer.BadParameter("--perception maskrcnn|oracle, --controller policy|scripted")
    if objects < 1:
        raise typer.BadParameter("--objects must be at least 1")
    torch.set_num_threads(2)
    settings = DemoSettings(
        objects=objects,
        seed=seed,
        background=background,
        perception=perception,  # type: ignore[arg-type]
        controller=controller,  # type: ignore[arg-type]
        gif_size=gif_size,
        viewer=viewer,
    )
    run_demo(settings, out)


@app.command()
@_friendly
def calibrate(
    out: Annotated[Path, typer.Option(help="Calibration file to write (JSON).")] = Path(
        "calibration.json"
    ),
    image: Annotated[
        Path | None, typer.Option(help="Calibrate from this photo of the board (undistorted).")
    ] = None,
    intrinsics: Annotated[
        Path | None,
        typer.Option(help="JSON {width, height, fx, fy, cx, cy} of the camera behind --image."),
    ] = None,
    realsense: Annotated[
        bool, typer.Option("--realsense", help="Capture the board with a RealSense.")
    ] = False,
    serial: Annotated[str | None, typer.Option(help="RealSense serial (default: any).")] = None,
    sim: Annotated[
        bool,
        typer.Option("--sim", help="Calibrate the simulated camera from a rendered board."),
    ] = False,
    board: Annotated[
        Path | None,
        typer.Option(
            help="Board JSON (MarkerBoard fields). Default: 4x3 DICT_4X4_50 markers of 60 mm "
            "at 160 mm pitch, centred on the table-frame origin."
        ),
    ] = None,
    print_board: Annotated[
        Path | None, typer.Option(help="Write the printable board (PNG, 2 px/mm) and stop.")
    ] = None,
    max_reprojection_px: Annotated[
        float, typer.Option(help="Largest RMS reprojection error accepted, px.")
    ] = 1.0,
) -> None:
    """Fit the camera to the table from an ArUco marker board; write the calibration file.

    Print the board (--print-board), lay it flat on the table at the place its JSON
    states, then calibrate from exactly one source: --realsense, --image with
    --intrinsics, or --sim. The fit checks the corners' spread, the homography's
    conditioning and the reprojection error, and refuses a calibration it cannot trust.
    See docs/real-robot.md.
    """
    import json

    from PIL import Image

    from decograsp.objects.board import MarkerBoard
    from decograsp.perception.calibration import (
        calibrate_image,
        mapping_difference_mm,
        save_calibration,
    )
    from decograsp.storage import atomic_write_image
    from decograsp.types import CameraIntrinsics

    layout = MarkerBoard()
    if board is not None:
        try:
            layout = MarkerBoard.from_json(json.loads(board.read_text()))
        except (OSError, ValueError, TypeError) as e:
            raise typer.BadParameter(f"--board {board}: {e}") from None
    if print_board is not None:
        atomic_write_image(print_board, Image.fromarray(layout.image()))
        w, h = layout.sheet_size()
        typer.echo(f"wrote {print_board}: {w * 1000:.0f} x {h * 1000:.0f} mm at 100 % scale")
        return
    if sum((image is not None, realsense, sim)) != 1:
        raise typer.BadParameter("give exactly one of --image, --realsense, --sim")
    truth = None
    if sim:
        os.environ.setdefault("MUJOCO_GL", "egl")
        from decograsp.cameras.sim import SimCamera
        from decograsp.sim.scene import SceneConfig
        from decograsp.sim.world import SimWorld

        world = SimWorld(SceneConfig(board=layout, roster=("corn",)))
        with SimCamera(world, segmentation=False) as camera:
            rgb, truth = camera.read().rgb, camera.model
        k = truth.intrinsics
    elif realsense:
        import numpy as np

        from decograsp.cameras.realsense import RealSenseCamera

        with RealSenseCamera(np.eye(4), serial=serial).connect() as camera:
            rgb, k = camera.read().rgb, camera.model.intrinsics
    else:
        from decograsp.storage import read_rgb

        if intrinsics is None:
            raise typer.BadParameter("--image needs --intrinsics (the camera's JSON)")
        try:
            k = CameraIntrinsics(**json.loads(intrinsics.read_text()))
        except (OSError, ValueError, TypeError) as e:
            raise typer.BadParameter(f"--intrinsics {intrinsics}: {e}") from None
        rgb = read_rgb(image)  # type: ignore[arg-type]
    camera_fit, report, seen = calibrate_image(rgb, layout, k, max_reprojection_px)
    save_calibration(out, camera_fit, report, layout.as_json())
    typer.echo(
        f"{len(seen.ids)} of {len(layout.ids)} markers ({report.n_points} corners); "
        f"reprojection {report.rms_px:.3f} px RMS (max {report.max_px:.3f}); "
        f"homography {report.homography_rms_px:.3f} px RMS, condition "
        f"{report.homography_condition:.3g}; back-projection {report.table_rms_mm:.3f} mm RMS; "
        f"camera {report.camera_height_m:.3f} m above the table"
    )
    if seen.foreign_ids:
        typer.echo(f"ignored markers not on this board: {list(seen.foreign_ids)}")
    if truth is not None:
        errs = [mapping_difference_mm(camera_fit, truth, k.width, k.height, z) for z in (0, 0.05)]
        typer.echo(
            f"against the simulator's exact camera: {errs[0]:.3f} mm at the table, "
            f"{errs[1]:.3f} mm at 5 cm height (largest over the image)"
        )
    typer.echo(f"wrote {out}")


data_app = typer.Typer(
    help="Perception datasets: synthetic renders and LabelMe imports.", no_args_is_help=True
)
perception_app = typer.Typer(help="The segmenter: train, evaluate, show.", no_args_is_help=True)
app.add_typer(data_app, name="data")
app.add_typer(perception_app, name="perception")


@data_app.command("generate")
@_friendly
def data_generate(
    out: Annotated[Path, typer.Option(help="Dataset folder to write (or resume).")],
    images: Annotated[int, typer.Option(help="Number of images.")] = 1000,
    seed: Annotated[int, typer.Option(help="Seed; image i depends only on (seed, i).")] = 0,
    width: Annotated[int, typer.Option(help="Image width, px.")] = 600,
    height: Annotated[int, typer.Option(help="Image height, px.")] = 600,
) -> None:
    """Render domain-randomised scenes of the 21 world classes with COCO instance masks.

    Table colours and textures (never the paper's white/brown/green test tables), lights,
    camera pose, object colours and sizes, clutter density and the arm's pose are drawn
    per image. Interrupt at any time: rerunning the same command resumes.
    """
    from decograsp.perception.data.synthetic import generate

    path = generate(out, images, check_training_seed(seed), width, height)
    typer.echo(f"wrote {path}")


@data_app.command("import-labelme")
@_friendly
def data_import_labelme(
    src: Annotated[Path, typer.Argument(help="Folder of LabelMe JSON files (searched deeply).")],
    classes: Annotated[Path, typer.Option(help="Class list file, one name per line.")],
    out: Annotated[Path, typer.Option(help="Dataset folder to create.")],
) -> None:
    """Convert LabelMe annotations to a COCO dataset with a fixed class list.

    Malformed files and unknown labels are skipped with a reason in import_report.json.
    """
    from decograsp.perception.data.labelme import import_labelme, read_class_list

    report = import_labelme(src, read_class_list(classes), out)
    typer.echo(report.summary())


@perception_app.command("train")
@_friendly
def perception_train(
    data: Annotated[Path, typer.Option(help="Dataset folder (COCO format).")],
    out: Annotated[Path, typer.Option(help="Run folder (checkpoints, TensorBoard, model/).")],
    config: Annotated[str, typer.Option(help="Segmenter preset: lite (CPU) or paper.")] = "lite",
    iterations: Annotated[int, typer.Option(help="Optimizer steps.")] = 6000,
    batch_size: Annotated[int, typer.Option(help="Images per step.")] = 4,
    lr: Annotated[float, typer.Option(help="Peak learning rate (AdamW).")] = 6e-4,
    warmup: Annotated[int, typer.Option(help="Linear warm-up steps before the cosine.")] = 300,
    seed: Annotated[int, typer.Option(help="Seed of batches, augmentation, init.")] = 0,
    time_budget: Annotated[
        float | None, typer.Option(help="Stop cleanly after this many minutes.")
    ] = None,
    resume: Annotated[bool, typer.Option("--resume", help="Continue the run in --out.")] = False,
    init_weights: Annotated[
        Path | None, typer.Option(help="Local torchvision checkpoint to start from.")
    ] = None,
    threads: Annotated[int | None, typer.Option(help="Torch CPU threads.")] = None,
) -> None:
    """Train a Mask R-CNN segmenter on a dataset folder, from scratch or --init-weights.

    To fine-tune a shipped model, pass --init-weights models/perception/weights.safetensors
    with a lower --lr and a short --warmup. Checkpoints are written atomically every 200
    steps and at the end; --resume continues with exactly the batches an uninterrupted run
    would have seen.
    """
    import torch

    from decograsp.perception.training.train import TrainConfig, train

    if threads:
        torch.set_num_threads(threads)
    cfg = TrainConfig(
        data=str(data),
        config=config,
        iterations=iterations,
        batch_size=batch_size,
        lr=lr,
        warmup=warmup,
        seed=seed,
        init_weights=str(init_weights) if init_weights else None,
    )
    result = train(
        cfg, out, resume=resume, time_budget=None if time_budget is None else time_budget * 60
    )
    typer.echo(
        f"{result.stopped_by}: {result.iteration} steps in {result.wall_seconds / 60:.1f} "
        f"min ({result.bad_steps} non-finite steps skipped); model in {out}/model"
    )
    if result.stopped_by == "nan":
        raise typer.Exit(1)


@perception_app.command("eval")
@_friendly
def perception_eval(
    model: Annotated[Path, typer.Option(help="Model folder (weights + config.json).")] = Path(
        "models/perception"
    ),
    scenes: Annotated[int, typer.Option(help="Held-out scenes to render.")] = 20,
    seed: Annotated[int, typer.Option(help="Seed of the held-out scenes, 0-999.")] = 0,
    split: Annotated[
        Split,
        typer.Option(help="dev (choosing between models) or test (model cards): disjoint scenes."),
    ] = Split.dev,
    background: Annotated[str, typer.Option(help="Test table: white, brown or green.")] = ("white"),
    layout: Annotated[LayoutChoice, typer.Option(help="Scene layout.")] = LayoutChoice.scattered,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the metrics here.")] = (
        None
    ),
    threads: Annotated[int | None, typer.Option(help="Torch CPU threads.")] = None,
    score: Annotated[float, typer.Option(help="Detection score threshold (as deployed).")] = 0.5,
) -> None:
    """Score a segmenter on fresh simulated scenes: COCO mask AP, class accuracy, pose error."""
    import json

    import torch

    from decograsp.perception.checkpoint import load_segmenter
    from decograsp.perception.training.evaluate import evaluate, write_report

    if threads:
        torch.set_num_threads(threads)
    from decograsp.splits import job_seed

    job_seed(check_split(split.value), seed, scenes - 1)  # bad --seed or --scenes: no work
    segmenter = load_segmenter(model)
    segmenter.score_threshold = score
    report = evaluate(
        segmenter,
        scenes,
        seed,
        background,
        layout.value,
        split=check_split(split.value),
    )
    report["model"] = str(model)
    if json_out is not None:
        write_report(json_out, report)
    summary = {k: v for k, v in report.items() if k != "per_class_ap50"}
    typer.echo(json.dumps(summary, indent=2))


@perception_app.command("show")
@_friendly
def perception_show(
    image: Annotated[Path, typer.Option(help="RGB image (PNG/JPEG) of the table.")],
    out: Annotated[Path, typer.Option(help="Figure to write (PNG).")],
    model: Annotated[Path, typer.Option(help="Model folder.")] = Path("models/perception"),
    score: Annotated[float, typer.Option(help="Minimum detection score.")] = 0.5,
) -> None:
    """Segment an image and draw masks, labels, PCA centres (green) and main axes (red)."""
    from decograsp.perception.checkpoint import load_segmenter
    from decograsp.perception.overlay import draw_pca
    from decograsp.storage import atomic_write_image, read_rgb

    rgb = read_rgb(image)
    segmenter = load_segmenter(model)
    segmenter.score_threshold = score
    found = segmenter.predict(rgb)
    labels = [f"{p.class_name} {p.score:.2f}" for p in found]
    atomic_write_image(out, draw_pca(rgb, [p.mask for p in found], labels))
    typer.echo(f"wrote {out}: {len(found)} instances ({segmenter.last_infer_ms:.0f} ms)")


@perception_app.command("ship")
@_friendly
def perception_ship(
    run: Annotated[Path, typer.Option(help="Training run folder (with model/).")],
    eval_json: Annotated[
        list[Path], typer.Option("--eval", help="Evaluation JSONs to record (repeatable).")
    ],
    out: Annotated[Path, typer.Option(help="Model folder to write.")] = Path("models/perception"),
    machine: Annotated[str, typer.Option(help="Where it was trained, for the card.")] = (
        "2 CPU cores"
    ),
    time_budget: Annotated[
        float | None, typer.Option(help="The --time-budget the run used (minutes).")
    ] = None,
) -> None:
    """Copy a run's model into a model folder with its metrics and a model card."""
    from decograsp.perception.training.model_card import ship

    path = ship(run, eval_json, out, machine, time_budget)
    typer.echo(f"shipped {path}")


@perception_app.command("card")
@_friendly
def perception_card(
    eval_json: Annotated[
        list[Path], typer.Option("--eval", help="Test-split evaluation JSONs (repeatable).")
    ],
    model: Annotated[Path, typer.Option(help="Shipped model folder.")] = Path("models/perception"),
) -> None:
    """Rewrite a shipped model's metrics and card from new test-split evaluations.

    The weights and the training record are kept; evaluate the same weights first
    (`perception eval --model DIR --split test --json E.json`).
    """
    from decograsp.perception.training.model_card import recard

    typer.echo(f"rewrote {recard(model, eval_json)}")


policy_app = typer.Typer(help="The PPO policy: train, evaluate, ship.", no_args_is_help=True)
app.add_typer(policy_app, name="policy")


class ObjectsChoice(StrEnum):
    """Object sets of the policy environment."""

    train = "train"
    world = "world"


@policy_app.command("train")
@_friendly
def policy_train(
    out: Annotated[Path, typer.Option(help="Run folder (checkpoints, curves, model/).")],
    preset: Annotated[str, typer.Option(help="PPO preset: fast (CPU-tuned) or paper.")] = "fast",
    timesteps: Annotated[int, typer.Option(help="Environment steps in total.")] = 30_000,
    seed: Annotated[int, typer.Option(help="Seed of the environment and the agent.")] = 0,
    eval_every: Annotated[int, typer.Option(help="Steps between evaluations.")] = 2048,
    eval_episodes: Annotated[int, typer.Option(help="Episodes per evaluation.")] = 30,
    stop_at: Annotated[
        float | None, typer.Option(help="Stop once an evaluation reaches this success rate.")
    ] = None,
    envs: Annotated[
        int, typer.Option(help="Environments (>1: worker processes; 1 is fastest on 2 cores).")
    ] = 1,
    resume: Annotated[bool, typer.Option("--resume", help="Continue the run in --out.")] = False,
) -> None:
    """Train the paper's PPO policy on decograsp/Grasp-v0 with privileged poses.

    Evaluates every --eval-every steps on fixed episodes, keeps the best weights in
    OUT/best (what `policy ship` takes), and draws OUT/reward_curve.png.
    """
    import torch

    from decograsp.policy.train import PolicyTrainConfig, train_policy

    torch.set_num_threads(1)  # a 6-512-512 MLP: threads cost more than they give
    cfg = PolicyTrainConfig(
        preset=preset,
        timesteps=timesteps,
        seed=check_training_seed(seed),
        eval_every=eval_every,
        eval_episodes=eval_episodes,
        stop_at=stop_at,
        n_envs=envs,
    )
    result = train_policy(cfg, out, resume=resume)
    last = result.evals[-1]["success_rate"] if result.evals else None
    typer.echo(
        f"{result.timesteps} steps, {result.episodes} episodes in "
        f"{result.wall_seconds / 60:.1f} min; last evaluation success {last}; "
        f"policy in {out}/model, curve in {out}/reward_curve.png"
    )


@policy_app.command("eval")
@_friendly
def policy_eval(
    model: Annotated[str, typer.Option(help="Policy folder, or 'scripted'.")] = "models/policy",
    episodes: Annotated[int, typer.Option(help="Episodes.")] = 200,
    seed: Annotated[int, typer.Option(help="Seed of the episodes, 0-999.")] = 0,
    split: Annotated[
        Split,
        typer.Option(help="dev (choosing) or test (model cards): disjoint episodes."),
    ] = Split.dev,
    objects: Annotated[
        ObjectsChoice, typer.Option(help="train (7 YCB) or world (21 unseen).")
    ] = ObjectsChoice.train,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the report here.")] = (
        None
    ),
) -> None:
    """Evaluate a policy (or the scripted controller) on seeded episodes."""
    import json

    import torch

    from decograsp.policy.checkpoint import load_policy
    from decograsp.policy.evaluate import Controller, evaluate
    from decograsp.policy.scripted import ScriptedController
    from decograsp.splits import job_seed
    from decograsp.storage import atomic_write_json

    job_seed(check_split(split.value), seed, episodes - 1)
    torch.set_num_threads(1)
    controller: Controller = ScriptedController() if model == "scripted" else load_policy(model)
    report = evaluate(
        controller,
        episodes,
        seed,
        objects.value,  # type: ignore[arg-type]
        split=check_split(split.value),
    )
    report["model"] = model
    if json_out is not None:
        atomic_write_json(json_out, report)
    typer.echo(json.dumps({k: v for k, v in report.items() if k != "episodes"}, indent=2))


@policy_app.command("ship")
@_friendly
def policy_ship(
    run: Annotated[Path, typer.Option(help="Training run folder (with model/).")],
    eval_json: Annotated[
        list[Path],
        typer.Option("--eval", help="`policy eval` JSONs, scripted ones too (repeatable)."),
    ],
    out: Annotated[Path, typer.Option(help="Policy folder to write.")] = Path("models/policy"),
    machine: Annotated[str, typer.Option(help="Where it was trained, for the card.")] = (
        "2 CPU cores"
    ),
    checkpoint: Annotated[
        str, typer.Option(help="best (best periodic evaluation) or model (final weights).")
    ] = "best",
) -> None:
    """Copy a run's policy into a model folder with its metrics, curve and model card.

    Evaluate the same weights first (`policy eval --model RUN/best`) and pass the JSONs.
    """
    from decograsp.policy.model_card import ship

    typer.echo(f"shipped {ship(run, eval_json, out, machine, checkpoint)}")


@policy_app.command("card")
@_friendly
def policy_card(
    eval_json: Annotated[
        list[Path],
        typer.Option("--eval", help="Test-split `policy eval` JSONs, scripted ones too."),
    ],
    model: Annotated[Path, typer.Option(help="Shipped policy folder.")] = Path("models/policy"),
) -> None:
    """Rewrite a shipped policy's metrics and card from new test-split evaluations.

    The weights, training record and curve are kept; evaluate the same weights first
    (`policy eval --model DIR --split test --json E.json`).
    """
    from decograsp.policy.model_card import recard

    typer.echo(f"rewrote {recard(model, eval_json)}")


def _register_experiments() -> None:
    from decograsp.experiments.commands import end_to_end, experiment, report, run_all, run_real

    app.command("experiment")(_friendly(experiment))
    app.command("run-real")(_friendly(run_real))
    experiments_app = typer.Typer(
        help="All experiments at once, and the report beside the paper.", no_args_is_help=True
    )
    experiments_app.command("run")(_friendly(run_all))
    experiments_app.command("report")(_friendly(report))
    experiments_app.command("end-to-end")(_friendly(end_to_end))
    app.add_typer(experiments_app, name="experiments")


_register_experiments()


if __name__ == "__main__":
    app()
