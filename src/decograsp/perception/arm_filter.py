"""The arm is not an object: detections that lie on the robot's own silhouette are dropped.

A detection whose mask falls on the arm's silhouette (:class:`~decograsp.perception.arm_silhouette.
ArmSilhouette`, the robot posed at the joint angles the loop stamped on the frame) for more
than ``MAX_ARM_FRACTION`` of its pixels is the gripper or a link, not something on the
table. Half, because the two cases are far apart: on the dev split's empty tables every
false detection of the shipped model lies 96-100 % on the arm, and a real object the
gripper partly hides shows only its uncovered pixels, so its mask overlaps the silhouette
at its border only. A frame without the arm's state passes unfiltered.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from decograsp.perception.depth import image_pixels
from decograsp.types import Detection, RobotState

MAX_ARM_FRACTION = 0.5  # see the module docstring


class Silhouette(Protocol):
    """Pixels showing the robot, for a joint state and a finger opening."""

    def mask(self, joints: NDArray[np.floating], gripper_width: float) -> NDArray[np.bool_]:
        """(H, W) True where the robot is, at the camera's image size."""
        ...


def arm_fraction(
    mask: NDArray[np.bool_], silhouette: NDArray[np.bool_], scale: tuple[float, float]
) -> float:
    """Share of ``mask``'s pixels (``scale`` coarser than the image) on ``silhouette``."""
    vs, us = image_pixels(mask, scale, silhouette.shape)
    return float(silhouette[vs, us].mean()) if len(vs) else 0.0


@dataclass
class ArmFilter:
    """Drops detections on the arm (see the module docstring).

    Attributes:
        silhouette: Renders the arm as the detector's camera sees it.
        max_fraction: A mask more than this much on the arm is the arm.
    """

    silhouette: Silhouette
    max_fraction: float = MAX_ARM_FRACTION

    def split(
        self, detections: list[Detection], arm: RobotState
    ) -> tuple[list[Detection], list[Detection]]:
        """``(kept, on_arm)``; a detection without a mask is kept."""
        if not detections:
            return [], []
        robot = self.silhouette.mask(arm.joints, arm.gripper_width)
        kept, on_arm = [], []
        for d in detections:
            hit = (
                d.mask is not None and arm_fraction(d.mask, robot, d.mask_scale) > self.max_fraction
            )
            (on_arm if hit else kept).append(d)
        return kept, on_arm

    def __call__(self, detections: list[Detection], arm: RobotState) -> list[Detection]:
        """The detections that are not on the arm, in their order."""
        return self.split(detections, arm)[0]
