"""Goal-conditioned stochastic policy and state-value networks for the PPO baseline.

The networks read ``observation``, ``desired_goal`` and ``achieved_goal`` as separate TensorDict entries,
normalise observation and goal with shared :class:`~tbc.modules.RunningNormalizer` s and append the
object-goal distance (as the 2019 PPO baseline did). The policy is a :class:`torchrl.modules.TanhNormal`
with a state-independent, learned scale, so actions stay in ``[-1, 1]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.modules import ProbabilisticActor, TanhNormal, ValueOperator

from tbc.modules.actor_critic import _check_dim, _mlp
from tbc.modules.normalizer import RunningNormalizer

__all__ = ["GoalConditionedGaussianNet", "GoalConditionedValueNet", "PPOActorCritic", "make_ppo_actor_critic"]

_IN_KEYS = ["observation", "desired_goal", "achieved_goal"]


def _features(obs_norm: RunningNormalizer, goal_norm: RunningNormalizer, observation: torch.Tensor,
              desired_goal: torch.Tensor, achieved_goal: torch.Tensor) -> torch.Tensor:
    dist = (achieved_goal - desired_goal).norm(dim=-1, keepdim=True)
    return torch.cat([obs_norm(observation), goal_norm(desired_goal), dist], dim=-1)


class GoalConditionedGaussianNet(nn.Module):
    """``(loc, scale)`` of a Gaussian over pre-tanh actions, from observation, goal and goal distance.

    Args:
        obs_normalizer: Observation normaliser (shared with the value network).
        goal_normalizer: Goal normaliser (shared with the value network).
        action_dim: Size of the action.
        hidden: Hidden widths. Defaults to ``(256, 256)``.
        init_scale: Initial standard deviation (before the tanh).

    Example:
        >>> import torch
        >>> from tbc.modules import RunningNormalizer
        >>> from tbc.modules.ppo_actor_critic import GoalConditionedGaussianNet
        >>> net = GoalConditionedGaussianNet(RunningNormalizer(5), RunningNormalizer(3), 4, hidden=(16,))
        >>> loc, scale = net(torch.randn(7, 5), torch.randn(7, 3), torch.randn(7, 3))
        >>> loc.shape, scale.shape, bool((scale > 0).all())
        (torch.Size([7, 4]), torch.Size([7, 4]), True)
    """

    def __init__(self, obs_normalizer: RunningNormalizer, goal_normalizer: RunningNormalizer, action_dim: int,
                 hidden: Sequence[int] = (256, 256), init_scale: float = 0.5) -> None:
        super().__init__()
        _check_dim("action_dim", action_dim)
        if not (math.isfinite(init_scale) and init_scale > 0):
            raise ValueError(f"init_scale must be a finite number > 0, got {init_scale!r}")
        self.obs_normalizer, self.goal_normalizer = obs_normalizer, goal_normalizer
        self.mlp = _mlp(obs_normalizer.num_features + goal_normalizer.num_features + 1, action_dim, hidden, nn.Tanh)
        with torch.no_grad():  # small first actions: the policy starts near the mean of its Gaussian
            self.mlp[-1].weight.mul_(0.01)
            self.mlp[-1].bias.zero_()
        self.log_scale = nn.Parameter(torch.full((action_dim,), math.log(init_scale)))

    def forward(self, observation: torch.Tensor, desired_goal: torch.Tensor,
                achieved_goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc = self.mlp(_features(self.obs_normalizer, self.goal_normalizer, observation, desired_goal, achieved_goal))
        return loc, self.log_scale.clamp(-5.0, 1.0).exp().expand_as(loc)


class GoalConditionedValueNet(nn.Module):
    """State value ``V(obs, goal, |achieved - goal|)``.

    Args:
        obs_normalizer: Observation normaliser.
        goal_normalizer: Goal normaliser.
        hidden: Hidden widths. Defaults to ``(256, 256)``.

    Example:
        >>> import torch
        >>> from tbc.modules import RunningNormalizer
        >>> from tbc.modules.ppo_actor_critic import GoalConditionedValueNet
        >>> net = GoalConditionedValueNet(RunningNormalizer(5), RunningNormalizer(3), hidden=(16,))
        >>> net(torch.randn(7, 5), torch.randn(7, 3), torch.randn(7, 3)).shape
        torch.Size([7, 1])
    """

    def __init__(self, obs_normalizer: RunningNormalizer, goal_normalizer: RunningNormalizer,
                 hidden: Sequence[int] = (256, 256)) -> None:
        super().__init__()
        self.obs_normalizer, self.goal_normalizer = obs_normalizer, goal_normalizer
        self.mlp = _mlp(obs_normalizer.num_features + goal_normalizer.num_features + 1, 1, hidden, nn.Tanh)

    def forward(self, observation: torch.Tensor, desired_goal: torch.Tensor, achieved_goal: torch.Tensor) -> torch.Tensor:
        return self.mlp(_features(self.obs_normalizer, self.goal_normalizer, observation, desired_goal, achieved_goal))


@dataclass
class PPOActorCritic:
    """What :func:`make_ppo_actor_critic` returns.

    Attributes:
        actor: :class:`~torchrl.modules.ProbabilisticActor` writing ``action`` and its log-probability.
        value: :class:`~torchrl.modules.ValueOperator` writing ``state_value``.
        obs_normalizer: The shared observation normaliser.
        goal_normalizer: The shared goal normaliser.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tbc.modules import make_ppo_actor_critic
        >>> ac = make_ppo_actor_critic(5, 3, 2, hidden=(8,))
        >>> ac.update_normalizers(TensorDict({"observation": torch.ones(4, 5), "desired_goal": torch.zeros(4, 3)}, [4]))
        >>> int(ac.obs_normalizer.count), ac.actor.module[0].module.obs_normalizer is ac.obs_normalizer
        (4, True)
    """

    actor: ProbabilisticActor
    value: ValueOperator
    obs_normalizer: RunningNormalizer
    goal_normalizer: RunningNormalizer

    def update_normalizers(self, tensordict: TensorDictBase) -> None:
        """Update the running statistics from a batch (observations, desired and achieved goals)."""
        obs = tensordict.get("observation")
        self.obs_normalizer.update(obs.reshape(-1, obs.shape[-1]))
        goal = tensordict.get("desired_goal")
        self.goal_normalizer.update(goal.reshape(-1, goal.shape[-1]))


def make_ppo_actor_critic(obs_dim: int, goal_dim: int, action_dim: int, *, hidden: Sequence[int] = (256, 256),
                          init_scale: float = 0.5, action_spec=None) -> PPOActorCritic:
    """Build the PPO policy (TanhNormal in ``[-1, 1]``) and value networks with shared normalisers.

    Args:
        obs_dim: Size of ``observation``.
        goal_dim: Size of the goals.
        action_dim: Size of ``action``.
        hidden: Hidden widths of both networks.
        init_scale: Initial pre-tanh standard deviation of the policy.
        action_spec: The env's action spec (optional; bounds the samples' spec).

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tbc.modules import make_ppo_actor_critic
        >>> ac = make_ppo_actor_critic(25, 3, 4, hidden=(32,))
        >>> td = TensorDict({"observation": torch.randn(6, 25), "desired_goal": torch.randn(6, 3),
        ...                  "achieved_goal": torch.randn(6, 3)}, [6])
        >>> out = ac.value(ac.actor(td))
        >>> out["action"].shape, out["state_value"].shape, bool(out["action"].abs().max() <= 1)
        (torch.Size([6, 4]), torch.Size([6, 1]), True)
    """
    for name, value in (("obs_dim", obs_dim), ("goal_dim", goal_dim), ("action_dim", action_dim)):
        _check_dim(name, value)
    obs_norm, goal_norm = RunningNormalizer(obs_dim), RunningNormalizer(goal_dim)
    net = GoalConditionedGaussianNet(obs_norm, goal_norm, action_dim, hidden, init_scale)
    module = TensorDictModule(net, in_keys=list(_IN_KEYS), out_keys=["loc", "scale"])
    actor = ProbabilisticActor(module, in_keys=["loc", "scale"], out_keys=["action"], spec=action_spec,
                               distribution_class=TanhNormal, return_log_prob=True,
                               distribution_kwargs={"low": -1.0, "high": 1.0})
    value = ValueOperator(GoalConditionedValueNet(obs_norm, goal_norm, hidden), in_keys=list(_IN_KEYS),
                          out_keys=["state_value"])
    return PPOActorCritic(actor, value, obs_norm, goal_norm)
