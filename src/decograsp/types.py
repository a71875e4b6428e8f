"""Typed contracts between the stages of decograsp.

All quantities are SI (metres, radians, seconds, newtons, kilograms) and all poses live in
the *table frame*: origin at the centre of the table top, x to the right and y away from the
robot base as seen from the overhead camera, z up. Image coordinates are (u, v) in pixels,
u to the right, v down, origin at the centre of the top-left pixel.

Planar orientations of objects and of the parallel gripper are symmetric under a half turn
and are wrapped to [-pi/2, pi/2] with :func:`wrap_half_turn`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class ObjectPose:
    """Planar pose of an object lying on the table (the paper's 3-DOF setting).

    Attributes:
        x: Centre of the object's footprint along the table x axis, metres.
        y: Centre along the table y axis, metres.
        theta: Angle of the object's main (longest) axis against the table x axis,
            radians in [-pi/2, pi/2).

    """

    x: float
    y: float
    theta: float

    def as_array(self) -> NDArray[np.float64]:
        """Return ``[x, y, theta]``."""
        return np.array([self.x, self.y, self.theta], dtype=np.float64)


@dataclass(frozen=True)
class ObjectState:
    """Ground truth about one object instance in the simulated world.

    Attributes:
        name: Instance name, unique in the scene (e.g. ``"corn"`` or ``"corn_1"``).
        class_name: Catalog class of the instance.
        pose: Planar pose in the table frame.
        z: Height of the body origin above the table top, metres (0 when resting upright
            in its catalog pose; larger when lifted or lying on another object).
        on_table: True when the instance is inside the table area and not parked away.

    """

    name: str
    class_name: str
    pose: ObjectPose
    z: float
    on_table: bool


@dataclass(frozen=True)
class RobotState:
    """What the controller knows about the arm and gripper.

    Attributes:
        tcp: End-effector (tool centre point, between the fingertips) pose ``(x_r, y_r,
            theta_r)`` in the table frame; ``theta_r`` is the direction of the jaw faces,
            so that ``theta_r == theta`` of an object closes the fingers across its minor
            axis.
        z: TCP height above the table, metres.
        joints: The six UR5 joint angles in radians (shoulder_pan ... wrist_3).
        gripper_width: Measured opening between the finger pads, metres (0 .. 0.110).

    """

    tcp: ObjectPose
    z: float
    joints: tuple[float, ...]
    gripper_width: float


@dataclass(frozen=True)
class GraspResult:
    """Outcome of one physical grasp (descend, close, lift).

    Success follows the paper: an object was lifted clear of the table *and* the gripper
    did not close fully.

    Attributes:
        success: The paper's success criterion.
        finger_width: Opening between the pads after closing and lifting, metres.
        lifted_height: Rise of the lifted object's origin, metres (0 if none).
        object_name: Instance that left the table with the gripper, if any.
        fully_closed: The fingers closed on nothing (width below the closed threshold).
        object_class: Class of the lifted instance, where the robot can tell (simulation);
            a real gripper only knows that it holds something.
        lifted: Every instance that rose with the gripper (a double lift names two), from
            the simulator's ground truth; None where the robot cannot tell (hardware).

    """

    success: bool
    finger_width: float
    lifted_height: float
    object_name: str | None
    fully_closed: bool
    object_class: str | None = None
    lifted: tuple[str, ...] | None = None


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in OpenCV convention (pixels).

    Attributes:
        width: Image width in pixels.
        height: Image height in pixels.
        fx: Focal length along u, pixels.
        fy: Focal length along v, pixels.
        cx: Principal point u, pixels.
        cy: Principal point v, pixels.

    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def matrix(self) -> NDArray[np.float64]:
        """The 3x3 camera matrix K."""
        return np.array(
            [[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]], dtype=np.float64
        )


@dataclass(frozen=True)
class Frame:
    """One image from a camera.

    Attributes:
        rgb: uint8 array (H, W, 3), row 0 at the top of the image.
        timestamp: Capture time in seconds (simulation time for the simulated camera).
        index: Monotonic frame counter of the camera.
        instance_ids: Optional int32 array (H, W) of ground-truth instance indices, -1 for
            background; only the simulated camera provides it (free labels).
        instance_names: Names of the instances indexed by ``instance_ids``.
        depth: Optional float32 array (H, W) aligned to ``rgb``: distance along the
            optical axis in metres (the camera frame's z, not the ray length); 0 or NaN
            where the camera has no depth (holes). None for a colour-only camera.
        arm: The arm's state when the frame was taken, stamped by the loop (cameras do not
            know the robot), so that perception can mask the robot out; None if unknown.

    """

    rgb: NDArray[np.uint8]
    timestamp: float
    index: int
    instance_ids: NDArray[np.int32] | None = None
    instance_names: tuple[str, ...] = field(default_factory=tuple)
    depth: NDArray[np.float32] | None = field(default=None, compare=False, repr=False)
    arm: RobotState | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Instance:
    """One object instance found in an image by the segmenter (or from ground truth).

    Attributes:
        class_name: Predicted class.
        score: Detection confidence in [0, 1] (1 for ground truth).
        mask: Boolean mask, at the input image's resolution unless ``scale`` says otherwise.
        box: ``(x0, y0, x1, y1)`` in input-image pixels.
        scale: Input-image pixels per mask pixel along (u, v); ``(1, 1)`` for a mask at
            the input resolution (see :func:`~decograsp.perception.pose.pca_pose`).
    """

    class_name: str
    score: float
    mask: NDArray[np.bool_]
    box: tuple[float, float, float, float]
    scale: tuple[float, float] = (1.0, 1.0)


@dataclass(frozen=True)
class Detection:
    """One object found in a frame, turned into physical quantities (perception's output).

    Attributes:
        class_name: Class of the instance.
        score: Segmenter confidence in [0, 1] (1 for ground truth).
        pose: Table-frame pose from the mask's PCA and the camera calibration.
        mask_ratio: The paper's r = m / M, visible over full top-view mask area (about 1
            when unoccluded).
        ambiguous: Orientation undefined (round or square top view); ``pose.theta`` is
            the fallback angle.
        n_pixels: Mask area m in pixels.
        on_border: The mask touches the image border (pose may be cut off).
        mask: The instance mask the pose came from, if kept (ground-truth scoring).
        mask_scale: Image pixels per mask pixel along (u, v).
    """

    class_name: str
    score: float
    pose: ObjectPose
    mask_ratio: float
    ambiguous: bool
    n_pixels: int
    on_border: bool
    mask: NDArray[np.bool_] | None = field(default=None, compare=False, repr=False)
    mask_scale: tuple[float, float] = (1.0, 1.0)


@dataclass
class StepTimes:
    """Compute time of every control step, by stage, in seconds (one entry per step).

    ``frame`` is the camera read (a render in simulation), ``perception`` the detector and
    tracker, ``policy`` the observation and the policy's forward pass. The loop latency
    of the targets (docs/experiments.md) is perception + policy; the time a simulated
    world lets pass per step (a ``SimulatedClock`` without a fixed latency,
    :mod:`decograsp.loop.clock`) is all three. ``age`` is, per step, how old the
    detection its action rests on is when the action is sent (capture to command);
    ``passes`` every detection pass that ran at its own rate (one entry per pass).
    """

    frame: list[float] = field(default_factory=list)
    perception: list[float] = field(default_factory=list)
    policy: list[float] = field(default_factory=list)
    age: list[float] = field(default_factory=list)
    passes: list[float] = field(default_factory=list)

    def add(self, frame: float, perception: float, policy: float, age: float) -> None:
        """Record one step."""
        self.frame.append(frame)
        self.perception.append(perception)
        self.policy.append(policy)
        self.age.append(age)

    def extend(self, other: StepTimes) -> None:
        """Append another record's steps."""
        self.frame += other.frame
        self.perception += other.perception
        self.policy += other.policy
        self.age += other.age
        self.passes += other.passes

    @property
    def loop(self) -> list[float]:
        """Perception + policy per step."""
        return [a + b for a, b in zip(self.perception, self.policy, strict=True)]

    def stages(self) -> dict[str, list[float]]:
        """Every stage's entries by name, ``loop`` included."""
        return {
            "frame": self.frame,
            "perception": self.perception,
            "policy": self.policy,
            "loop": self.loop,
            "age": self.age,
            "pass": self.passes,
        }


class Outcome(StrEnum):
    """How a grasp attempt ended, as the loop saw it: what a real cell knows too.

    Whether the held object was the target is the simulator's ground truth, scored apart
    (:class:`Fate`, :mod:`decograsp.experiments.scoring`).
    """

    GRASPED = "grasped"
    MISSED = "missed"
    LOST = "lost"
    STEP_LIMIT = "step limit"
    NOTHING = "nothing to grasp"

    @property
    def meaning(self) -> str:
        """The report's legend for this outcome."""
        return _OUTCOME_MEANINGS[self]

    @property
    def closed(self) -> bool:
        """The gripper closed in this attempt (a grasp was tried)."""
        return self in (Outcome.GRASPED, Outcome.MISSED)


_OUTCOME_MEANINGS = {
    Outcome.GRASPED: "the gripper held something (the target or a neighbour: grasp success "
    "tells them apart)",
    Outcome.MISSED: "it closed on nothing (or, in semantic grasping, held the wrong class)",
    Outcome.LOST: "the target left perception for too many frames",
    Outcome.STEP_LIMIT: "no grasp within the step budget",
    Outcome.NOTHING: "no target found although objects were left",
}


class Fate(StrEnum):
    """Where one object of a trial ended, from the simulator's ground truth."""

    GRASPED = "grasped"
    LIFTED_WITH_OTHER = "lifted_with_other"
    FELL_OFF = "fell_off"
    OUT_OF_VIEW = "out_of_view"
    LEFT = "left"

    @property
    def meaning(self) -> str:
        """The report's legend for this fate."""
        return _FATE_MEANINGS[self]

    @property
    def removed(self) -> bool:
        """The object reached the drop zone."""
        return self in (Fate.GRASPED, Fate.LIFTED_WITH_OTHER)

    @property
    def on_table(self) -> bool:
        """The object is still on the table (in view or not)."""
        return self in (Fate.OUT_OF_VIEW, Fate.LEFT)


_FATE_MEANINGS = {
    Fate.GRASPED: "reached the drop zone, lifted by an attempt that targeted it",
    Fate.LIFTED_WITH_OTHER: "reached the drop zone, lifted while another object was the target",
    Fate.FELL_OFF: "off the table (on the floor)",
    Fate.OUT_OF_VIEW: "on the table, its centre outside the camera's image",
    Fate.LEFT: "on the table, in view",
}


@dataclass(frozen=True, kw_only=True)
class Attempt:
    """The outcome of one grasp attempt.

    What the loop knows (``outcome``, ``success``) is what a real cell knows: the gripper
    held something. What was held, and whether it was the target, is the simulator's
    ground truth (``target_instance``, ``lifted``, ``removed``); the experiments score
    grasps with it (:mod:`decograsp.experiments.scoring`). Those fields are None on a
    real cell.

    Attributes:
        target_class: Class of the chosen target; if nothing was found, the class asked
            for (semantic grasping) or "".
        outcome: How the attempt ended (:class:`Outcome`).
        success: The loop's view: something was held (of the class asked for, in semantic
            grasping) and placed outside.
        steps: Control steps taken.
        compute_ms: Median compute time per step (perception + policy), milliseconds.
        held: Name of what the gripper held, when the robot can tell (simulation).
        target_instance: The ground-truth instance the chosen detection was (most of its
            mask on it, at the last choice); None for a phantom or on a real cell.
        lifted: Every instance the grasp lifted (a double lift names two).
        removed: The instances that reached the drop zone and were taken away.
        grasp: Where the jaws closed, ``(x, y, yaw, z)`` of the TCP (table frame, metres
            and radians, rounded to 0.1 mm / 0.001 rad); None without a grasp.
        variant: The grasp variant the planner took (:data:`decograsp.loop.landing.VARIANTS`);
            None for the paper's rule or without a grasp.
    """

    target_class: str
    outcome: Outcome
    success: bool
    steps: int
    compute_ms: float
    held: str | None = None
    target_instance: str | None = None
    lifted: tuple[str, ...] | None = None
    removed: tuple[str, ...] | None = None
    grasp: tuple[float, float, float, float] | None = None
    variant: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "outcome", Outcome(self.outcome))  # a run file's string

    def as_dict(self) -> dict[str, object]:
        """JSON-ready fields."""
        return asdict(self)
