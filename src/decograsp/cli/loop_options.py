"""The loop's options, declared once for ``experiment``, ``run-real`` and ``demo``.

:func:`with_loop_options` adds every field of :class:`~decograsp.loop.config.LoopConfig`
to a command's signature as an option (in ``--help``'s "The loop" panel, with the
config's defaults) and hands the command one ``loop: LoopConfig``
(:func:`~decograsp.cli.groups.option_group`), so that every command names, documents and
defaults the loop alike.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, get_args

import typer

from decograsp.cli.groups import option_group
from decograsp.loop.config import CLEARING, LoopConfig, PerceptionKind
from decograsp.perception.tracking.base import TrackerKind
from decograsp.policy.action import ControllerKind
from decograsp.robots.motion import ProfileName

PANEL = "The loop"


def _option(*names: str, help: str) -> Any:
    return typer.Option(*names, help=help, rich_help_panel=PANEL)


# Every LoopConfig field, as an option's type (its declaration; a test checks none is missing).
TYPES: dict[str, Any] = {
    "perception": Annotated[
        PerceptionKind, _option(help="maskrcnn (the shipped model) or oracle (true masks).")
    ],
    "controller": Annotated[ControllerKind, _option(help="policy (shipped PPO) or scripted.")],
    "perception_model": Annotated[Path, _option(help="Segmenter folder.")],
    "policy_model": Annotated[Path, _option(help="Policy folder.")],
    "depth_filter": Annotated[
        bool,
        _option(
            "--depth-filter",
            help="The camera gives depth too, and a detection with no height above the "
            "table is dropped as a phantom (docs/perception.md, depth).",
        ),
    ],
    "arm_filter": Annotated[
        bool,
        _option(
            "--arm-filter",
            help="A detection lying on the robot's own silhouette (the arm posed at its "
            "joint angles, seen from the calibrated camera) is dropped (docs/perception.md, "
            "the arm).",
        ),
    ],
    "grasp_height": Annotated[
        bool,
        _option(
            "--grasp-height/--no-grasp-height",
            help="Close the jaws at a height read from depth under the target (the camera "
            "gives depth); --no-grasp-height: the paper's fixed height (docs/experiments.md).",
        ),
    ],
    "landing": Annotated[
        bool,
        _option(
            "--landing/--no-landing",
            help="Open the jaws only as wide as the target needs, check in depth that both "
            "fingers land free, try small yaw and offset changes if not, and take targets "
            "with a free landing first.",
        ),
    ],
    "memory": Annotated[
        bool,
        _option(
            "--memory/--no-memory",
            help="Remember failed grasps by object: a retry changes the grasp, a "
            "twice-failed object goes last, three failures and it is left (--no-memory: "
            "three failures in a row end the table).",
        ),
    ],
    "tracker": Annotated[
        TrackerKind,
        _option(
            help="detections (a Mask R-CNN pass on every frame, the paper's loop) or "
            "template (passes at their own rate, a template and a motion filter in every "
            "frame between them, each step's motion streamed and the grasp's descent "
            "following the target; docs/experiments.md, moving targets).",
        ),
    ],
    "aim": Annotated[
        bool,
        _option(
            "--aim/--no-aim",
            help="Aim the grasp at the tracked target (--no-aim: the paper's rule, "
            "straight down from where the trigger left the gripper).",
        ),
    ],
    "descend": Annotated[
        bool,
        _option("--descend", help="Moving: descend while tracking (the paper's variant)."),
    ],
    "inline_passes": Annotated[
        bool,
        _option(
            "--inline-passes",
            help="Template tracker, simulated cell: run each Mask R-CNN pass on the loop's "
            "own cores (its time added to its step) instead of a device of its own.",
        ),
    ],
    "pipeline": Annotated[
        bool,
        _option(
            "--pipeline",
            help="Choose the next target from above the drop zone (the arm out of view) "
            "and go straight to the hover point above it, where the policy takes over "
            "(default: from home each time, the policy's steps the whole way).",
        ),
    ],
    "speed_profile": Annotated[
        ProfileName,
        _option(
            help="How fast the arm moves: pendant (0.25 m/s, 0.5 rad/s joints: the caps "
            "every figure so far was made with), cobot (250 mm/s everywhere, a cell beside "
            "people) or rated (the UR5's own 1 m/s and 180 deg/s); a real cell's file "
            "caps it (docs/real-robot.md, speed profiles).",
        ),
    ],
}

TrayOption = Annotated[
    bool,
    typer.Option(
        "--tray/--no-tray",
        help="A rim around the camera's view of the table keeps pushed objects in view "
        "(outside the image; docs/simulator.md).",
    ),
]
TRAY = CLEARING.tray


def _config(**given: Any) -> LoopConfig:
    return LoopConfig(**{k: str(v) if isinstance(v, Path) else v for k, v in given.items()})


def with_loop_options(
    *, leave_out: tuple[str, ...] = ()
) -> Callable[[Callable[..., None]], Callable[..., None]]:
    """A command decorator: the loop's options added, a ``loop: LoopConfig`` handed in.

    ``leave_out``: fields the command cannot vary (they keep the config's defaults), e.g.
    a real cell's perception.
    """
    defaults, options = LoopConfig(), {}
    for name, kind in TYPES.items():
        if name not in leave_out:
            default = getattr(defaults, name)  # model folders are paths on the command line
            options[name] = (kind, Path(default) if get_args(kind)[0] is Path else default)
    return option_group("loop", options, _config)
