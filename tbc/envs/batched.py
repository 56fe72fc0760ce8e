"""`BatchedGoalEnv`: several copies of a tbc goal-env stepped side by side in one process, as one TorchRL env.

In TorchRL's :class:`~torchrl.collectors.Collector` a collected step costs about 1-1.3 ms more than the MuJoCo
step and the policy call together (FetchPush, this machine; ``benchmarks/diagnostics/collection_cost.py``): the env's
``step``, the collector's bookkeeping, the policy's TensorDict plumbing, whatever the env class (one
:class:`BatchedGoalEnv` costs what :func:`tbc.envs.make_env`'s ``GymEnv`` costs). :class:`BatchedGoalEnv` steps
``num_envs`` tbc :class:`~tbc.envs.ManipulationEnv` directly (no gymnasium wrappers) and builds *one* TensorDict
per step for all of them, so that machinery and the policy call are paid once per ``num_envs`` steps: 1.5x
faster collection with 2 FetchPush envs, 1.8x with 4. A :class:`~torchrl.envs.SerialEnv` pays it per sub-env.

It writes the keys :func:`tbc.envs.make_env` writes (``observation``, ``achieved_goal``, ``desired_goal``,
``is_success``, ``step_count``, ``reward``, ``done``, ``terminated``, ``truncated``), with a leading batch
dimension ``[num_envs]``; an episode is truncated after the registered ``max_episode_steps`` (or the one
given), or at once when the simulation turns unstable (the env's own ``truncated``). ``set_seed(s)`` seeds
sub-env ``i`` with ``s * num_envs + i`` (for one env: ``s``, as :func:`~tbc.envs.make_env`'s env), so that
consecutive seeds, as :func:`~tbc.training.train_ddpg` gives its collector cycle after cycle, never hand two
sub-envs the same seed (with ``s + i`` sub-env 1 of one cycle and sub-env 0 of the next would replay the same
start and goal). Partial resets (``"_reset"``) reset only the sub-envs asked for, as TorchRL's collectors need.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

__all__ = ["BatchedGoalEnv"]

_OBS_KEYS = ("observation", "achieved_goal", "desired_goal")


class BatchedGoalEnv(EnvBase):
    """``num_envs`` copies of a registered tbc env, stepped in one process as one batched TorchRL env.

    Args:
        env_id: A registered tbc id (``"tbc/FetchPush-v0"`` ...).
        num_envs: Copies stepped side by side (the env's batch size).
        max_episode_steps: Episode length (``None``: the registered one).
        **kwargs: Passed to each gymnasium env's constructor (``reward_type``, ``distance_threshold`` ...).

    Raises:
        ValueError: For an unknown id (the message lists the valid ones), a ``num_envs`` that is not a
            positive int, a bad ``max_episode_steps``, or a registered env that is not a tbc
            :class:`~tbc.envs.ManipulationEnv`.

    Example:
        >>> from torchrl.envs.utils import check_env_specs
        >>> from tbc.envs.batched import BatchedGoalEnv
        >>> env = BatchedGoalEnv("tbc/FetchPush-v0", num_envs=2)
        >>> check_env_specs(env, seed=0)
        >>> td = env.rollout(50, break_when_any_done=False)
        >>> td.shape, td["next", "truncated"][:, -1].all().item()
        (torch.Size([2, 50]), True)
        >>> env.reward_fn is not None  # the batched HER reward, as make_env's
        True
    """

    def __init__(self, env_id: str, num_envs: int = 2, *, max_episode_steps: int | None = None, **kwargs: Any) -> None:
        import gymnasium as gym

        import tbc.envs  # noqa: F401  (registration, also in spawned workers)
        from tbc.envs.base import ManipulationEnv
        from tbc.envs.factory import GoalReward, _check_id

        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive int, got {num_envs!r}")
        spec = _check_id(env_id, gym)
        steps = spec.max_episode_steps if max_episode_steps is None else max_episode_steps
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise ValueError(f"max_episode_steps must be a positive int, got {steps!r}")
        if kwargs.get("render_mode") is not None:
            raise ValueError("BatchedGoalEnv does not render; use tbc.envs.make_env(..., from_pixels=True)")
        envs = [gym.make(env_id, **kwargs).unwrapped for _ in range(num_envs)]
        if not isinstance(envs[0], ManipulationEnv):
            raise ValueError(f"{env_id} is not a tbc ManipulationEnv ({type(envs[0]).__name__}); use make_env")
        super().__init__(batch_size=torch.Size([num_envs]), device="cpu")
        self.env_id, self.num_envs, self.max_steps = env_id, num_envs, steps
        self._envs = envs
        self._count = np.zeros(num_envs, dtype=np.int64)
        self._success = np.zeros(num_envs, dtype=np.float32)
        self._last: list[dict[str, np.ndarray]] = [{} for _ in range(num_envs)]
        space = envs[0].observation_space
        n = (num_envs,)
        self.observation_spec = Composite(
            {k: Unbounded(n + space[k].shape, dtype=torch.float32) for k in _OBS_KEYS}
            | {"is_success": Unbounded(n, dtype=torch.float32),
               "step_count": Bounded(0, steps, n + (1,), dtype=torch.int64)},
            shape=n)
        low, high = envs[0].action_space.low, envs[0].action_space.high
        self.action_spec = Bounded(torch.as_tensor(low, dtype=torch.float32).expand(n + low.shape),
                                   torch.as_tensor(high, dtype=torch.float32).expand(n + high.shape),
                                   n + low.shape, dtype=torch.float32)
        self.reward_spec = Unbounded(n + (1,), dtype=torch.float32)
        self.done_spec = Composite({k: Categorical(2, n + (1,), dtype=torch.bool)
                                    for k in ("done", "terminated", "truncated")}, shape=n)
        reward_type = kwargs.get("reward_type", "sparse")
        self.reward_fn = None if reward_type == "stepped" else GoalReward(kwargs.get("distance_threshold", 0.05), reward_type)
        self._seed: int | None = None

    @property
    def envs(self) -> list[Any]:
        """The ``num_envs`` gymnasium envs (unwrapped :class:`~tbc.envs.ManipulationEnv`)."""
        return list(self._envs)

    def _obs_td(self, obs: list[dict[str, np.ndarray]], success: np.ndarray) -> dict[str, torch.Tensor]:
        out = {k: torch.from_numpy(np.stack([o[k] for o in obs])) for k in _OBS_KEYS}
        out["is_success"] = torch.from_numpy(success)
        out["step_count"] = torch.from_numpy(self._count.copy()).unsqueeze(-1)
        return out

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        which = range(self.num_envs) if mask is None else np.flatnonzero(mask.reshape(self.num_envs).numpy())
        for i in which:
            seed = None if self._seed is None else self._seed * self.num_envs + int(i)
            obs, info = self._envs[i].reset(seed=seed)
            self._last[i] = obs
            self._count[i] = 0
            self._success[i] = info["is_success"]
        self._seed = None  # a seed applies to the next reset of each sub-env only, as in gymnasium
        fields = self._obs_td(self._last, self._success.copy())
        false = torch.zeros(self.num_envs, 1, dtype=torch.bool)
        fields.update(done=false, terminated=false.clone(), truncated=false.clone())
        return TensorDict(fields, batch_size=self.batch_size)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions = tensordict.get("action").detach().cpu().numpy()
        reward = np.empty((self.num_envs, 1), dtype=np.float32)
        truncated = np.empty((self.num_envs, 1), dtype=bool)
        for i, env in enumerate(self._envs):
            obs, r, _, trunc, info = env.step(actions[i])
            self._last[i] = obs
            self._count[i] += 1
            reward[i, 0], self._success[i] = r, info["is_success"]
            truncated[i, 0] = trunc or self._count[i] >= self.max_steps
        fields = self._obs_td(self._last, self._success.copy())
        trunc = torch.from_numpy(truncated)
        fields.update(reward=torch.from_numpy(reward), done=trunc, truncated=trunc.clone(),
                      terminated=torch.zeros_like(trunc))
        return TensorDict(fields, batch_size=self.batch_size)

    def _set_seed(self, seed: int | None) -> None:
        self._seed = None if seed is None else int(seed)
        if seed is not None:
            for i, env in enumerate(self._envs):
                env.action_space.seed(int(seed) * self.num_envs + i)

    def close(self, *, raise_if_closed: bool = True) -> None:
        for env in self._envs:
            env.close()
        super().close(raise_if_closed=raise_if_closed)
