"""tbc.envs.batched.BatchedGoalEnv: specs, equality with the gymnasium envs, resets, collectors, the trainer."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
import torch
from torchrl.envs.utils import ExplorationType, check_env_specs, step_mdp

import tbc.envs  # noqa: F401  (registers the ids)
from tbc.collectors import EnvFactory, make_collector
from tbc.envs.batched import BatchedGoalEnv
from tbc.training import DDPGConfig, train_ddpg

torch.set_num_threads(1)


@pytest.mark.parametrize("env_id", ["tbc/FetchPush-v0", "tbc/YumiConstrainedPush-v0"])
def test_specs_and_the_same_trajectories_as_the_gym_envs(env_id):
    env = BatchedGoalEnv(env_id, 2)
    check_env_specs(env, seed=0)
    env.set_seed(11)
    td = env.reset()
    refs = [gym.make(env_id) for _ in range(2)]
    first = [ref.reset(seed=11 * 2 + i)[0] for i, ref in enumerate(refs)]  # sub-env i: seed * num_envs + i
    for i in range(2):
        for key in ("observation", "achieved_goal", "desired_goal"):
            np.testing.assert_array_equal(td[key][i].numpy(), first[i][key])
    rng = np.random.default_rng(0)
    for _ in range(8):
        action = rng.uniform(-1, 1, (2, env.action_spec.shape[-1])).astype(np.float32)
        td["action"] = torch.from_numpy(action)
        td = env.step(td)
        for i, ref in enumerate(refs):
            obs, reward, _, truncated, info = ref.step(action[i])
            np.testing.assert_array_equal(td["next", "observation"][i].numpy(), obs["observation"])
            assert float(td["next", "reward"][i]) == reward
            assert float(td["next", "is_success"][i]) == float(info["is_success"])
            assert bool(td["next", "truncated"][i]) == truncated
        td = step_mdp(td)
    assert td["step_count"].flatten().tolist() == [8, 8]


def test_consecutive_seeds_give_distinct_tasks():
    # the trainer seeds its collector with consecutive integers, one per cycle: no task may repeat
    env = BatchedGoalEnv("tbc/FetchPush-v0", 2)
    goals = []
    for seed in range(5):
        env.set_seed(seed)
        goals += [tuple(g) for g in env.reset()["desired_goal"].tolist()]
    assert len(set(goals)) == 10
    one = BatchedGoalEnv("tbc/FetchPush-v0", 1)
    one.set_seed(3)
    ref = gym.make("tbc/FetchPush-v0")
    np.testing.assert_array_equal(one.reset()["desired_goal"][0].numpy(), ref.reset(seed=3)[0]["desired_goal"])


def test_truncation_and_partial_reset():
    env = BatchedGoalEnv("tbc/FetchPush-v0", 3, max_episode_steps=5)
    roll = env.rollout(5, break_when_any_done=False)
    assert roll.shape == (3, 5)
    assert roll["next", "truncated"][:, -1].all() and not roll["next", "truncated"][:, :-1].any()
    assert not roll["next", "terminated"].any()
    assert roll["next", "step_count"][:, -1].flatten().tolist() == [5, 5, 5]
    td = env.reset()
    td = step_mdp(env.step(env.rand_action(td)))
    before = td["observation"].clone()
    mask = torch.tensor([[False], [True], [False]])
    calls = []
    inner = env._reset
    env._reset = lambda tensordict=None, **kw: calls.append(tensordict.get("_reset").flatten().tolist()) or inner(tensordict, **kw)
    out = env.reset(td.clone().set("_reset", mask))  # as a collector does: the current state and a mask
    assert calls == [[False, True, False]]
    assert out["step_count"].flatten().tolist() == [1, 0, 1]  # only the masked sub-env restarted
    torch.testing.assert_close(out["observation"][[0, 2]], before[[0, 2]])
    assert not torch.equal(out["observation"][1], before[1])
    assert env._count.tolist() == [1, 0, 1]


def test_bad_arguments():
    with pytest.raises(ValueError, match="num_envs must be a positive int"):
        BatchedGoalEnv("tbc/FetchPush-v0", 0)
    with pytest.raises(ValueError, match="unknown env id"):
        BatchedGoalEnv("tbc/FetchPull-v0", 2)
    with pytest.raises(ValueError, match="max_episode_steps must be a positive int"):
        BatchedGoalEnv("tbc/FetchPush-v0", 2, max_episode_steps=0)
    with pytest.raises(ValueError, match="does not render"):
        BatchedGoalEnv("tbc/FetchPush-v0", 2, render_mode="rgb_array")
    with pytest.raises(ValueError, match="num_envs must be a positive int"):
        EnvFactory("tbc/FetchPush-v0", num_envs=0)
    with pytest.raises(ValueError, match="multiple of num_workers \\* num_envs"):
        DDPGConfig("tbc/FetchPush-v0", episodes_per_cycle=3, num_envs=2)
    with pytest.raises(ValueError, match="not collector='ray'"):
        DDPGConfig("tbc/FetchPush-v0", num_envs=2, collector="ray")


def test_collector_gives_one_whole_episode_per_row():
    from tbc.modules import make_ddpg_actor_critic

    ac = make_ddpg_actor_critic(25, 3, 4, hidden=(16,))
    factory = pickle.loads(pickle.dumps(EnvFactory("tbc/FetchPush-v0", threads=None, num_envs=2)))
    collector = make_collector(factory, ac.exploration_policy, frames_per_batch=100, reset_at_each_iter=True,
                               exploration_type=ExplorationType.RANDOM, auto_register_policy_transforms=False)
    try:
        for batch in (next(iter(collector)),):
            assert batch.shape == (2, 50)
            done = batch["next", "done"].squeeze(-1)
            assert done[:, -1].all() and not done[:, :-1].any()
            assert batch["step_count"][:, 0].flatten().tolist() == [0, 0]
            assert not torch.equal(batch["observation"][0], batch["observation"][1])  # two different episodes
    finally:
        collector.shutdown()


def test_trainer_with_two_envs_is_reproducible_and_resumes(tmp_path):
    cfg = {"env_id": "tbc/FetchPush-v0", "total_frames": 300, "episodes_per_cycle": 2, "updates_per_cycle": 4,
           "batch_size": 32, "hidden": [32, 32], "eval_every": 1000, "eval_episodes": 1, "num_envs": 2}
    a = train_ddpg(cfg, tmp_path / "a", progress=False)
    b = train_ddpg({**cfg, "total_frames": 100, "checkpoint_every": 100}, tmp_path / "b", progress=False)
    b = train_ddpg({**cfg, "checkpoint_every": 100}, tmp_path / "b", progress=False, extend=True)
    assert a.frames == b.frames == 300
    for (name, pa), (_, pb) in zip(a.actor.named_parameters(), b.actor.named_parameters(), strict=True):
        torch.testing.assert_close(pa, pb, rtol=0, atol=0, msg=f"{name} differs after a resumed run")
