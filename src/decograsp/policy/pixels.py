"""The end-to-end baseline: the same grasping task, but the policy sees pixels.

The paper's central claim is that learning control on poses is far more data-efficient
than learning from images end to end. :class:`PixelGraspEnv` wraps ``Grasp-v0`` so that
the observation is the overhead camera's view (downsampled, RGB, the arm visible) instead
of the 6-d pose state; reward, trigger, termination and episodes are unchanged. The
privileged state is still in ``info["state"]`` so that evaluation can compute the
straight-line optimum for path efficiency; the policy never receives it.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from decograsp.cameras.sim import SimCamera
from decograsp.policy.env import GraspEnv

PIXELS = 64  # side of the square observation image


class PixelGraspEnv(
    gym.Wrapper[NDArray[np.uint8], NDArray[np.float32], NDArray[np.float32], NDArray[np.float32]]
):
    """``Grasp-v0`` observed through the overhead camera (``PIXELS`` x ``PIXELS`` RGB)."""

    def __init__(self, env: GraspEnv | None = None, size: int = PIXELS) -> None:
        super().__init__(env or GraspEnv())
        self.size = size
        self.observation_space = spaces.Box(0, 255, shape=(size, size, 3), dtype=np.uint8)
        self._camera: SimCamera | None = None

    def _image(self) -> NDArray[np.uint8]:
        if self._camera is None:
            base: GraspEnv = self.env.unwrapped  # type: ignore[assignment]
            self._camera = SimCamera(
                base.world, width=self.size, height=self.size, segmentation=False
            )
        return self._camera.read().rgb

    def reset(self, **kwargs: Any) -> tuple[NDArray[np.uint8], dict[str, Any]]:
        """Reset the task; the observation is the first image."""
        state, info = self.env.reset(**kwargs)
        return self._image(), {**info, "state": state}

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.uint8], float, bool, bool, dict[str, Any]]:
        """Step the task; the observation is the image after the step."""
        state, reward, terminated, truncated, info = self.env.step(action)
        return self._image(), reward, terminated, truncated, {**info, "state": state}

    def close(self) -> None:
        """Free the renderer and the task."""
        if self._camera is not None:
            self._camera.close()
            self._camera = None
        super().close()
