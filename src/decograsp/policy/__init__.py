"""The control policy: the grasping environment, observation builder and PPO agent.

Importing this package registers ``decograsp/Grasp-v1`` with gymnasium.
"""

import gymnasium as gym

ENV_ID = "decograsp/Grasp-v1"

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="decograsp.policy.env:GraspEnv", max_episode_steps=None)
