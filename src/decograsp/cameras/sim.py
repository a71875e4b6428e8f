"""The simulated overhead camera: MuJoCo RGB, segmentation and depth renders of ``SimWorld``.

Rendering uses MuJoCo's offscreen OpenGL context; on a machine without a GPU set
``MUJOCO_GL=egl`` (Mesa's llvmpipe) before mujoco is first imported (the CLI does this).
The renderer is created on the first ``read`` so that constructing a camera has no side
effects and worker processes each make their own GL context.

Depth (off by default, so frames cost what they did) is MuJoCo's depth buffer, which the
installed ``mujoco.Renderer`` linearises to metres along the optical axis (the OpenCV
camera frame's z, planar depth, not the length of the ray): exact and without holes, where
a RealSense has noise and holes (:mod:`decograsp.perception.depth` allows for both).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np
from numpy.typing import NDArray

from decograsp.cameras.base import Camera
from decograsp.cameras.depth_noise import StereoDepthNoise
from decograsp.cameras.model import PinholeCamera
from decograsp.errors import PerceptionError
from decograsp.sim.scene import CAMERA_NAME
from decograsp.sim.world import SimWorld
from decograsp.types import CameraIntrinsics, Frame

# MuJoCo cameras look along their -z with +y up; OpenCV's camera frame is (x, -y, -z).
_MUJOCO_TO_OPENCV = np.diag([1.0, -1.0, -1.0])
_KEPT_STATES = 8  # recent frames whose world state is kept for ground-truth labels


class SimCamera(Camera):
    """RGB (+ free instance labels) from a camera of the simulated cell.

    Args:
        world: The world to render.
        width: Image width in pixels (default: the scene's).
        height: Image height in pixels (default: the scene's).
        camera: Name of the MuJoCo camera.
        segmentation: Also render instance ids (ground-truth masks) with each frame.
            Without it, :meth:`instance_ids` still labels any of the last few frames on
            request, from the world state kept when the frame was taken.
        depth: Also render depth (metres along the optical axis, aligned to the colour
            image) into :attr:`Frame.depth`; a third render per frame.
        depth_noise: Degrade each depth frame as a stereo sensor does (e.g.
            :data:`~decograsp.cameras.depth_noise.D435`); None: exact depth.
        noise_seed: Seed of the depth noise, one draw per frame.

    """

    def __init__(
        self,
        world: SimWorld,
        width: int | None = None,
        height: int | None = None,
        camera: str = CAMERA_NAME,
        segmentation: bool = True,
        depth: bool = False,
        depth_noise: StereoDepthNoise | None = None,
        noise_seed: int | Sequence[int] = 0,
    ) -> None:
        self.world = world
        self.width = width or world.config.width
        self.height = height or world.config.height
        self.camera = camera
        self.cam_id = world.model.camera(camera).id
        self.segmentation = segmentation
        self.depth = depth
        self.depth_noise = depth_noise
        self._noise_rng = np.random.default_rng(noise_seed)
        self._rgb: mujoco.Renderer | None = None
        self._seg: mujoco.Renderer | None = None
        self._depth: mujoco.Renderer | None = None
        self._index = 0
        self._states: dict[int, NDArray[np.float64]] = {}  # frame index -> qpos
        self._scratch: mujoco.MjData | None = None

    @property
    def model(self) -> PinholeCamera:
        """Exact intrinsics (from ``fovy``) and pose of the MuJoCo camera."""
        m, d = self.world.model, self.world.data
        fovy = math.radians(float(m.cam_fovy[self.cam_id]))
        f = 0.5 * self.height / math.tan(fovy / 2)
        intr = CameraIntrinsics(
            self.width, self.height, f, f, (self.width - 1) / 2, (self.height - 1) / 2
        )
        T = np.eye(4)
        T[:3, :3] = d.cam_xmat[self.cam_id].reshape(3, 3) @ _MUJOCO_TO_OPENCV
        T[:3, 3] = d.cam_xpos[self.cam_id]
        return PinholeCamera(intr, T)

    def _renderers(self) -> tuple[mujoco.Renderer, mujoco.Renderer | None]:
        if self._rgb is None:
            self._rgb = mujoco.Renderer(self.world.model, self.height, self.width)
            if self.segmentation:
                self._seg_renderer()
            if self.depth:
                self._depth = mujoco.Renderer(self.world.model, self.height, self.width)
                self._depth.enable_depth_rendering()
        return self._rgb, self._seg

    def _seg_renderer(self) -> mujoco.Renderer:
        if self._seg is None:
            self._seg = mujoco.Renderer(self.world.model, self.height, self.width)
            self._seg.enable_segmentation_rendering()
        return self._seg

    def read(self) -> Frame:
        """Render the current state (image row 0 is the top of the picture)."""
        rgb_r, seg_r = self._renderers()
        d = self.world.data
        rgb_r.update_scene(d, self.camera)
        rgb = rgb_r.render().copy()
        ids = None
        if seg_r is not None:
            seg_r.update_scene(d, self.camera)
            ids = self._instance_ids(seg_r.render())
        depth = None
        if self._depth is not None:
            self._depth.update_scene(d, self.camera)
            depth = self._depth.render().astype(np.float32, copy=True)
            if self.depth_noise is not None:
                depth = self.depth_noise.apply(depth, self._noise_rng)
        self._index += 1
        self._states[self._index] = d.qpos.copy()
        self._states.pop(self._index - _KEPT_STATES, None)
        return Frame(
            rgb=rgb,
            timestamp=self.world.time,
            index=self._index,
            instance_ids=ids,
            instance_names=self.world.object_names,
            depth=depth,
        )

    def instance_ids(self, frame: Frame) -> NDArray[np.int32]:
        """Ground-truth instance ids (H, W) of one of this camera's last few frames.

        Rendered now, from the world state kept when ``frame`` was taken, so the loop's
        frames cost no segmentation render; a frame rendered with ids has them already.

        Raises:
            PerceptionError: ``frame`` is not one of this camera's last frames.
        """
        if frame.instance_ids is not None:
            return frame.instance_ids
        qpos = self._states.get(frame.index)
        if qpos is None:
            raise PerceptionError(f"frame {frame.index} is not one of the camera's last frames")
        m = self.world.model
        if self._scratch is None:
            self._scratch = mujoco.MjData(m)
        self._scratch.qpos[:] = qpos
        mujoco.mj_kinematics(m, self._scratch)
        mujoco.mj_camlight(m, self._scratch)
        seg = self._seg_renderer()
        seg.update_scene(self._scratch, self.camera)
        return self._instance_ids(seg.render())

    def _instance_ids(self, seg: NDArray[np.int32]) -> NDArray[np.int32]:
        """Map MuJoCo's (object id, object type) pixels to instance indices (-1: none)."""
        obj_id, obj_type = seg[..., 0], seg[..., 1]
        is_geom = (obj_type == int(mujoco.mjtObj.mjOBJ_GEOM)) & (obj_id >= 0)
        out = np.full(obj_id.shape, -1, dtype=np.int32)
        out[is_geom] = self.world.geom_instance[obj_id[is_geom]]
        return out

    def close(self) -> None:
        """Free the GL contexts."""
        for r in (self._rgb, self._seg, self._depth):
            if r is not None:
                r.close()
        self._rgb = self._seg = self._depth = None
