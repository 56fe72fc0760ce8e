"""Deterministic evaluation of a goal-conditioned policy on fixed seeds."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

__all__ = ["episode_steps", "evaluate_policy"]


def _policy_device(policy: Any) -> torch.device | None:
    params = None if not hasattr(policy, "parameters") else next(iter(policy.parameters()), None)
    return None if params is None or params.device.type == "cpu" else params.device


def episode_steps(policy: Any, env: Any, seed: int) -> Iterator[tuple[int, dict, dict]]:
    """Run one deterministic episode of ``policy`` in the gymnasium ``env`` from ``reset(seed=seed)``.

    Yields ``(t, observation, info)`` after the reset (``t = 0``, ``info`` of the reset) and after each
    step ``t = 1 .. T``, so a caller can read the simulator (or render) at every state. A policy on CUDA
    is fed on its own device and its actions come back to the CPU env; a
    :class:`~tbc.teachers.ScriptedTeacher` is driven through its ``act``.

    Args:
        policy: A TensorDict module reading ``observation``/``desired_goal`` and writing ``action``, or a
            scripted teacher.
        env: A gymnasium goal env.
        seed: Reset seed.

    Example:
        >>> import gymnasium as gym
        >>> import tbc.envs
        >>> from tbc.teachers import make_teacher
        >>> from tbc.training import episode_steps
        >>> env = gym.make("tbc/FetchPush-v0")
        >>> steps = list(episode_steps(make_teacher(env), env, seed=0))
        >>> len(steps), float(steps[-1][2]["is_success"])
        (51, 1.0)
    """
    scripted = hasattr(policy, "act") and hasattr(policy, "step_batch")
    device = None if scripted else _policy_device(policy)
    obs, info = env.reset(seed=seed)
    yield 0, obs, info
    t, done = 0, False
    while not done:
        if scripted:
            action = policy.act(obs, first=t == 0)
        else:
            td = TensorDict({k: torch.as_tensor(v).unsqueeze(0) for k, v in obs.items()}, [1])
            if device is not None:
                td = td.to(device)
            with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
                action = policy(td)["action"][0].cpu().numpy()
        obs, _, term, trunc, info = env.step(action)
        t, done = t + 1, term or trunc
        yield t, obs, info


@torch.no_grad()
def evaluate_policy(policy: Any, env_id: str, *, episodes: int = 100, seed: int = 10_000, env: Any = None,
                    **make_kwargs: Any) -> dict[str, float]:
    """Run ``episodes`` deterministic episodes on seeds ``seed .. seed + episodes - 1``.

    Success is ``info["is_success"]`` at the last step of each episode (the thesis' and HER's measure).
    A policy on CUDA is fed on its own device (read from its parameters) and its actions come back to
    the CPU env.

    Args:
        policy: A TensorDict module reading ``observation``/``desired_goal`` and writing ``action``
            (e.g. the DDPG actor), or a :class:`~tbc.teachers.ScriptedTeacher`.
        env_id: Registered env id.
        episodes: Number of evaluation episodes.
        seed: First seed.
        env: Reuse this gymnasium env instead of making one.
        **make_kwargs: Passed to ``gym.make``.

    Returns:
        ``{"success": ..., "final_distance": ..., "min_grip_object_distance": ...}`` (means over episodes).

    Example:
        >>> import gymnasium as gym
        >>> import tbc.envs
        >>> from tbc.teachers import make_teacher
        >>> from tbc.training import evaluate_policy
        >>> env = gym.make("tbc/FetchPickAndPlace-v0")
        >>> evaluate_policy(make_teacher(env), "tbc/FetchPickAndPlace-v0", episodes=2, env=env)["success"]
        1.0
    """
    import gymnasium as gym

    import tbc.envs  # noqa: F401

    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be a positive int, got {episodes!r}")
    env = env if env is not None else gym.make(env_id, **make_kwargs)
    robot = env.unwrapped.robot
    wins, dists, min_grip = [], [], []
    for ep in range(episodes):
        closest = np.inf
        for t, obs, info in episode_steps(policy, env, seed + ep):  # noqa: B007 (the last info is read below)
            if t > 0:
                closest = min(closest, float(np.linalg.norm(robot.grip_pos(env.unwrapped.data) - obs["achieved_goal"])))
        wins.append(float(info["is_success"]))
        dists.append(float(np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"])))
        min_grip.append(closest)
    return {"success": float(np.mean(wins)), "final_distance": float(np.mean(dists)),
            "min_grip_object_distance": float(np.mean(min_grip))}
