"""`make_env`: any tbc id (or other gymnasium goal-env id) as a TorchRL env, plus its HER reward."""

from __future__ import annotations

from typing import Any

import torch

__all__ = ["GoalReward", "make_env", "reward_fn"]


class GoalReward:
    """Batched goal reward on TensorDicts, the ``reward_fn`` of :class:`torchrl.data.HERReplayBuffer`.

    Reads the achieved goal of the *next* state and the (relabelled) desired goal and returns the
    reward with shape ``(*batch, 1)``: sparse 0/-1 within ``threshold`` or dense minus distance.

    Args:
        threshold: Success radius in metres.
        reward_type: ``"sparse"`` or ``"dense"``.
        achieved_goal_key: Key of the achieved goal.
        goal_key: Key of the desired goal.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tbc.envs.factory import GoalReward
        >>> td = TensorDict({"desired_goal": torch.zeros(2, 3),
        ...                  "next": {"achieved_goal": torch.tensor([[0.01, 0, 0], [1.0, 0, 0]])}}, [2])
        >>> GoalReward()(td).squeeze(-1).tolist()
        [0.0, -1.0]
    """

    def __init__(
        self,
        threshold: float = 0.05,
        reward_type: str = "sparse",
        achieved_goal_key: Any = ("next", "achieved_goal"),
        goal_key: Any = "desired_goal",
    ) -> None:
        if reward_type not in ("sparse", "dense"):
            raise ValueError(f"reward_type must be 'sparse' or 'dense', got {reward_type!r}")
        self.threshold, self.reward_type = float(threshold), reward_type
        self.achieved_goal_key, self.goal_key = achieved_goal_key, goal_key

    def __call__(self, td) -> torch.Tensor:
        d = (td.get(self.achieved_goal_key) - td.get(self.goal_key)).norm(dim=-1, keepdim=True)
        if self.reward_type == "sparse":
            return (d < self.threshold).to(torch.float32) - 1.0
        return -d.to(torch.float32)


def reward_fn(env_id: str, **make_kwargs: Any) -> GoalReward:
    """The HER reward function matching an env id's ``compute_reward``.

    Example:
        >>> from tbc.envs import reward_fn
        >>> reward_fn("tbc/FetchPush-v0").threshold
        0.05
    """
    import gymnasium as gym

    import tbc.envs  # noqa: F401  (registration)

    spec = _check_id(env_id, gym)
    kwargs = {**spec.kwargs, **make_kwargs}
    if kwargs.get("reward_type") == "stepped":
        raise ValueError("reward_type 'stepped' depends on the simulator state, not only on the goals: "
                         "it has no HER reward function")
    return GoalReward(kwargs.get("distance_threshold", 0.05), kwargs.get("reward_type", "sparse"))


def _check_id(env_id: str, gym) -> Any:
    if not isinstance(env_id, str):
        raise TypeError(f"env_id must be a str, got {type(env_id).__name__}")
    if env_id not in gym.registry:
        from tbc.envs.registry import ENV_IDS

        raise ValueError(f"unknown env id {env_id!r}; valid tbc ids: {list(ENV_IDS)}")
    return gym.registry[env_id]


def make_env(
    env_id: str,
    *,
    device: str | torch.device = "cpu",
    max_episode_steps: int | None = None,
    from_pixels: bool = False,
    **kwargs: Any,
):
    """Make a TorchRL env for a registered goal-env id.

    The env is TorchRL's ``GymEnv`` with ``is_success`` read from ``info`` (float32), ``DoubleToFloat``
    when the gym env emits float64, and a ``StepCounter``. Works in spawned worker processes (it imports
    what registers the ids). ``env.reward_fn`` is the batched HER reward
    (``None`` for ``reward_type="stepped"``, which HER cannot recompute from goals).

    Args:
        env_id: A registered id, e.g. ``"tbc/FetchPush-v0"``.
        device: Device of the output TensorDicts.
        max_episode_steps: Override the registered episode length.
        from_pixels: Also return rendered pixels.
        **kwargs: Passed to the gymnasium env constructor (``reward_type``, ``render_mode`` ...).

    Returns:
        A :class:`torchrl.envs.TransformedEnv`.

    Raises:
        ValueError: For an unknown id (the message lists the valid ones).

    Example:
        >>> from tbc.envs import make_env
        >>> env = make_env("tbc/FetchPush-v0")
        >>> td = env.rollout(3)
        >>> td["next", "is_success"].shape
        torch.Size([3])
    """
    import gymnasium as gym
    from torchrl.data import Unbounded
    from torchrl.envs import DoubleToFloat, GymEnv, StepCounter, TransformedEnv
    from torchrl.envs.gym_like import default_info_dict_reader

    import tbc.envs  # noqa: F401  (registration, also in spawned workers)

    spec = _check_id(env_id, gym)
    if max_episode_steps is not None:
        if not isinstance(max_episode_steps, int) or max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be a positive int, got {max_episode_steps!r}")
        kwargs["max_episode_steps"] = max_episode_steps
    if from_pixels:
        kwargs.setdefault("render_mode", "rgb_array")
    base = GymEnv(env_id, device=device, from_pixels=from_pixels, pixels_only=False, **kwargs)
    base.set_info_dict_reader(
        default_info_dict_reader(["is_success"], spec=[Unbounded((), dtype=torch.float32, device=device)])
    )
    env = TransformedEnv(base)
    if any(s.dtype == torch.float64 for s in base.observation_spec.values(True, True)):
        env.append_transform(DoubleToFloat())
    steps = max_episode_steps or spec.max_episode_steps
    env.append_transform(StepCounter(max_steps=steps))
    reward_type = kwargs.get("reward_type", "sparse")
    # the stepped reward reads the simulator state, so HER cannot recompute it from goals: no reward_fn
    env.reward_fn = None if reward_type == "stepped" else GoalReward(kwargs.get("distance_threshold", 0.05), reward_type)
    return env
