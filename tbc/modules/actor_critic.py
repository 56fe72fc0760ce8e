"""Goal-conditioned actor and critic networks for DDPG + HER (+ behaviour cloning).

The observation and the desired goal enter the networks as *separate* inputs and are normalised and
concatenated inside the module. HER replaces the goal of a sampled transition after the replay
buffer's transforms have run, so a ``CatTensors`` transform on the buffer would feed stale goals to
every relabelled row; concatenating here is always consistent with the relabelled goal.

:func:`make_ddpg_actor_critic` builds the pair as TorchRL modules (:class:`torchrl.modules.Actor`
and :class:`torchrl.modules.ValueOperator`) that share one observation normaliser and one goal
normaliser, plus an exploration policy (:class:`GaussianEpsilonRandomModule` after the actor).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from tensordict.utils import NestedKey
from torch import nn
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import Actor, ValueOperator

from tbc.modules.normalizer import RunningNormalizer

__all__ = [
    "GoalConditionedActorNet",
    "GoalConditionedCriticNet",
    "GaussianEpsilonRandomModule",
    "DDPGActorCritic",
    "make_ddpg_actor_critic",
]


def _check_dim(name: str, value: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be a positive int, got {value!r}")


def _mlp(
    in_dim: int, out_dim: int, hidden: Sequence[int], activation: type[nn.Module], layer_norm: bool = False
) -> nn.Sequential:
    if isinstance(hidden, (int, str)) or not all(
        isinstance(h, int) and not isinstance(h, bool) and h > 0 for h in hidden
    ):
        raise ValueError(f"hidden must be a sequence of positive ints, got {hidden!r}")
    layers: list[nn.Module] = []
    last = in_dim
    if not isinstance(layer_norm, bool):
        raise TypeError(f"layer_norm must be a bool, got {layer_norm!r}")
    for width in hidden:
        layers.append(nn.Linear(last, width))
        if layer_norm:
            layers.append(nn.LayerNorm(width))
        layers.append(activation())
        last = width
    layers.append(nn.Linear(last, out_dim))
    return nn.Sequential(*layers)


class GoalConditionedActorNet(nn.Module):
    """Deterministic policy ``a = tanh(MLP([norm_o(obs), norm_g(goal)]))`` in ``[-1, 1]``.

    Args:
        obs_normalizer: Normaliser of the observation (shared with the critic).
        goal_normalizer: Normaliser of the desired goal (shared with the critic).
        action_dim: Size of the action.
        hidden: Widths of the hidden layers. Defaults to ``(256, 256, 256)``.
        activation: Hidden activation class. Defaults to :class:`torch.nn.ReLU`.

    Example:
        >>> import torch
        >>> from tbc.modules import RunningNormalizer
        >>> from tbc.modules.actor_critic import GoalConditionedActorNet
        >>> net = GoalConditionedActorNet(RunningNormalizer(5), RunningNormalizer(3), 4, hidden=(16,))
        >>> a = net(torch.randn(7, 5), torch.randn(7, 3))
        >>> a.shape, bool(a.abs().max() <= 1)
        (torch.Size([7, 4]), True)
    """

    def __init__(
        self,
        obs_normalizer: RunningNormalizer,
        goal_normalizer: RunningNormalizer,
        action_dim: int,
        hidden: Sequence[int] = (256, 256, 256),
        activation: type[nn.Module] = nn.ReLU,
    ) -> None:
        super().__init__()
        _check_dim("action_dim", action_dim)
        self.obs_normalizer = obs_normalizer
        self.goal_normalizer = goal_normalizer
        in_dim = obs_normalizer.num_features + goal_normalizer.num_features
        self.mlp = _mlp(in_dim, action_dim, hidden, activation)

    def forward(self, observation: torch.Tensor, desired_goal: torch.Tensor) -> torch.Tensor:
        x = torch.cat([self.obs_normalizer(observation), self.goal_normalizer(desired_goal)], dim=-1)
        return torch.tanh(self.mlp(x))


class GoalConditionedCriticNet(nn.Module):
    """Action-value ``Q(s, g, a) = MLP([norm_o(obs), norm_g(goal), a])`` (one output).

    The action is not normalised (it is already in ``[-1, 1]``).

    Args:
        obs_normalizer: Normaliser of the observation (shared with the actor).
        goal_normalizer: Normaliser of the desired goal (shared with the actor).
        action_dim: Size of the action.
        hidden: Widths of the hidden layers. Defaults to ``(256, 256, 256)``.
        activation: Hidden activation class. Defaults to :class:`torch.nn.ReLU`.
        layer_norm: Put a :class:`torch.nn.LayerNorm` between each hidden layer and its activation
            (as the critics of RLPD and CrossQ do). Defaults to ``False`` (HER baselines).
        num_heads: Independent Q networks on the same inputs, their values side by side in the output's
            last dimension (2: TD3's twin critics, see :class:`~tbc.objectives.DDPGBCLoss`). Defaults to 1.

    Example:
        >>> import torch
        >>> from tbc.modules import RunningNormalizer
        >>> from tbc.modules.actor_critic import GoalConditionedCriticNet
        >>> net = GoalConditionedCriticNet(RunningNormalizer(5), RunningNormalizer(3), 4, hidden=(16,))
        >>> net(torch.randn(7, 5), torch.randn(7, 3), torch.rand(7, 4)).shape
        torch.Size([7, 1])
        >>> ln = GoalConditionedCriticNet(RunningNormalizer(5), RunningNormalizer(3), 4, hidden=(16,), layer_norm=True)
        >>> type(ln.mlp[1]).__name__
        'LayerNorm'
        >>> twin = GoalConditionedCriticNet(RunningNormalizer(5), RunningNormalizer(3), 4, hidden=(16,), num_heads=2)
        >>> twin(torch.randn(7, 5), torch.randn(7, 3), torch.rand(7, 4)).shape
        torch.Size([7, 2])
    """

    def __init__(
        self,
        obs_normalizer: RunningNormalizer,
        goal_normalizer: RunningNormalizer,
        action_dim: int,
        hidden: Sequence[int] = (256, 256, 256),
        activation: type[nn.Module] = nn.ReLU,
        layer_norm: bool = False,
        num_heads: int = 1,
    ) -> None:
        super().__init__()
        _check_dim("action_dim", action_dim)
        _check_dim("num_heads", num_heads)
        self.obs_normalizer = obs_normalizer
        self.goal_normalizer = goal_normalizer
        in_dim = obs_normalizer.num_features + goal_normalizer.num_features + action_dim
        self.mlp = _mlp(in_dim, 1, hidden, activation, layer_norm)
        # heads beyond the first (kept apart so that one-head checkpoints keep their parameter names)
        self.extra_heads = nn.ModuleList(_mlp(in_dim, 1, hidden, activation, layer_norm) for _ in range(num_heads - 1))

    def forward(
        self, observation: torch.Tensor, desired_goal: torch.Tensor, action: torch.Tensor
    ) -> torch.Tensor:
        x = torch.cat(
            [self.obs_normalizer(observation), self.goal_normalizer(desired_goal), action], dim=-1
        )
        if not len(self.extra_heads):
            return self.mlp(x)
        return torch.cat([self.mlp(x), *(head(x) for head in self.extra_heads)], dim=-1)


class GaussianEpsilonRandomModule(TensorDictModuleBase):
    """HER-style exploration: Gaussian noise, then with probability ``random_eps`` a uniform action.

    ``a <- clip(a + sigma * N(0, 1), low, high)``; then each row is replaced, with probability
    ``random_eps``, by an action drawn uniformly from ``[low, high]``. Like TorchRL's exploration
    modules it acts only when the exploration type is ``RANDOM`` (or unset); under
    ``set_exploration_type(ExplorationType.DETERMINISTIC)`` (evaluation, TorchRL losses) it passes
    the action through.

    With ``repeat > 1`` a random action is held for ``repeat`` steps of its env (temporally extended
    ε-greedy, as in Dabney et al.'s εz-greedy with a fixed duration): ``random_eps`` is then the
    probability that a step *starts* a random action, so about ``random_eps * repeat / (1 + random_eps *
    (repeat - 1))`` of the steps are random. A held action ends early where the input's ``step_count`` is
    0 (a new episode); without a ``step_count`` it runs on across calls.

    ``random_eps`` can be changed between batches (an exploration schedule); it is kept in a buffer, so
    :func:`tbc.collectors.sync_policy_weights` carries a new value to collector worker processes with
    the weights.

    Args:
        sigma: Standard deviation of the Gaussian noise. Defaults to 0.2.
        random_eps: Probability of a uniform random action. Defaults to 0.3.
        low: Lower action bound. Defaults to -1.
        high: Upper action bound. Defaults to 1.
        action_key: Key of the action. Defaults to ``"action"``.
        repeat: Steps each random action is held. Defaults to 1 (a fresh draw per step).

    Raises:
        ValueError: If ``sigma < 0``, ``random_eps`` is not in ``[0, 1]``, ``low >= high`` or ``repeat``
            is not an int >= 1.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.envs.utils import ExplorationType, set_exploration_type
        >>> from tbc.modules.actor_critic import GaussianEpsilonRandomModule
        >>> explore = GaussianEpsilonRandomModule(sigma=0.2, random_eps=0.3)
        >>> td = TensorDict({"action": torch.zeros(1000, 2)}, [1000])
        >>> out = explore(td.clone())["action"]
        >>> bool(out.abs().max() <= 1) and bool(out.std() > 0.2)
        True
        >>> with set_exploration_type(ExplorationType.DETERMINISTIC):
        ...     bool((explore(td.clone())["action"] == 0).all())
        True
    """

    def __init__(
        self,
        sigma: float = 0.2,
        random_eps: float = 0.3,
        low: float = -1.0,
        high: float = 1.0,
        *,
        action_key: NestedKey = "action",
        repeat: int = 1,
    ) -> None:
        if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
            raise ValueError(f"repeat must be an int >= 1, got {repeat!r}")
        if not float(sigma) >= 0:
            raise ValueError(f"sigma must be >= 0, got {sigma!r}")
        if not 0.0 <= float(random_eps) <= 1.0:
            raise ValueError(f"random_eps must be in [0, 1], got {random_eps!r}")
        if not float(low) < float(high):
            raise ValueError(f"low must be < high, got low={low!r}, high={high!r}")
        super().__init__()
        self.action_key = action_key
        self.in_keys = [action_key]
        self.out_keys = [action_key]
        self.sigma = float(sigma)
        self.register_buffer("_random_eps", torch.tensor(float(random_eps)))
        self.low = float(low)
        self.high = float(high)
        self.repeat = repeat
        self._held: torch.Tensor | None = None  # per row: the random action being held, steps it has left
        self._left: torch.Tensor | None = None

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        expl = exploration_type()
        if expl is not ExplorationType.RANDOM and expl is not None:
            return tensordict
        action = tensordict.get(self.action_key)
        noisy = (action + self.sigma * torch.randn_like(action)).clamp(self.low, self.high)
        uniform = torch.empty_like(action).uniform_(self.low, self.high)
        pick = torch.rand(action.shape[:-1] + (1,), device=action.device) < self._random_eps.to(action.device)
        if self.repeat > 1:
            pick = self._hold(tensordict, action, uniform, pick)
            uniform = self._held
        tensordict.set(self.action_key, torch.where(pick, uniform, noisy))
        return tensordict

    def _hold(self, tensordict: TensorDictBase, action: torch.Tensor, uniform: torch.Tensor,
              pick: torch.Tensor) -> torch.Tensor:
        """Update the held random actions; return the rows (``[..., 1]``) that act randomly this step."""
        if self._left is None or self._left.shape != pick.shape or self._left.device != action.device:
            self._left = torch.zeros(pick.shape, dtype=torch.long, device=action.device)
            self._held = torch.zeros_like(action)
        step = tensordict.get("step_count", None)
        if step is not None:  # a new episode ends whatever its env was holding
            self._left = torch.where(step.reshape(pick.shape) == 0, 0, self._left)
        holding = self._left > 0
        start = pick & ~holding
        self._held = torch.where(start, uniform, self._held)
        self._left = torch.where(start, self.repeat - 1, torch.where(holding, self._left - 1, self._left))
        return start | holding

    @property
    def random_eps(self) -> float:
        """Probability of a uniform random action."""
        return float(self._random_eps)

    @random_eps.setter
    def random_eps(self, value: float) -> None:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= float(value) <= 1.0:
            raise ValueError(f"random_eps must be in [0, 1], got {value!r}")
        self._random_eps.fill_(float(value))

    def extra_repr(self) -> str:
        return (f"sigma={self.sigma}, random_eps={self.random_eps}, low={self.low}, high={self.high}, "
                f"repeat={self.repeat}")


@dataclass
class DDPGActorCritic:
    """What :func:`make_ddpg_actor_critic` returns.

    Attributes:
        actor: :class:`torchrl.modules.Actor` reading ``(obs_key, goal_key)``, writing ``action_key``.
        critic: :class:`torchrl.modules.ValueOperator` reading ``(obs_key, goal_key, action_key)``,
            writing ``"state_action_value"``.
        exploration_policy: ``TensorDictSequential(actor, GaussianEpsilonRandomModule)`` for
            collection (pass-through under a deterministic exploration type).
        obs_normalizer: The observation normaliser shared by actor and critic.
        goal_normalizer: The goal normaliser shared by actor and critic.
        obs_key: Observation key.
        goal_key: Desired-goal key.
    """

    actor: Actor
    critic: ValueOperator
    exploration_policy: TensorDictSequential
    obs_normalizer: RunningNormalizer
    goal_normalizer: RunningNormalizer
    obs_key: NestedKey = "observation"
    goal_key: NestedKey = "desired_goal"

    @torch.no_grad()
    def update_normalizers(self, tensordict: TensorDictBase) -> None:
        """Update both normalisers from ``tensordict[obs_key]`` and ``tensordict[goal_key]``.

        Call it on collected data (or, as HER baselines do, on HER-relabelled samples of it, so the
        goal statistics cover the relabelled goals too).

        Example:
            >>> import torch
            >>> from tensordict import TensorDict
            >>> from tbc.modules import make_ddpg_actor_critic
            >>> ac = make_ddpg_actor_critic(3, 2, 1, hidden=(8,))
            >>> ac.update_normalizers(TensorDict(
            ...     {"observation": torch.ones(4, 3), "desired_goal": torch.zeros(4, 2)}, [4]))
            >>> float(ac.obs_normalizer.count)
            4.0
        """
        self.obs_normalizer.update(tensordict.get(self.obs_key))
        self.goal_normalizer.update(tensordict.get(self.goal_key))


def make_ddpg_actor_critic(
    obs_dim: int,
    goal_dim: int,
    action_dim: int,
    hidden: Sequence[int] = (256, 256, 256),
    *,
    activation: type[nn.Module] = nn.ReLU,
    critic_hidden: Sequence[int] | None = None,
    critic_layer_norm: bool = False,
    num_critics: int = 1,
    norm_clip: float | None = 5.0,
    norm_eps: float = 1e-2,
    noise_sigma: float = 0.2,
    random_eps: float = 0.3,
    random_repeat: int = 1,
    obs_key: NestedKey = "observation",
    goal_key: NestedKey = "desired_goal",
    action_key: NestedKey = "action",
) -> DDPGActorCritic:
    """Build a goal-conditioned DDPG actor and critic sharing one obs and one goal normaliser.

    Actions are in ``[-1, 1]`` (tanh); the actor carries a bounded action spec.

    Args:
        obs_dim: Observation size.
        goal_dim: Goal size.
        action_dim: Action size.
        hidden: Hidden widths of the actor (and of the critic unless ``critic_hidden``).
            Defaults to ``(256, 256, 256)``.
        activation: Hidden activation class. Defaults to ReLU.
        critic_hidden: Hidden widths of the critic; ``None`` uses ``hidden``.
        critic_layer_norm: LayerNorm after each hidden layer of the critic (before its activation).
            Defaults to ``False``.
        num_critics: Q heads of the critic (2: TD3's clipped double Q in
            :class:`~tbc.objectives.DDPGBCLoss`). Defaults to 1.
        norm_clip: Clip of the normalised inputs (``None``: no clip). Defaults to 5.
        norm_eps: Lower bound of the normalisers' std. Defaults to 0.01.
        noise_sigma: Gaussian exploration noise. Defaults to 0.2.
        random_eps: Probability of a uniform random action during exploration. Defaults to 0.3.
        random_repeat: Steps each random action is held (:class:`GaussianEpsilonRandomModule`'s
            ``repeat``). Defaults to 1.
        obs_key: Observation key. Defaults to ``"observation"``.
        goal_key: Desired-goal key. Defaults to ``"desired_goal"``.
        action_key: Action key. Defaults to ``"action"``.

    Returns:
        A :class:`DDPGActorCritic`.

    Raises:
        ValueError: If a dimension is not a positive int or ``hidden`` is not a sequence of positive
            ints.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tbc.modules import make_ddpg_actor_critic
        >>> ac = make_ddpg_actor_critic(obs_dim=25, goal_dim=3, action_dim=4)
        >>> td = TensorDict({"observation": torch.randn(8, 25), "desired_goal": torch.randn(8, 3)}, [8])
        >>> td = ac.critic(ac.actor(td))
        >>> td["action"].shape, td["state_action_value"].shape
        (torch.Size([8, 4]), torch.Size([8, 1]))
        >>> ac.actor.module.obs_normalizer is ac.critic.module.obs_normalizer
        True
    """
    from torchrl.data import Bounded

    for name, value in (("obs_dim", obs_dim), ("goal_dim", goal_dim), ("action_dim", action_dim)):
        _check_dim(name, value)
    obs_norm = RunningNormalizer(obs_dim, clip=norm_clip, eps=norm_eps)
    goal_norm = RunningNormalizer(goal_dim, clip=norm_clip, eps=norm_eps)
    actor_net = GoalConditionedActorNet(obs_norm, goal_norm, action_dim, hidden, activation)
    critic_net = GoalConditionedCriticNet(
        obs_norm, goal_norm, action_dim, hidden if critic_hidden is None else critic_hidden, activation,
        layer_norm=critic_layer_norm, num_heads=num_critics,
    )
    spec = Bounded(-torch.ones(action_dim), torch.ones(action_dim), (action_dim,))
    actor = Actor(actor_net, in_keys=[obs_key, goal_key], out_keys=[action_key], spec=spec)
    critic = ValueOperator(critic_net, in_keys=[obs_key, goal_key, action_key], out_keys=["state_action_value"])
    explore = GaussianEpsilonRandomModule(noise_sigma, random_eps, action_key=action_key, repeat=random_repeat)
    return DDPGActorCritic(
        actor=actor,
        critic=critic,
        exploration_policy=TensorDictSequential(actor, explore),
        obs_normalizer=obs_norm,
        goal_normalizer=goal_norm,
        obs_key=obs_key,
        goal_key=goal_key,
    )
