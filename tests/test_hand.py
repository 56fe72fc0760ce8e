"""Shadow Hand robot (the env contract runs over every id in test_env_contract.py): twin resets with Fetch,
forearm tracking, scripted grasp and lift."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import tbc.envs
from tbc.envs.hand import FINGERTIP_SITES, HandRobot
from tbc.envs.hand_scene import FOREARM_HIGH, FOREARM_LOW, HAND_JOINTS

HAND_IDS = [i for i, e in tbc.envs.REGISTRY.items() if e.robot == "Hand"]


def test_hand_ids_registered():
    assert HAND_IDS == [f"tbc/Hand{t}-v0" for t in ("Push", "PushSphere", "PickAndPlace", "PickAndPlaceSphere")]
    assert all(tbc.envs.REGISTRY[i].max_episode_steps == 100 for i in HAND_IDS)


# -- layout and scene --------------------------------------------------------------------------
def test_observation_layout_and_geom_mask():
    env = gym.make("tbc/HandPickAndPlace-v0")
    obs, _ = env.reset(seed=3)
    u = env.unwrapped
    robot, model, data = u.robot, u.model, u.data
    o = obs["observation"].astype(np.float64)
    assert o.shape == (75,) and env.action_space.shape == (23,)
    np.testing.assert_allclose(o[0:3], robot.forearm_pos(data), atol=1e-6)
    np.testing.assert_allclose(o[9:12], robot.palm_pos(data), atol=1e-6)
    np.testing.assert_allclose(o[12:15], obs["achieved_goal"] - o[9:12], atol=1e-5)
    np.testing.assert_allclose(o[63:66], obs["achieved_goal"], atol=1e-6)
    assert len(HAND_JOINTS) == 24
    # palm faces down: the palm centre is below the forearm axis, the grasp point 5 cm further down
    assert o[11] < o[2] and robot.grip_pos(data)[2] < o[11] - 0.04
    mask = robot.robot_geom_mask(model)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(model.ngeom)]
    assert all(mask[g] for g, n in enumerate(names) if n.startswith("robot0:C_"))
    assert not mask[u.task.obj_geom] and not mask[names.index("table0")]
    fric = model.geom_friction[names.index("robot0:C_ffdistal")]
    np.testing.assert_allclose(fric, HandRobot.object_friction)


def test_handtips_observes_the_fingertip_centroid_and_nothing_else_changes():
    assert [i for i, e in tbc.envs.REGISTRY.items() if e.robot == "HandTips"] == [
        "tbc/HandTipsPush-v0", "tbc/HandTipsPickAndPlace-v0"]
    tips, palm = gym.make("tbc/HandTipsPickAndPlace-v0"), gym.make("tbc/HandPickAndPlace-v0")
    rng = np.random.default_rng(0)
    ot, _ = tips.reset(seed=5)
    op, _ = palm.reset(seed=5)
    for _ in range(5):  # same seed and actions: the same physics, only features 9:15 differ
        a = rng.uniform(-1, 1, 23).astype(np.float32)
        ot, *_ = tips.step(a)
        op, *_ = palm.step(a)
    u = tips.unwrapped
    ids = [mujoco.mj_name2id(u.model, mujoco.mjtObj.mjOBJ_SITE, n) for n in FINGERTIP_SITES]
    centroid = u.data.site_xpos[ids].mean(axis=0)
    o, p = ot["observation"].astype(np.float64), op["observation"].astype(np.float64)
    np.testing.assert_allclose(o[9:12], centroid, atol=1e-6)
    np.testing.assert_allclose(o[12:15], ot["achieved_goal"] - centroid, atol=1e-5)
    np.testing.assert_allclose(p[9:12], palm.unwrapped.robot.palm_pos(palm.unwrapped.data), atol=1e-6)
    keep = np.r_[0:9, 15:75]
    np.testing.assert_allclose(o[keep], p[keep], atol=1e-6)
    assert np.abs(o[9:12] - p[9:12]).max() > 0.05  # the centroid is ~13 cm ahead of the palm centre
    assert tbc.envs.object_offset_slice("HandTips") == (12, 15)


def test_bad_arguments():
    with pytest.raises(ValueError, match="pos_scale"):
        HandRobot(pos_scale=0.0)
    with pytest.raises(ValueError, match="grasped_start_fraction"):
        HandRobot(grasped_start_fraction=1.5)
    env = gym.make("tbc/HandPush-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="posture"):
        env.unwrapped.robot.posture_action("fist")
    with pytest.raises(ValueError, match=r"action must have shape \(23,\)"):
        env.step(np.zeros(4))


def test_twin_resets_with_fetch_specs():
    fetch = gym.make("tbc/FetchPickAndPlace-v0")
    hands = {i: gym.make(i) for i in ("tbc/HandPickAndPlace-v0", "tbc/HandPush-v0")}
    for seed in range(8):
        fetch.reset(seed=seed)
        spec = fetch.unwrapped.task_spec
        for env_id, hand in hands.items():
            twin = spec
            if env_id.endswith("Push-v0"):  # Push goals lie on the table
                twin = tbc.envs.TaskSpec(object_pos=spec.object_pos, goal=[*spec.goal[:2], 0.025])
            obs, _ = hand.reset(seed=100 + seed, options={"task": twin})
            top = hand.unwrapped.robot.table_top_center
            np.testing.assert_allclose(obs["achieved_goal"][:2] - top[:2], twin.object_pos[:2], atol=1e-3)
            np.testing.assert_allclose(obs["desired_goal"] - top, twin.goal, atol=1e-3)
            assert hand.unwrapped.task_spec == twin


# -- actuation ---------------------------------------------------------------------------------
def test_forearm_follows_commanded_path_within_1cm():
    env = gym.make("tbc/HandPush-v0")
    env.reset(seed=0)
    u = env.unwrapped
    robot = u.robot
    p0 = robot.forearm_pos(u.data)
    t = np.arange(41) / 40  # one loop in 40 steps: up to 1.6 cm (0.4 m/s) per step
    path = p0 + np.stack([0.1 * np.sin(2 * np.pi * t), 0.1 * (1 - np.cos(2 * np.pi * t)), 0.08 * np.sin(2 * np.pi * t)], 1)
    hand = robot.posture_action("open")
    errors = []
    for k in range(1, len(path)):
        delta = (path[k] - robot.forearm_pos(u.data)) / robot.pos_scale
        env.step(np.r_[hand, np.clip(delta, -1, 1)])
        errors.append(np.linalg.norm(robot.forearm_pos(u.data) - path[k]))
    assert max(errors) < 0.01, max(errors)
    # targets are clipped to the forearm box
    for _ in range(15):
        env.step(np.r_[hand, 1.0, 1.0, 1.0])
    pos = robot.forearm_pos(u.data)
    assert np.all(pos <= FOREARM_HIGH + 0.005) and np.all(pos >= FOREARM_LOW - 0.005)
    assert pos[2] > FOREARM_HIGH[2] - 0.01


def _drive(env, target, steps, hand, gain=0.5):
    u = env.unwrapped
    obs = None
    for _ in range(steps):
        delta = gain * (np.asarray(target) - u.robot.grip_pos(u.data)) / u.robot.pos_scale
        obs, *_ = env.step(np.r_[hand, np.clip(delta, -1, 1)])
    return obs


def test_scripted_sequence_grasps_and_lifts_box():
    env = gym.make("tbc/HandPickAndPlace-v0")
    obs, _ = env.reset(seed=4)
    robot = env.unwrapped.robot
    start = obs["achieved_goal"].astype(np.float64)
    open_hand, grasp = robot.posture_action("open"), robot.posture_action("grasp")
    _drive(env, start + [0, 0, 0.08], 15, open_hand)  # above the box, hand open
    _drive(env, start, 12, open_hand)  # grasp point on the box centre (palm 2 cm above the box)
    _drive(env, start, 12, grasp, gain=0.0)  # close
    obs = _drive(env, start + [0, 0, 0.12], 15, grasp)  # lift
    assert obs["achieved_goal"][2] - start[2] >= 0.05
    obs = _drive(env, start + [0.08, -0.08, 0.15], 20, grasp)  # carry
    assert obs["achieved_goal"][2] - start[2] >= 0.05
    # held where the closing fingers drew it: about 4 cm behind and 2 cm above the grasp point
    assert np.linalg.norm(obs["achieved_goal"] - robot.grip_pos(env.unwrapped.data)) < 0.06


@pytest.mark.parametrize("env_id", ["tbc/HandPickAndPlace-v0", "tbc/HandPickAndPlaceSphere-v0"])
def test_grasped_start(env_id):
    env = gym.make(env_id, robot_kwargs={"grasped_start_fraction": 1.0})
    obs, _ = env.reset(seed=1)  # reset runs the robot's on_reset hook
    u = env.unwrapped
    rest = u.robot.table_top_center[2] + u.task.rest_height()
    assert u.robot.started_grasped
    held = obs["achieved_goal"]
    assert held[2] - rest >= 0.05
    np.testing.assert_allclose(held[:2] - u.robot.table_top_center[:2], u.task_spec.object_pos[:2], atol=0.08)
    grasp = u.robot.posture_action("grasp", u.task.obj.shape)
    for _ in range(20):
        obs, *_ = env.step(np.r_[grasp, 0.0, 0.0, 0.0])
    assert obs["achieved_goal"][2] - rest >= 0.05


def test_on_reset_leaves_other_episodes_alone():
    env = gym.make("tbc/HandPickAndPlace-v0")  # grasped_start_fraction = 0
    env.reset(seed=2)
    u = env.unwrapped
    state = u.data.qpos.copy()
    draws = u.np_random.bit_generator.state
    assert not u.robot.on_reset(u.model, u.data, u.task, u.np_random)
    assert u.np_random.bit_generator.state == draws  # no random draw when the fraction is 0
    np.testing.assert_array_equal(u.data.qpos, state)
    push = gym.make("tbc/HandPush-v0", robot_kwargs={"grasped_start_fraction": 1.0})
    push.reset(seed=2)
    p = push.unwrapped
    assert not p.robot.on_reset(p.model, p.data, p.task, p.np_random)  # push tasks never start grasped


@pytest.mark.slow
def test_random_actions_stay_stable():
    env = gym.make("tbc/HandPickAndPlace-v0")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(10_000):
        obs, _, _, truncated, info = env.step(rng.uniform(-1, 1, 23))
        assert not info["sim_unstable"]
        assert all(np.isfinite(v).all() for v in obs.values())
        if truncated:
            env.reset()


def test_a_handtips_model_refuses_the_palm_hand(tmp_path):
    import torch

    from tbc.models import PairedAutoencoder

    layout = {"robot_a": tbc.envs.REGISTRY["tbc/HandTipsPickAndPlace-v0"].robot, "robot_b": "YumiConstrained"}
    model = PairedAutoencoder(78, 30, layout=layout, latent_dim=4)
    model.fit_scalers(torch.randn(32, 78), torch.randn(32, 30))
    path = model.save(tmp_path / "tips.pt")
    PairedAutoencoder.load(path, expected_layout={"robot_a": "HandTips"})
    with pytest.raises(ValueError, match="robot_a is 'HandTips' in the file, expected 'Hand'"):
        PairedAutoencoder.load(path, expected_layout={"robot_a": tbc.envs.REGISTRY["tbc/HandPush-v0"].robot})
