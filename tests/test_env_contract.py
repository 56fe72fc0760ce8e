"""Contract test run over every registered tbc env id."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from torchrl.envs.utils import check_env_specs

import tbc.envs
from tbc.envs import ENV_IDS, TaskSpec, make_env

IDS = list(ENV_IDS)


@pytest.fixture(scope="module", params=IDS)
def env(request):
    e = gym.make(request.param)
    yield e
    e.close()


def test_registry_names():
    from tbc.envs.registry import ROBOTS

    robots = {e.robot for e in tbc.envs.REGISTRY.values()}
    assert "Fetch" in robots
    tasks = {"Push", "PushSphere", "PickAndPlace", "PickAndPlaceSphere", "PickAndPlaceButton", "PickAndPlacePlatform"}
    assert {f"tbc/Fetch{t}-v0" for t in tasks} <= set(IDS)
    from tbc.envs.registry import EPISODE_STEPS, _robot_class

    for robot in robots:
        assert {f"tbc/{robot}{t}-v0" for t in ROBOTS[robot][1]} <= set(IDS)
        cls = _robot_class(robot)
        assert EPISODE_STEPS[robot] == (cls.max_episode_steps, cls.long_episode_steps)


def test_gymnasium_check_env(env):
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", IDS)
def test_torchrl_check_env_specs(env_id):
    tenv = make_env(env_id)
    check_env_specs(tenv, seed=0)
    td = tenv.rollout(5)
    assert td["next", "is_success"].dtype.is_floating_point
    assert td["next", "step_count"][-1].item() == 5


@pytest.mark.parametrize("env_id", IDS)
def test_batched_env_check_env_specs(env_id):
    from tbc.envs.batched import BatchedGoalEnv

    benv = BatchedGoalEnv(env_id, 2)
    check_env_specs(benv, seed=0)
    td = benv.rollout(5, break_when_any_done=False)
    assert td.shape == (2, 5)
    assert set(make_env(env_id).rollout(1).keys(True, True)) == set(td.keys(True, True))  # the same keys


def test_seeded_reset_is_deterministic(env):
    o1, _ = env.reset(seed=123)
    actions = [env.action_space.sample() for _ in range(5)]
    traj1 = [env.step(a)[0]["observation"] for a in actions]
    o2, _ = env.reset(seed=123)
    traj2 = [env.step(a)[0]["observation"] for a in actions]
    for k in o1:
        np.testing.assert_array_equal(o1[k], o2[k])
    np.testing.assert_array_equal(np.stack(traj1), np.stack(traj2))
    o3, _ = env.reset(seed=124)
    assert not np.array_equal(o1["desired_goal"], o3["desired_goal"])


def test_task_spec_replays_in_table_frame(env):
    u = env.unwrapped
    env.reset(seed=7)
    spec = u.task_spec
    fresh = gym.make(env.spec.id)
    obs, _ = fresh.reset(seed=99, options={"task": spec.to_dict()})
    top = u.robot.table_top_center
    np.testing.assert_allclose(obs["desired_goal"] - top, spec.goal, atol=1e-3)
    if u.task.name != "PickAndPlaceButton":  # the button task parks the object until pressed
        np.testing.assert_allclose(obs["achieved_goal"][:2] - top[:2], spec.object_pos[:2], atol=1e-3)
    assert fresh.unwrapped.task_spec == spec


def test_compute_reward_batched_equals_steps(env):
    obs, _ = env.reset(seed=5)
    achieved, desired, rewards = [], [], []
    for _ in range(20):
        obs, r, *_ = env.step(env.action_space.sample())
        achieved.append(obs["achieved_goal"])
        desired.append(obs["desired_goal"])
        rewards.append(r)
    batch = env.unwrapped.compute_reward(np.stack(achieved), np.stack(desired), None)
    np.testing.assert_array_equal(batch, np.asarray(rewards, dtype=np.float32))
    # goal reached -> 0, far -> -1, and on a (2, 3, 3) batch
    g = np.zeros((2, 3, 3))
    assert env.unwrapped.compute_reward(g, g + 0.01, None).tolist() == [[0.0] * 3] * 2
    assert env.unwrapped.compute_reward(g, g + 1.0, None).shape == (2, 3)


def test_bad_inputs():
    with pytest.raises(ValueError, match="valid tbc ids"):
        make_env("tbc/NoSuchRobotPush-v0")
    env = gym.make("tbc/FetchPickAndPlace-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(4,\)"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0, 0, 0]))
    with pytest.raises(ValueError, match="object_pos.*off the table"):
        env.reset(options={"task": TaskSpec(object_pos=(0.9, 0.0, 0.025), goal=(0, 0, 0.1))})
    with pytest.raises(ValueError, match="goal.*out of reach"):
        env.reset(options={"task": TaskSpec(object_pos=(0.0, 0.1, 0.025), goal=(0, 0, 2.0))})
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"tsk": None})
    with pytest.raises(ValueError, match="3 elements"):
        TaskSpec(object_pos=(0, 0), goal=(0, 0, 0))
    # extreme actions are clipped, not an error
    env.step(np.full(4, 1e6))


def test_unstable_sim_ends_episode():
    env = gym.make("tbc/FetchPush-v0")
    obs, _ = env.reset(seed=0)
    u = env.unwrapped
    u.data.qvel[:] = 1e12  # blow the state up
    obs2, _, terminated, truncated, info = env.step(np.zeros(4))
    assert bool(info["sim_unstable"]) is True
    assert truncated
    assert all(np.isfinite(v).all() for v in obs2.values())
