"""YuMi envs: the env contract for every YuMi id, twin resets with Fetch, and the constrained command."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import tbc.envs
from tbc.envs import TaskSpec
from tbc.envs.yumi import FINGER_HOLD, YUMI_REST_QPOS, YumiConstrainedRobot

YUMI_IDS = [i for i in tbc.envs.ENV_IDS if i.startswith("tbc/Yumi")]
STEP = 0.05  # m of grasp-centre command per unit action and step


@pytest.fixture()
def constrained():
    e = gym.make("tbc/YumiConstrainedPickAndPlace-v0", max_episode_steps=200)
    yield e
    e.close()


def _clear_object(u) -> None:
    """Put the object off the table so that it cannot obstruct the grippers."""
    q = u.task._obj_qpos
    u.data.qpos[q : q + 3] = [0.6, 0.6, -0.7]


def _obs(env, action):
    return env.step(np.asarray(action, dtype=np.float32))[0]["observation"]


# -- registration (the env contract itself runs over every id in tests/test_env_contract.py) --


def test_registered_ids_and_attributes():
    assert {f"tbc/YumiConstrained{t}-v0" for t in tbc.envs.registry.ALL_TASKS} <= set(YUMI_IDS)
    assert {f"tbc/Yumi{t}-v0" for t in tbc.envs.registry.BASIC_TASKS} <= set(YUMI_IDS)
    u = gym.make("tbc/YumiConstrainedPickAndPlace-v0").unwrapped
    r = u.robot
    np.testing.assert_array_equal(r.table_top_center, np.zeros(3))
    assert r.table_half_size == (0.4, 0.5) and r.n_substeps == 20 and u.dt == pytest.approx(0.04)
    assert (r.max_episode_steps, r.long_episode_steps, r.object_half_size, r.object_mass) == (50, 80, 0.025, 2.0)
    ws = r.workspace
    assert ws.object_range == 0.12 and ws.goal_range == (0.12, 0.12)
    assert ws.goal_height[0] + r.object_half_size == pytest.approx(0.05)
    assert ws.goal_height[1] + r.object_half_size == pytest.approx(0.25)
    assert not ws.contains(ws.parking)
    assert u.model.nu == 14 and u.model.nq == 14 + 7  # rigid fingers: arms and the object only
    assert gym.make("tbc/YumiPush-v0").unwrapped.model.nu == 18


def test_random_actions_stay_stable_and_finite():
    for env_id in ("tbc/YumiConstrainedPickAndPlacePlatform-v0", "tbc/YumiPickAndPlace-v0"):
        env = gym.make(env_id)
        env.reset(seed=3)
        rng = np.random.default_rng(0)
        for _ in range(60):
            obs, _, _, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
            assert not info["sim_unstable"]
            assert np.all(np.isfinite(obs["observation"]))


# -- twins with Fetch ------------------------------------------------------------------------------


@pytest.mark.parametrize(("yumi_id", "fetch_id"), [("tbc/YumiConstrainedPickAndPlace-v0", "tbc/FetchPickAndPlace-v0"),
                                                   ("tbc/YumiPush-v0", "tbc/FetchPush-v0")])
def test_twin_resets_put_the_object_at_the_same_table_position(yumi_id, fetch_id):
    yumi, fetch = gym.make(yumi_id), gym.make(fetch_id)
    yu, fu = yumi.unwrapped, fetch.unwrapped
    top_y, top_f = yu.robot.table_top_center, fu.robot.table_top_center
    # YuMi specs on Fetch (YuMi's workspace lies inside Fetch's reach) ...
    for seed in range(5):
        yumi.reset(seed=seed)
        spec = yu.task_spec
        obs_f, _ = fetch.reset(seed=seed, options={"task": spec})
        obs_y = yu._get_obs()
        np.testing.assert_allclose(obs_f["achieved_goal"][:2] - top_f[:2], obs_y["achieved_goal"][:2] - top_y[:2], atol=1e-3)
        np.testing.assert_allclose(obs_f["desired_goal"] - top_f, obs_y["desired_goal"] - top_y, atol=1e-3)
    # ... and Fetch specs that fall inside YuMi's workspace on YuMi
    used = 0
    for seed in range(40):
        fetch.reset(seed=seed)
        spec = fu.task_spec
        if not (yu.robot.workspace.contains(spec.object_pos) and yu.robot.workspace.contains(spec.goal)):
            continue
        obs_y, _ = yumi.reset(seed=seed, options={"task": spec})
        np.testing.assert_allclose(obs_y["achieved_goal"][:2] - top_y[:2], spec.object_pos[:2], atol=1e-3)
        used += 1
    assert used >= 5


# -- the constrained command -----------------------------------------------------------------------


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_constant_command_moves_the_grasp_centre_by_the_nominal_displacement(constrained, axis, sign):
    obs, _ = constrained.reset(seed=0)
    u = constrained.unwrapped
    _clear_object(u)
    gap = YumiConstrainedRobot.gap_to_action(u.robot.rest_gap)
    a = np.array([gap, 0.0, 0.0, 0.0])
    a[1 + axis] = 0.5 * sign
    start = obs["observation"][:3].copy()
    pos = [start]
    for _ in range(4):
        pos.append(_obs(constrained, a)[:3].copy())
    steps = np.diff(np.stack(pos), axis=0)
    nominal = 0.5 * STEP * sign
    # after one step of acceleration every step moves the nominal 2.5 cm (within 20 %) along the axis ...
    np.testing.assert_allclose(steps[1:, axis], nominal, rtol=0.2)
    # ... and hardly at all across it
    assert np.abs(np.delete(steps[1:], axis, axis=1)).max() < 0.1 * abs(nominal)
    # once the command stops, the total displacement is the commanded one
    for _ in range(5):
        end = _obs(constrained, [gap, 0, 0, 0])[:3]
    np.testing.assert_allclose(end[axis] - start[axis], 4 * nominal, rtol=0.05)
    assert not u.robot.target_clipped


def test_full_speed_command_catches_up(constrained):
    """At 1.25 m/s the real joint speed limits make the grasp centre lag, the command still arrives."""
    obs, _ = constrained.reset(seed=0)
    u = constrained.unwrapped
    _clear_object(u)
    gap = YumiConstrainedRobot.gap_to_action(u.robot.rest_gap)
    start = obs["observation"][:3].copy()
    for _ in range(3):
        _obs(constrained, [gap, -1.0, 0.0, 0.0])
    for _ in range(6):
        end = _obs(constrained, [gap, 0.0, 0.0, 0.0])[:3]
    np.testing.assert_allclose(end[0] - start[0], -3 * STEP, rtol=0.2)


def test_gap_command_sets_the_gripper_distance(constrained):
    obs, _ = constrained.reset(seed=0)
    _clear_object(constrained.unwrapped)
    for gap in (0.2, 0.08):
        for _ in range(8):
            o = _obs(constrained, [YumiConstrainedRobot.gap_to_action(gap), 0, 0, 0])
        assert np.linalg.norm(o[6:9] - o[9:12]) == pytest.approx(gap, abs=3e-3)
        np.testing.assert_allclose(o[0:3], (o[6:9] + o[9:12]) / 2, atol=1e-6)
        assert abs(o[7] - o[10]) == pytest.approx(gap, abs=3e-3)  # side by side along world y


def test_fixed_command_sequence_squeezes_and_lifts_the_box(constrained):
    spec = TaskSpec(object_pos=(0.05, 0.0, 0.025), goal=(0.0, 0.0, 0.2))
    obs, _ = constrained.reset(seed=0, options={"task": spec})
    opened = YumiConstrainedRobot.gap_to_action(0.13)
    z0 = obs["achieved_goal"][2]
    plan = [([opened, 0, 0, -0.475], 4), ([opened, 0, 0, 0], 3), ([-1.0, 0, 0, 0], 4), ([-1.0, 0, 0, 0.5], 4),
            ([-1.0, 0, 0, 0], 4)]
    for action, steps in plan:
        for _ in range(steps):
            obs, *_ = constrained.step(np.asarray(action, dtype=np.float32))
    o = obs["observation"]
    assert obs["achieved_goal"][2] - z0 > 0.05
    assert np.linalg.norm(o[24:27]) < 0.01  # held at the grasp centre
    assert np.linalg.norm(o[6:9] - o[9:12]) < 0.075  # squeezed between the grippers


def test_targets_outside_the_box_are_clipped_and_flagged(constrained):
    constrained.reset(seed=0)
    u = constrained.unwrapped
    robot = u.robot
    for _ in range(12):
        constrained.step(np.array([0.0, 1.0, 1.0, 1.0], dtype=np.float32))
        assert np.all(np.isfinite(u.data.ctrl)) and np.all(np.isfinite(u.data.act))
    assert robot.target_clipped
    np.testing.assert_allclose(robot.target, robot.command_high)
    constrained.step(np.array([0.0, -0.1, 0.0, 0.0], dtype=np.float32))
    assert not robot.target_clipped
    constrained.step(np.array([0.0, -1.0, -1.0, -1.0], dtype=np.float32))  # extreme but valid
    with pytest.raises(ValueError, match="finite"):
        constrained.step(np.array([np.nan, 0.0, 0.0, 0.0]))
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        constrained.step(np.zeros(16))
    constrained.reset(seed=1)  # the command is reset with the episode
    np.testing.assert_allclose(robot.target, robot.rest_centre)
    assert not robot.target_clipped and robot.gap == pytest.approx(robot.rest_gap)


def test_bad_robot_arguments():
    with pytest.raises(ValueError, match="pos_scale"):
        YumiConstrainedRobot(pos_scale=0.0)
    with pytest.raises(ValueError, match="ik_iterations"):
        YumiConstrainedRobot(ik_iterations=0)
    from tbc.envs.yumi import YumiRobot

    with pytest.raises(ValueError, match="joint_step"):
        YumiRobot(joint_step=-1.0)


# -- the full robot ----------------------------------------------------------------------------------


def test_full_robot_joint_deltas_and_grippers():
    env = gym.make("tbc/YumiPickAndPlace-v0")
    obs, _ = env.reset(seed=0)
    u = env.unwrapped
    o = obs["observation"]
    np.testing.assert_allclose(o[0:7], YUMI_REST_QPOS["l"], atol=1e-6)
    np.testing.assert_allclose(o[28:32], FINGER_HOLD, atol=1e-6)
    a = np.zeros(16)
    a[[0, 9]] = 0.5, -0.5  # left joint 1 up, right joint 7 (3rd in the chain) down, 0.025 rad per step
    a[14:16] = -1.0, 1.0  # left gripper closed, right open
    q0 = o[:14].copy()
    for _ in range(4):
        o = _obs(env, a)
    for _ in range(4):
        o = _obs(env, np.r_[np.zeros(14), a[14:16]])
    np.testing.assert_allclose(o[[0, 9]] - q0[[0, 9]], [0.1, -0.1], rtol=0.2)
    np.testing.assert_allclose(u.robot.joint_command(u.data)[[0, 9]] - q0[[0, 9]], [0.1, -0.1], atol=1e-9)
    np.testing.assert_allclose(o[28:30], 0.02, atol=1e-3)
    np.testing.assert_allclose(o[30:32], 0.0, atol=1e-3)
    np.testing.assert_allclose((o[32:35] + o[35:38]) / 2 + o[44:47], o[38:41], atol=1e-6)


def test_env_ik_step_equals_pytorch_kinematics_step():
    """The env's in-loop IK (MuJoCo Jacobians) and the batched pytorch-kinematics IK take the same DLS step."""
    import mujoco
    import torch

    from tbc.controllers.diff_ik import CONSTRAINED_QUAT, make_yumi_ik
    from tbc.controllers.ik import YumiArmIK
    from tbc.envs.yumi_model import ARMS

    u = gym.make("tbc/YumiConstrainedPush-v0").unwrapped
    model = u.model
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for i, arm in enumerate(ARMS):
        mj = make_yumi_ik(model, arms=(arm,), nullspace_gain=0.0, max_pos_step=None, max_rot_step=None)
        pk = YumiArmIK(arm, iterations=1, restarts=0, max_step=10.0, pos_tol=1e-12, rot_tol=1e-12)
        qadr = u.robot._arm_qpos[7 * i : 7 * i + 7]
        for _ in range(10):
            q = np.asarray(YUMI_REST_QPOS[arm]) + rng.normal(0.0, 0.2, 7)
            data.qpos[qadr] = q
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            target = data.site_xpos[u.robot._sites[i]] + rng.normal(0.0, 0.02, 3)
            q_mj = mj.solve(data, target[None])[0]
            q_pk = pk(torch.tensor(q[None]), torch.tensor(target[None]), torch.tensor([CONSTRAINED_QUAT[arm]]))[0]
            np.testing.assert_allclose(q_mj, q_pk.numpy(), atol=1e-6)
