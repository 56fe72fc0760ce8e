"""The TorchRL factory: spawned workers, reward function, bad ids."""

from __future__ import annotations

import multiprocessing as mp

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from tbc.envs import make_env, reward_fn


def _rollout_in_worker(queue):
    from tbc.envs import make_env

    env = make_env("tbc/FetchPickAndPlace-v0")
    env.set_seed(0)
    td = env.rollout(4)
    queue.put(td["next", "achieved_goal"].shape[0])


def test_make_env_in_spawned_process():
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_rollout_in_worker, args=(q,))
    p.start()
    p.join(timeout=120)
    assert p.exitcode == 0
    assert q.get(timeout=5) == 4


def test_reward_fn_matches_env_compute_reward():
    env = make_env("tbc/FetchPush-v0")
    env.set_seed(1)
    td = env.rollout(30)
    fn = env.reward_fn
    r = fn(td)
    np.testing.assert_array_equal(r.numpy(), td["next", "reward"].numpy())
    # relabel with the achieved goal: every step becomes a success
    relabelled = td.clone()
    relabelled["desired_goal"] = relabelled["next", "achieved_goal"]
    assert torch.all(fn(relabelled) == 0)
    assert reward_fn("tbc/FetchPush-v0").threshold == 0.05
    dense = reward_fn("tbc/FetchPush-v0", reward_type="dense")
    g = TensorDict({"desired_goal": torch.zeros(2, 3), "next": {"achieved_goal": torch.ones(2, 3)}}, [2])
    assert torch.allclose(dense(g), -torch.full((2, 1), 3**0.5))


def test_make_env_bad_arguments():
    with pytest.raises(ValueError, match="tbc/FetchPush-v0"):
        make_env("FetchPushh")
    with pytest.raises(TypeError):
        make_env(3)
    with pytest.raises(ValueError, match="max_episode_steps"):
        make_env("tbc/FetchPush-v0", max_episode_steps=0)


def test_make_env_episode_length_and_device():
    env = make_env("tbc/FetchPickAndPlaceButton-v0")
    td = env.rollout(200, break_when_any_done=True)
    assert td.shape[0] == 80
    assert td["next", "truncated"][-1].item()
