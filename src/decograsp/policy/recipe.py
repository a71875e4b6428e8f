"""The shipped policy's training recipe: ``policy train``'s defaults and its card's command.

Kept apart from :mod:`decograsp.policy.train` (which loads torch and SB3) so that the
command line can show them in ``--help`` at once; :class:`~decograsp.policy.train.
PolicyTrainConfig` defaults to them too.
"""

PRESET = "fast"
TIMESTEPS = 40_960  # 80 PPO rollouts of 512 steps
EVAL_EVERY = 4096
EVAL_EPISODES = 30
KINEMATIC = True  # approach steps through the IK, the grasp physical
REWARD = "centred"
