"""The paper's policy network as a stable-baselines3 ``ActorCriticPolicy``.

Paper (section IV-A): a first layer maps the 6-d state to a 512-d latent vector; a
second layer splits it into a 512-d action stream and a 512-d value stream; the action
stream gives the 3-d mean and the 3-d standard deviation of a Gaussian, the value stream
a scalar. Here:

- trunk: ``Linear(6, 512) + tanh``, a features extractor shared by actor and critic
  (``share_features_extractor=True``; SB3 removed shared layers from ``net_arch``);
- streams: ``net_arch = dict(pi=[512], vf=[512])`` with tanh (SB3's MLP extractor);
- actor head: ``Linear(512, 6)`` -> mean and log-std, so the std depends on the state
  (SB3's default std is a free parameter vector); log-std is clamped to
  ``LOG_STD_BOUNDS`` so that it can neither collapse nor explode;
- critic head: ``Linear(512, 1)`` (SB3's value net).

The activation is not given in the paper; tanh is SB3's default for PPO.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import torch
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

HIDDEN = 512
LOG_STD_BOUNDS = (-4.0, 0.5)
# Initial std about 0.5 in action units. With 0.3 the paper's trigger (|a| < 0.25 twice)
# fires by chance so often that early policies learn to grasp at once, anywhere (a
# -1 beats a long walk of -d_t steps) and never leave that local optimum.
LOG_STD_INIT = -0.7


class PaperTrunk(BaseFeaturesExtractor):
    """The shared first layer: state (6) -> 512, tanh."""

    def __init__(self, observation_space: gym.spaces.Box, features_dim: int = HIDDEN) -> None:
        super().__init__(observation_space, features_dim)
        self.net = nn.Sequential(
            nn.Linear(int(observation_space.shape[0]), features_dim), nn.Tanh()
        )

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        """Shared latent of the actor and critic streams."""
        return self.net(observations)


class PaperPolicy(ActorCriticPolicy):
    """Actor-critic with a shared trunk and a state-dependent Gaussian std."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("features_extractor_class", PaperTrunk)
        kwargs.setdefault("net_arch", {"pi": [HIDDEN], "vf": [HIDDEN]})
        kwargs.setdefault("activation_fn", nn.Tanh)
        kwargs.setdefault("share_features_extractor", True)
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        if not isinstance(self.action_dist, DiagGaussianDistribution):
            raise TypeError("PaperPolicy needs a continuous (Box) action space")
        dim = int(self.action_space.shape[0])
        head = nn.Linear(self.mlp_extractor.latent_dim_pi, 2 * dim)
        nn.init.orthogonal_(head.weight, gain=0.01)
        nn.init.zeros_(head.bias)
        with torch.no_grad():
            head.bias[dim:] = LOG_STD_INIT
        self.action_net = head
        del self.log_std  # replaced by the state-dependent half of action_net
        self.optimizer = self.optimizer_class(  # rebuilt: the parameters changed
            self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )

    def _get_action_dist_from_latent(self, latent_pi: torch.Tensor) -> DiagGaussianDistribution:
        mean, log_std = self.action_net(latent_pi).chunk(2, dim=-1)
        log_std = log_std.clamp(*LOG_STD_BOUNDS)
        return self.action_dist.proba_distribution(mean, log_std)
