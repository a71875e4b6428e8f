"""Which pixels of a calibrated camera's image show the arm: a robot-only kinematic twin.

A colour segmenter fires on the gripper and forearm when they hang over a bare table. A
robot knows where its own links are: pose a model of the UR5 and RG2 at the measured joint
angles and finger opening, render it from the camera's calibrated pose and intrinsics, and
every pixel it covers is the robot.
Real cells filter their own body out of point clouds this way (MoveIt's robot self-filter).

The twin is the simulated cell's arm (:func:`~decograsp.sim.ur5.add_ur5`,
:func:`~decograsp.sim.gripper.add_rg2`) and nothing else: no table, no objects, so it needs
no knowledge of the scene and serves the simulated and the real cell alike. Its base sits
where the cell puts it (``base_pos``, ``base_yaw`` in the table frame; the simulated cell's
by default). Links are capsules and boxes, a little fuller than the real UR5's, which errs
on the side of calling a pixel the robot.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import NDArray

from decograsp.cameras.model import PinholeCamera
from decograsp.errors import ConfigError
from decograsp.sim.gripper import GripperHandles, add_rg2
from decograsp.sim.scene import ROBOT_BASE_POS, ROBOT_BASE_YAW
from decograsp.sim.ur5 import JOINT_NAMES, add_ur5

_OPENCV_TO_MUJOCO = np.diag([1.0, -1.0, -1.0])  # camera axes: OpenCV looks along +z, MuJoCo -z


def _quat(R: NDArray[np.float64]) -> list[float]:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).ravel())
    return q.tolist()


class ArmSilhouette:
    """Renders the arm's silhouette as ``camera`` sees it (see the module docstring).

    Args:
        camera: The colour camera's intrinsics and pose in the table frame.
        base_pos: The arm's base (DH frame 0) in the table frame, metres.
        base_yaw: The base frame's rotation about the table's z axis, radians.
    """

    def __init__(
        self,
        camera: PinholeCamera,
        base_pos: tuple[float, float, float] = ROBOT_BASE_POS,
        base_yaw: float = ROBOT_BASE_YAW,
    ) -> None:
        k = camera.intrinsics
        self.shape = (k.height, k.width)
        spec = mujoco.MjSpec()
        spec.visual.global_.offwidth = max(640, k.width)
        spec.visual.global_.offheight = max(480, k.height)
        add_rg2(spec, add_ur5(spec, base_pos, base_yaw))
        T = np.asarray(camera.T_table_camera, dtype=np.float64)
        cam = spec.worldbody.add_camera(name="calibrated", pos=T[:3, 3].tolist())
        cam.quat = _quat(T[:3, :3] @ _OPENCV_TO_MUJOCO)
        # Pixel-exact intrinsics: a sensor one length unit per pixel, so focal length and
        # principal point are in pixels; MuJoCo's principal offset is the image centre's
        # from the principal point (sign checked in tests/sim/test_silhouette.py).
        cam.resolution = [k.width, k.height]
        cam.sensor_size = [float(k.width), float(k.height)]
        cam.focal_length = [k.fx, k.fy]
        cam.principal_length = [(k.width - 1) / 2 - k.cx, (k.height - 1) / 2 - k.cy]
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._arm = np.array([m.jnt_qposadr[m.joint(n).id] for n in JOINT_NAMES])
        self._fingers = np.array([m.jnt_qposadr[m.joint(n).id] for n in GripperHandles().joints])
        self._camera = m.camera("calibrated").id
        self._renderer: mujoco.Renderer | None = None

    def mask(self, joints: NDArray[np.floating], gripper_width: float) -> NDArray[np.bool_]:
        """(H, W) True where the arm or gripper is, at ``joints`` and ``gripper_width``.

        Raises:
            ConfigError: not six finite joint angles, or a non-finite width.
        """
        q = np.asarray(joints, dtype=np.float64)
        if q.shape != (6,) or not np.all(np.isfinite(q)) or not math.isfinite(gripper_width):
            raise ConfigError(f"arm state must be 6 finite joint angles and a width, got {q!r}")
        self.data.qpos[self._arm] = q
        self.data.qpos[self._fingers] = max(0.0, gripper_width) / 2
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, *self.shape)
            self._renderer.enable_segmentation_rendering()
        self._renderer.update_scene(self.data, self._camera)
        seg = self._renderer.render()
        return (seg[..., 0] >= 0) & (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM))

    def close(self) -> None:
        """Free the renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
