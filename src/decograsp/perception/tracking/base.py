"""The Tracker protocol: what the loop asks of whatever follows its target, and the factory.

Two trackers implement it: the paper's loop's (:class:`~decograsp.perception.tracking.
gated.TargetTracker`: a detection pass on every frame, gated to the target) and the
camera-rate loop's (:class:`~decograsp.perception.tracking.fused.FollowedTarget`:
detection passes at their own rate, a template found in every frame between them, both
fused by the Kalman filter of :mod:`~decograsp.perception.tracking.kalman`). Both take a
velocity from that one filter. :func:`make_tracker` builds the one a
:class:`TrackerKind` names.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import StrEnum
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from decograsp.cameras.model import PinholeCamera
from decograsp.perception.tracking.views import View
from decograsp.types import Detection, Frame, ObjectPose


class TrackerKind(StrEnum):
    """How the loop follows its target between control steps (``--tracker``)."""

    detections = "detections"  # a detection pass on every frame, as the paper's loop
    template = "template"  # passes at their own rate; a template and a motion filter between


@runtime_checkable
class Tracker(Protocol):
    """One chosen object, followed across frames.

    Attributes:
        class_name: The target's class; only detections of it match.
        view: What the last frame showed of it.
        missed: Frames in a row without it.
        lost_frames: Missed frames in a row before it is lost.
        last_time: Capture time of the last detection taken in, seconds: how old the
            detection an action rests on is.
    """

    class_name: str
    view: View
    missed: int
    lost_frames: int
    last_time: float

    @property
    def velocity(self) -> tuple[float, float]:
        """The planar velocity, m/s (zero while the motion is not significant)."""
        ...

    @property
    def measured(self) -> bool:
        """A velocity is known (measured, or handed on): worth handing on after a loss."""
        ...

    @property
    def lost(self) -> bool:
        """The target has been missed ``lost_frames`` times in a row."""
        ...

    @property
    def occluded(self) -> bool:
        """The last view showed the target hidden or cut, not missing."""
        ...

    def predict(self, timestamp: float) -> ObjectPose:
        """Where the target is expected at ``timestamp``."""
        ...

    def update(
        self,
        detections: Sequence[Detection],
        timestamp: float,
        gripper: ObjectPose | None = None,
        rgb: NDArray[np.uint8] | None = None,
    ) -> ObjectPose | None:
        """Take a detection pass on the frame at ``timestamp`` (``rgb``: that frame).

        Returns the target's pose then (seen, or predicted); None once it is lost.
        """
        ...

    def track(
        self,
        rgb: NDArray[np.uint8],
        timestamp: float,
        gripper: ObjectPose | None,
        hidden: NDArray[np.bool_] | None = None,
    ) -> bool:
        """Follow the target in a frame no detection pass ran on; whether it was found."""
        ...


def make_tracker(
    kind: TrackerKind,
    first: Detection,
    frame: Frame,
    camera: PinholeCamera,
    lost_frames: int = 5,
    velocity: tuple[float, float] | None = None,
) -> Tracker:
    """The tracker ``kind`` names, following ``first`` (seen in ``frame``).

    ``velocity``: the target's, where it is known already (the same object chosen again
    after it was lost).
    """
    from decograsp.perception.tracking.fused import FollowedTarget
    from decograsp.perception.tracking.gated import TargetTracker

    if kind == TrackerKind.template:
        return FollowedTarget(first, frame.rgb, frame.timestamp, camera, lost_frames, velocity)
    return TargetTracker(first, frame.timestamp, lost_frames, velocity)
