"""Deterministic evaluation of a goal-conditioned policy on fixed seeds."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

__all__ = ["evaluate_policy"]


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
    scripted = hasattr(policy, "act") and hasattr(policy, "step_batch")
    params = None if scripted or not hasattr(policy, "parameters") else next(iter(policy.parameters()), None)
    device = None if params is None or params.device.type == "cpu" else params.device
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        for ep in range(episodes):
            obs, _ = env.reset(seed=seed + ep)
            done, first, closest = False, True, np.inf
            while not done:
                if scripted:
                    action = policy.act(obs, first=first)
                else:
                    td = TensorDict({k: torch.as_tensor(v).unsqueeze(0) for k, v in obs.items()}, [1])
                    if device is not None:
                        td = td.to(device)
                    action = policy(td)["action"][0].cpu().numpy()
                obs, _, term, trunc, info = env.step(action)
                closest = min(closest, float(np.linalg.norm(robot.grip_pos(env.unwrapped.data) - obs["achieved_goal"])))
                first, done = False, term or trunc
            wins.append(float(info["is_success"]))
            dists.append(float(np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"])))
            min_grip.append(closest)
    return {"success": float(np.mean(wins)), "final_distance": float(np.mean(dists)),
            "min_grip_object_distance": float(np.mean(min_grip))}
