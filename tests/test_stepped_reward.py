"""The shaped ("stepped") Pick & Place reward of the PPO baseline."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import tbc.envs  # noqa: F401
from tbc.envs import make_env, reward_fn
from tbc.envs.rewards import STEPPED_WEIGHTS, stepped_reward
from tbc.teachers import make_teacher


def _teacher_episode(seed: int):
    env = gym.make("tbc/FetchPickAndPlace-v0", reward_type="stepped")
    teacher = make_teacher(env)
    obs, info = env.reset(seed=seed)
    rows, first, done = [], True, False
    while not done:
        obs, r, term, trunc, info = env.step(teacher.act(obs, first=first))
        rows.append((r, obs, info))
        first, done = False, term or trunc
    return env, rows


def test_scripted_pick_and_place_climbs_the_steps():
    env, rows = _teacher_episode(3)
    rewards = np.array([r for r, _, _ in rows])
    grasped = np.array([float(i["grasped"]) for _, _, i in rows])
    success = np.array([float(i["is_success"]) for _, _, i in rows])
    assert rows[-1][2]["is_success"] == 1.0
    assert grasped[0] == 0.0 and grasped[-1] == 1.0  # open at the start, holding the cube at the goal
    assert rewards[0] < 1.0 and rewards[-1] >= STEPPED_WEIGHTS["success"]
    assert np.all(rewards[success == 1] >= STEPPED_WEIGHTS["success"])
    first_grasp = int(np.argmax(grasped))
    assert rewards[first_grasp] - rewards[first_grasp - 1] >= STEPPED_WEIGHTS["grasped"] - 1e-6
    for r, obs, info in rows:  # step reward == the goal-env's compute_reward from (goals, info)
        assert np.isclose(r, env.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))


def test_batched_compute_reward_matches_the_steps():
    env, rows = _teacher_episode(5)
    ag = np.stack([o["achieved_goal"] for _, o, _ in rows])
    dg = np.stack([o["desired_goal"] for _, o, _ in rows])
    infos = [i for _, _, i in rows]
    as_dict = {"stepped_base": np.array([i["stepped_base"] for i in infos]),
               "grasped": np.array([i["grasped"] for i in infos])}
    want = np.array([r for r, _, _ in rows], dtype=np.float32)
    np.testing.assert_allclose(env.unwrapped.compute_reward(ag, dg, infos), want, rtol=1e-6)
    np.testing.assert_allclose(stepped_reward(ag, dg, as_dict), want, rtol=1e-6)


def test_a_resting_cube_is_not_held():
    env = gym.make("tbc/FetchPickAndPlace-v0", reward_type="stepped")
    env.reset(seed=0)
    _, r, _, _, info = env.step(np.zeros(4, dtype=np.float32))
    assert info["grasped"] == 0.0 and r < STEPPED_WEIGHTS["grasped"]


def test_stepped_env_passes_gymnasium_checker():
    from gymnasium.utils.env_checker import check_env

    check_env(gym.make("tbc/FetchPickAndPlace-v0", reward_type="stepped").unwrapped, skip_render_check=True)


def test_stepped_torchrl_env_has_no_her_reward():
    env = make_env("tbc/FetchPickAndPlace-v0", reward_type="stepped")
    assert env.reward_fn is None
    td = env.rollout(3)
    assert td["next", "reward"].shape == (3, 1) and (td["next", "reward"] >= 0).all()
    with pytest.raises(ValueError, match="no HER reward"):
        reward_fn("tbc/FetchPickAndPlace-v0", reward_type="stepped")


@pytest.mark.parametrize(("env_id", "match"), [("tbc/FetchPush-v0", "does not grasp"),
                                               ("tbc/YumiConstrainedPickAndPlace-v0", "parallel gripper")])
def test_stepped_refuses_other_envs(env_id, match):
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, reward_type="stepped")


def test_stepped_reward_needs_info():
    env = gym.make("tbc/FetchPickAndPlace-v0", reward_type="stepped")
    with pytest.raises(ValueError, match="needs the step's info"):
        env.unwrapped.compute_reward(np.zeros(3), np.zeros(3), None)
    with pytest.raises(ValueError, match="stepped_base"):
        stepped_reward(np.zeros(3), np.zeros(3), {"is_success": 1.0})
    with pytest.raises(TypeError, match="info must be a dict"):
        stepped_reward(np.zeros(3), np.zeros(3), 3.0)
