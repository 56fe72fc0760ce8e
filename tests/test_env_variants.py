"""Button and platform variants are solvable in principle; rendering works offscreen."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import tbc.envs  # noqa: F401


def _driver(env):
    u = env.unwrapped
    top = u.robot.table_top_center

    def drive(target, steps, grip=1.0, gain=10.0):
        obs = info = None
        for _ in range(steps):
            g = u.robot.grip_pos(u.data) - top
            a = np.r_[np.clip(gain * (np.asarray(target) - g), -1, 1), grip]
            obs, _, _, _, info = env.step(a)
        return obs, info

    return u, top, drive


def test_button_releases_object_at_its_start():
    env = gym.make("tbc/FetchPickAndPlaceButton-v0", max_episode_steps=200)
    obs, info = env.reset(seed=3)
    u, top, drive = _driver(env)
    spec = u.task_spec
    assert not info["button_pressed"]
    parked = obs["achieved_goal"] - top
    assert np.linalg.norm(parked[:2] - spec.object_pos[:2]) > 0.3  # out of reach while not pressed
    obs, info = drive([0.0, 0.0, 0.2], 10)
    assert not info["button_pressed"]
    obs, info = drive([0.0, 0.0, 0.0], 25, grip=-1.0)  # closed fingers press the button
    assert info["button_pressed"]
    np.testing.assert_allclose(obs["achieved_goal"][:2] - top[:2], spec.object_pos[:2], atol=2e-3)


def test_platform_rotation_brings_object_within_reach():
    env = gym.make("tbc/FetchPickAndPlacePlatform-v0", max_episode_steps=200)
    env.reset(seed=0)
    u, top, drive = _driver(env)
    task = u.task
    center = np.asarray(u.robot.workspace.center)
    dist0 = np.linalg.norm(task.object_state(u.data).pos[:2] - top[:2] - center)
    assert dist0 > 0.3
    h, a = task.hinge_pos, task.platform_angle(u.data)
    near = h + 0.22 * np.array([np.cos(a + np.pi), np.sin(a + np.pi)])
    normal = np.array([-np.sin(a), np.cos(a)])
    drive([*(near + 0.06 * normal), 0.1], 25)
    drive([*(near + 0.06 * normal), 0.03], 20)
    best = dist0
    for _ in range(6):  # push the near end sideways: the plate turns counter-clockwise
        a = task.platform_angle(u.data)
        near = h + 0.22 * np.array([np.cos(a + np.pi), np.sin(a + np.pi)])
        drive([*(near - 0.03 * np.array([-np.sin(a), np.cos(a)])), 0.03], 8)
        best = min(best, np.linalg.norm(task.object_state(u.data).pos[:2] - top[:2] - center))
    assert task.platform_angle(u.data) > 1.0
    assert best < 0.12  # the object came well inside the gripper's sampling square (half-width 0.15)


def test_render_rgb_array_offscreen():
    env = gym.make("tbc/FetchPickAndPlace-v0", render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8
    assert img.std() > 5  # not a blank frame
    env.close()


def test_fetch_start_height_range_and_validation():
    import gymnasium as gym
    import numpy as np
    import pytest

    from tbc.envs.fetch import FetchRobot

    low = gym.make("tbc/FetchPush-v0").reset(seed=0)[0]["observation"][2]
    env = gym.make("tbc/FetchPickAndPlace-v0", robot_kwargs={"start_height": (0.0, 0.2)})
    heights = np.array([env.reset(seed=s)[0]["observation"][2] - low for s in range(12)])
    assert heights.min() > -0.01 and heights.max() < 0.21 and heights.std() > 0.03
    again = env.reset(seed=3)[0]["observation"][2] - low
    assert abs(again - heights[3]) < 1e-9  # the sampled start is part of the seeded reset
    fixed = gym.make("tbc/FetchPickAndPlace-v0", robot_kwargs={"start_height": 0.0}).reset(seed=0)[0]
    assert abs(fixed["observation"][2] - low) < 1e-6
    for bad in (-0.1, (0.2, 0.1), (0.0, 0.5)):
        with pytest.raises(ValueError, match="start_height"):
            FetchRobot(start_height=bad)
