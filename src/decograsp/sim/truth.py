"""What perception is scored against: an object's centre, main axis and tilt as it lies.

The pose a mask's PCA recovers is the object seen from above. For an object in its resting
pose (the catalog's convention: origin under the centre of the top-view footprint, local x
along the longest top-view axis) that is the body origin and the yaw of local x. For a
toppled or leaning object neither holds: the origin sits at one end of what is now a lying
object, and local x may point at the camera. So the truth is taken from the object's
bounding box as it lies, one definition for every pose:

- centre: the body point at half the resting height (the box centre above the origin),
  which is where :func:`decograsp.perception.calibration.table_pose` puts a mask's centre;
- main axis: the long axis of the box's top view, the principal axis of the box's second
  moments projected on the table;
- tilt: the angle between the body's up axis and the world's.

For an upright object these give exactly the origin and the yaw of local x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from decograsp.geometry import wrap_half_turn
from decograsp.objects.catalog import get_class
from decograsp.sim.world import SimWorld
from decograsp.types import ObjectPose

TOPPLED_DEG = 45.0  # a tilt beyond this: the object lies on a side it does not rest on


@dataclass(frozen=True)
class TopView:
    """An object's ground truth as the camera above sees it.

    Attributes:
        pose: Centre (the body point at half the resting height) and main axis on the
            table, metres and radians in ``[-pi/2, pi/2)``.
        tilt_deg: Angle between the object's up axis and the world's, degrees.
    """

    pose: ObjectPose
    tilt_deg: float

    @property
    def toppled(self) -> bool:
        """True when the object lies on a side it does not rest on."""
        return self.tilt_deg > TOPPLED_DEG


def top_view(world: SimWorld, name: str) -> TopView:
    """The top-view ground truth of instance ``name`` in ``world`` now."""
    body = world.object_body[name]
    rot = world.data.xmat[body].reshape(3, 3)
    origin = world.data.xpos[body]
    hx, hy, top = get_class(world.class_of(name)).bounds()
    centre = origin + rot @ np.array([0.0, 0.0, top / 2])
    moments = rot @ np.diag([(2 * hx) ** 2, (2 * hy) ** 2, top**2]) @ rot.T
    values, vectors = np.linalg.eigh(moments[:2, :2])
    ax, ay = vectors[:, int(np.argmax(values))]
    tilt = math.degrees(math.acos(float(np.clip(rot[2, 2], -1.0, 1.0))))
    theta = wrap_half_turn(math.atan2(float(ay), float(ax)))
    return TopView(ObjectPose(float(centre[0]), float(centre[1]), theta), tilt)
