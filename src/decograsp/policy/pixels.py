"""The end-to-end baseline: the same grasping task, but the policy sees pixels.

The paper's central claim is that learning control on poses is far more data-efficient
than learning from images end to end. :class:`PixelGraspEnv` wraps ``Grasp-v1`` so that
the observation is the overhead camera's view (downsampled, RGB, the arm visible) instead
of the 6-d pose state; reward, trigger, termination and episodes are unchanged. The
privileged state is still in ``info["state"]`` so that evaluation can compute the
straight-line optimum for path efficiency; the policy never receives it.

With ``frames`` > 1 the observation is the last ``frames`` images stacked along the
colour channels (oldest first; a reset repeats the first image), so that a network can
see which way the arm is moving. :class:`SmallCNN` is a lighter feature extractor than
SB3's NatureCNN, one of the networks the pixel agent's tuning tries.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from decograsp.cameras.sim import SimCamera
from decograsp.policy.env import GraspEnv

PIXELS = 64  # side of the square observation image


class PixelGraspEnv(
    gym.Wrapper[NDArray[np.uint8], NDArray[np.float32], NDArray[np.float32], NDArray[np.float32]]
):
    """``Grasp-v1`` observed through the overhead camera (``size`` x ``size`` RGB).

    Args:
        env: The task (a fresh ``GraspEnv()`` by default).
        size: Side of the square image, pixels.
        frames: Images stacked along the channels (1: the current one alone).
    """

    def __init__(self, env: GraspEnv | None = None, size: int = PIXELS, frames: int = 1) -> None:
        if size < 36 or frames < 1:
            raise ValueError(f"need size >= 36 (NatureCNN) and frames >= 1, got {size}, {frames}")
        super().__init__(env or GraspEnv())
        self.size, self.frames = size, frames
        self.observation_space = spaces.Box(0, 255, shape=(size, size, 3 * frames), dtype=np.uint8)
        self._camera: SimCamera | None = None
        self._stack: deque[NDArray[np.uint8]] = deque(maxlen=frames)

    def _image(self, first: bool = False) -> NDArray[np.uint8]:
        if self._camera is None:
            base: GraspEnv = self.env.unwrapped  # type: ignore[assignment]
            self._camera = SimCamera(
                base.world, width=self.size, height=self.size, segmentation=False
            )
        rgb = self._camera.read().rgb
        if self.frames == 1:
            return rgb
        self._stack.extend([rgb] * (self.frames if first else 1))
        return np.concatenate(self._stack, axis=-1)

    def reset(self, **kwargs: Any) -> tuple[NDArray[np.uint8], dict[str, Any]]:
        """Reset the task; the observation is the first image (repeated ``frames`` times)."""
        state, info = self.env.reset(**kwargs)
        return self._image(first=True), {**info, "state": state}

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


class SmallCNN(BaseFeaturesExtractor):
    """Two strided convolutions and a 256-d layer: about a tenth of NatureCNN's weights."""

    def __init__(self, observation_space: spaces.Box, features_dim: int = 256) -> None:
        super().__init__(observation_space, features_dim)
        channels = int(observation_space.shape[0])  # SB3 hands images channel-first
        self.cnn = nn.Sequential(
            nn.Conv2d(channels, 16, 8, stride=4),
            nn.ReLU(),
            nn.Conv2d(16, 32, 4, stride=2),
            nn.ReLU(),
            nn.Flatten(),
        )
        with torch.no_grad():
            n = self.cnn(torch.zeros(1, *observation_space.shape)).shape[1]
        self.linear = nn.Sequential(nn.Linear(n, features_dim), nn.ReLU())

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        """Features of a batch of (normalised, channel-first) images."""
        return self.linear(self.cnn(observations))
