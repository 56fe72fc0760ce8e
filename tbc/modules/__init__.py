"""tbc.modules: networks and normalisers for DDPG + HER (+ behaviour cloning) and the PPO baseline.

Example:
    >>> from tbc.modules import RunningNormalizer, make_ddpg_actor_critic
    >>> ac = make_ddpg_actor_critic(obs_dim=10, goal_dim=3, action_dim=4, hidden=(32, 32))
    >>> ac.actor.in_keys
    ['observation', 'desired_goal']
"""

from __future__ import annotations

from tbc.modules.actor_critic import (
    DDPGActorCritic,
    GaussianEpsilonRandomModule,
    GoalConditionedActorNet,
    GoalConditionedCriticNet,
    make_ddpg_actor_critic,
)
from tbc.modules.normalizer import RunningNormalizer
from tbc.modules.ppo_actor_critic import (
    GoalConditionedGaussianNet,
    GoalConditionedValueNet,
    PPOActorCritic,
    make_ppo_actor_critic,
)

__all__ = [
    "RunningNormalizer",
    "GoalConditionedActorNet",
    "GoalConditionedCriticNet",
    "GaussianEpsilonRandomModule",
    "DDPGActorCritic",
    "make_ddpg_actor_critic",
    "GoalConditionedGaussianNet",
    "GoalConditionedValueNet",
    "PPOActorCritic",
    "make_ppo_actor_critic",
]
