"""What the loop is: one frozen :class:`LoopConfig`, chosen on every command line.

A simulated run, a real run and the demo each nest one (``settings.loop``), record it in
their files and build the loop's parts from it (:mod:`decograsp.loop.build`); the command
line declares its options once (:mod:`decograsp.cli.loop_options`). The kinds are the
command line's choices too: ``--perception maskrcnn|oracle``, ``--controller
policy|scripted``, ``--tracker detections|template``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import StrEnum

from decograsp.perception.tracking.base import TrackerKind
from decograsp.policy.action import ControllerKind
from decograsp.robots.motion import PROFILES, ProfileName, SpeedProfile
from decograsp.storage import SHIPPED_PERCEPTION, SHIPPED_POLICY


class PerceptionKind(StrEnum):
    """Where the loop's detections come from."""

    maskrcnn = "maskrcnn"  # the shipped (or a given) Mask R-CNN: the paper's perception
    oracle = "oracle"  # the simulator's true masks, through the same PCA and calibration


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
class LoopConfig:
    """The loop's configuration: what perceives, what acts, and every option of the loop.

    Attributes:
        perception: Mask R-CNN or the simulator's true masks.
        controller: The PPO policy or the scripted controller.
        perception_model: Segmenter folder (:func:`decograsp.storage.model_folder`).
        policy_model: Policy folder.
        depth_filter: The camera gives depth, and detections with no height above the
            table are dropped as phantoms.
        arm_filter: Detections on the robot's own silhouette are dropped.
        grasp_height: Close the jaws at a height read from depth (the camera must give
            it); False: the paper's fixed height.
        landing: Check in depth that the fingers land free, try the grasp's variants, and
            take a target whose landing is free first.
        memory: While clearing, remember failed grasps by object: change the grasp on a
            retry, defer a twice-failed object, stop at none left untried; False: stop
            after ``max_failures`` failures in a row.
        tracker: A detection pass on every frame, or passes at their own rate with the
            target followed by a template between them (:mod:`decograsp.loop.passes`);
            with passes at their own rate each step's motion is streamed as a velocity
            (:meth:`Robot.stream`) and the aimed grasp's descent follows the target frame
            by frame (:func:`~decograsp.policy.action.track_down`). The world must then
            run while the loop computes (a real cell, or a simulated clock).
        aim: Aim the grasp at the target (:mod:`decograsp.loop.aiming`); False: the
            paper's rule, straight down from where the trigger left the TCP.
        descend: The paper's variant for moving objects: lower the TCP while tracking
            (:func:`~decograsp.policy.action.step_motion`), so that the final grasp has
            less far to go.
        inline_passes: Detection passes at their own rate run on the loop's own cores:
            each pass's time is the loop's compute (the world waits for it in
            simulation); False: on a device of their own, beside the loop.
        pipeline: The next target is chosen from above the drop zone (the arm out of the
            camera's view) and the arm goes straight to the hover point above each chosen
            target, where the policy takes over; False: the paper's, every attempt from
            home, the policy's steps the whole way.
        speed_profile: How fast the arm moves (:data:`decograsp.robots.motion.PROFILES`):
            ``pendant``, ``cobot`` or ``rated``; a real cell's file can cap it.
    """

    perception: PerceptionKind = PerceptionKind.maskrcnn
    controller: ControllerKind = ControllerKind.policy
    perception_model: str = SHIPPED_PERCEPTION
    policy_model: str = SHIPPED_POLICY
    depth_filter: bool = False
    arm_filter: bool = False
    grasp_height: bool = CLEARING.grasp_height
    landing: bool = CLEARING.landing
    memory: bool = CLEARING.memory
    tracker: TrackerKind = TrackerKind.detections
    aim: bool = True
    descend: bool = False
    inline_passes: bool = False
    pipeline: bool = False
    speed_profile: ProfileName = ProfileName.pendant

    def __post_init__(self) -> None:
        for name, kind in (
            ("perception", PerceptionKind),
            ("controller", ControllerKind),
            ("tracker", TrackerKind),
            ("speed_profile", ProfileName),
        ):
            object.__setattr__(self, name, kind(getattr(self, name)))  # a run file's string

    def for_scene(self, moving: bool) -> LoopConfig:
        """The configuration a scene runs (still tables never use the paper's descent).

        The descent is the paper's variant for moving objects.
        """
        return self if moving or not self.descend else replace(self, descend=False)

    @property
    def profile(self) -> SpeedProfile:
        """The arm's speed profile."""
        return PROFILES[self.speed_profile]

    @property
    def stream(self) -> bool:
        """Each step's motion is streamed (passes at their own rate, camera-rate steps)."""
        return self.tracker == TrackerKind.template


@dataclass(frozen=True)
class AttemptLimits:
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
    """

    max_steps: int = 60
    max_track_s: float = 30.0
    lost_frames: int = 5
    redetections: int = 2
