"""Building the loop's parts from model folders: one place for sim, real and the demo.

The kinds are the command line's choices too: ``--perception maskrcnn|oracle`` and
``--controller policy|scripted``.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING, Protocol

from decograsp.objects.catalog import ObjectSet, class_names
from decograsp.policy.action import Controller

if TYPE_CHECKING:
    from decograsp.cameras.sim import SimCamera
    from decograsp.loop.passes import DetectionPasses
    from decograsp.perception.detect import Detector
    from decograsp.perception.segmenter import Segmenter
    from decograsp.sim.world import SimWorld


class PerceptionKind(StrEnum):
    """Where the loop's detections come from."""

    maskrcnn = "maskrcnn"  # the shipped (or a given) Mask R-CNN: the paper's perception
    oracle = "oracle"  # the simulator's true masks, through the same PCA and calibration


class TrackerKind(StrEnum):
    """How the loop follows its target between control steps."""

    detections = "detections"  # a detection pass on every frame, as the paper's loop
    template = "template"  # passes at their own rate; a template and a motion filter between


class ControllerKind(StrEnum):
    """What turns observations into actions."""

    policy = "policy"  # the shipped (or a given) PPO policy
    scripted = "scripted"  # the straight-line controller of decograsp.policy.scripted


def load_controller(kind: ControllerKind, folder: str) -> Controller:
    """The PPO policy in ``folder`` (see :func:`~decograsp.storage.model_folder`), or scripted."""
    from decograsp.policy.scripted import ScriptedController

    if kind == ControllerKind.scripted:
        return ScriptedController()
    from decograsp.policy.checkpoint import load_policy

    return load_policy(folder)


def load_perception(kind: PerceptionKind, folder: str) -> Segmenter | None:
    """The segmenter a ``maskrcnn`` loop needs (None for ``oracle``), loaded once per run."""
    if kind == PerceptionKind.oracle:
        return None
    from decograsp.perception.checkpoint import load_segmenter

    return load_segmenter(folder, classes=class_names(ObjectSet.world))


@dataclass(frozen=True)
class Clearing:
    """The clearing options beyond the paper's loop (docs/experiments.md, "Definitions").

    Attributes:
        grasp_height: The jaws close at a height read from depth under the target.
        landing: Both finger footprints checked free in depth, targets with one first.
        memory: Failed grasps remembered by object for the trial.
        tray: The simulated cell's rim around the camera's view (a real cell's is its
            tray, docs/real-robot.md).
    """

    grasp_height: bool
    landing: bool
    memory: bool
    tray: bool


# The clearing options' defaults (the paper's loop is all four off). They were chosen
# together on dev scenes no choice had used, by a rule written before those runs: the four
# work as one (a height read from a poor mask needs the landing check, a blocked landing
# needs the memory to move on), and one at a time some of them cost tables
# (docs/experiments.md, "What each clearing ingredient buys").
CLEARING = Clearing(grasp_height=True, landing=True, memory=True, tray=True)


@dataclass(frozen=True)
class LoopSettings:
    """Limits of one grasp attempt.

    Attributes:
        max_steps: Control steps before the attempt gives up (the training env allows 40;
            the vision loop gets more for re-detections and moving targets).
        max_track_s: Streamed, the seconds of frames (capture time from the choosing
            one) before the attempt gives up: steps are then as short as the loop's
            compute, and their number says little.
        lost_frames: Frames in a row without the target before it counts as lost.
        redetections: Times a lost target is looked for again from home (with the same
            choice rule) before the attempt ends as lost.
        descend: The paper's variant for moving objects: lower the TCP while tracking
            (:func:`~decograsp.loop.aiming.step_motion`), so that the final grasp has
            less far to go.
        aim: Aim the grasp at the target (:mod:`decograsp.loop.aiming`); False: the
            paper's rule, straight down from where the trigger left the TCP.
        grasp_height: Close the jaws at a height read from depth (the camera must give
            it); False: the paper's fixed height.
        landing: Check in depth that the fingers land free, try the grasp's variants, and
            take a target whose landing is free first.
        memory: While clearing, remember failed grasps by object: change the grasp on a
            retry, defer a twice-failed object, stop at none left untried; False: stop
            after ``max_failures`` failures in a row.
        stream: Stream each step's motion as a velocity (:meth:`Robot.stream`) and go
            on to the next frame at once, rather than wait for a step's move to end; the
            aimed grasp's descent then follows the target frame by frame and the jaws
            close carried along with it (:func:`~decograsp.loop.aiming.track_down`). The
            world must run while the loop computes (a real cell, or a simulated clock).
        inline_passes: Detection passes at their own rate run on the loop's own cores:
            each pass's time is the loop's compute (the world waits for it in
            simulation); False: on a device of their own, beside the loop.
    """

    max_steps: int = 60
    max_track_s: float = 30.0
    lost_frames: int = 5
    redetections: int = 2
    descend: bool = False
    aim: bool = True
    grasp_height: bool = CLEARING.grasp_height
    landing: bool = CLEARING.landing
    memory: bool = CLEARING.memory
    stream: bool = False
    inline_passes: bool = False


class LoopOptions(Protocol):
    """What the demo's, a simulated run's and a real run's settings say about the loop."""

    depth_filter: bool
    grasp_height: bool
    landing: bool
    memory: bool


def needs_depth(segmenter: Segmenter | None, options: LoopOptions) -> bool:
    """Whether the camera must give depth: the phantom filter, the grasp planner or RGB-D."""
    return (
        options.depth_filter
        or options.grasp_height
        or options.landing
        or (segmenter is not None and segmenter.config.uses_depth)
    )


def loop_settings(
    options: LoopOptions,
    descend: bool = False,
    aim: bool = True,
    stream: bool = False,
    inline_passes: bool = False,
) -> LoopSettings:
    """The loop's settings for ``options`` (the grasp planner and the failure memory)."""
    return LoopSettings(
        descend=descend,
        aim=aim,
        grasp_height=options.grasp_height,
        landing=options.landing,
        memory=options.memory,
        stream=stream,
        inline_passes=inline_passes,
    )


def simulated_passes(kind: TrackerKind, detector: Detector) -> DetectionPasses | None:
    """A simulated cell's detection passes for ``kind`` (None: a pass on every frame)."""
    from decograsp.loop.passes import SimulatedPasses

    return SimulatedPasses(detector) if kind == TrackerKind.template else None


def make_detector(
    segmenter: Segmenter | None,
    world: SimWorld,
    camera: SimCamera,
    depth_filter: bool = False,
    arm_filter: bool = False,
) -> Detector:
    """Mask R-CNN detections with ``segmenter``, or ground-truth masks when it is None.

    ``depth_filter``: drop detections with no height above the table
    (:class:`~decograsp.perception.depth.DepthFilter`); the camera must render depth.
    ``arm_filter``: drop detections on the arm's silhouette
    (:class:`~decograsp.perception.arm_filter.ArmFilter`, the cell's arm seen by ``camera``).
    """
    from decograsp.perception.arm_filter import ArmFilter
    from decograsp.perception.depth import DepthFilter
    from decograsp.perception.detect import OracleDetector, SegmenterDetector
    from decograsp.sim.silhouette import ArmSilhouette

    phantoms = DepthFilter(camera.model) if depth_filter else None
    on_arm = ArmFilter(ArmSilhouette(camera.model)) if arm_filter else None
    if segmenter is None:
        return OracleDetector(world.class_of, camera.model, phantoms, on_arm)
    return SegmenterDetector(segmenter, camera.model, phantoms, on_arm)
