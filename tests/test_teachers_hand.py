"""Shadow Hand scripted teachers: success on fixed seeds, registry, TorchRL use, grasped starts, rake geometry."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
import torch
from conftest import teacher_success

import tbc.envs
from tbc.envs import make_env
from tbc.teachers import HandPickAndPlaceTeacher, HandPushTeacher, make_teacher

torch.set_num_threads(1)

HAND_IDS = [i for i, e in tbc.envs.REGISTRY.items() if e.robot == "Hand"]


@pytest.mark.parametrize("env_id", HAND_IDS)
def test_hand_teacher_succeeds_on_fixed_seeds(env_id):
    assert teacher_success(env_id, range(20)) >= 0.8


def test_make_teacher_picks_the_hand_teachers():
    assert len(HAND_IDS) == 4
    for env_id in HAND_IDS:
        expected = HandPushTeacher if "Push" in env_id else HandPickAndPlaceTeacher
        assert type(make_teacher(gym.make(env_id))) is expected
    # the fingertip-observed Hand is the same robot to its teachers
    assert type(make_teacher(gym.make("tbc/HandTipsPush-v0"))) is HandPushTeacher
    assert type(make_teacher(gym.make("tbc/HandTipsPickAndPlace-v0"))) is HandPickAndPlaceTeacher


def test_hand_teacher_as_torchrl_policy_resets_phase_per_episode():
    env = make_env("tbc/HandPickAndPlace-v0")
    teacher = make_teacher(env.base_env._env)
    env.set_seed(0)
    with torch.no_grad():
        td = env.rollout(110, teacher, break_when_any_done=False)  # one episode and the next one's start
    assert td["action"].shape == (110, 23)
    starts = (td["step_count"].squeeze(-1) == 0).nonzero().squeeze(-1).tolist()
    assert starts == [0, 100]
    assert teacher.phase_name(td["teacher_phase"][99].item()) == "hold"
    # a fresh phase machine: the new episode starts with the approach, not where the last one ended
    assert teacher.phase_name(td["teacher_phase"][100].item()) in ("start", "rise", "above")
    assert td["next", "is_success"].reshape(-1)[99].item() == 1.0


@pytest.mark.parametrize("env_id", ["tbc/HandPickAndPlace-v0", "tbc/HandPickAndPlaceSphere-v0"])
def test_pick_and_place_teacher_keeps_an_object_already_held(env_id):
    env = gym.make(env_id, robot_kwargs={"grasped_start_fraction": 1.0})
    teacher = make_teacher(env)
    obs, _ = env.reset(seed=5)
    assert env.unwrapped.robot.started_grasped
    phases = []
    for t in range(60):
        obs, _, _, _, info = env.step(teacher.act(obs, first=t == 0))
        phases.append(teacher.phase_name(int(teacher._phase[0])))
    assert "rise" not in phases and "close" not in phases  # never let go, never re-grasped
    assert info["is_success"] == 1.0


def test_rake_fingertips_match_the_push_teacher_geometry():
    env = gym.make("tbc/HandPush-v0")
    teacher = HandPushTeacher(env)
    obs, _ = env.reset(seed=0)
    for _ in range(15):
        obs, *_ = env.step(np.r_[teacher.rake_hand, 0.0, 0.0, 0.0])
    u = env.unwrapped
    forearm = u.robot.forearm_pos(u.data)
    for k, f in enumerate(("ff", "mf", "rf", "lf")):
        g = mujoco.mj_name2id(u.model, mujoco.mjtObj.mjOBJ_GEOM, f"robot0:C_{f}distal")
        np.testing.assert_allclose(u.data.geom_xpos[g][:2] - forearm[:2], teacher.fingers[k], atol=0.005)
    # the fingertips reach tip_depth below the forearm: lower than every other part of the hand
    names = [mujoco.mj_id2name(u.model, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(u.model.ngeom)]
    distal = [g for g, n in enumerate(names) if n.endswith("distal") and not n.startswith("robot0:C_th")]
    others = [
        g for g, n in enumerate(names) if n.startswith("robot0:C_") and g not in distal and "middle" not in n
    ]
    tip = min(u.data.geom_xpos[g][2] - u.model.geom_rbound[g] for g in distal)
    assert abs(forearm[2] - tip - teacher.tip_depth) < 0.01
    rest = min(u.data.geom_xpos[g][2] for g in others if "forearm" not in names[g])
    assert rest > tip + 0.05


def test_pusher_point_is_the_leading_fingertip_at_tip_depth():
    env = gym.make("tbc/HandPush-v0")
    teacher = HandPushTeacher(env)
    obs, _ = env.reset(seed=1)
    o, goal = obs["observation"], obs["desired_goal"]
    forearm, obj = o[0:3], o[63:66]
    point = teacher.pusher_point(o, goal)
    d = (goal - obj)[:2] / np.linalg.norm((goal - obj)[:2])
    finger, _ = teacher._pusher(d)
    np.testing.assert_allclose(point, np.r_[forearm[:2] + finger, forearm[2] - teacher.tip_depth])
    # pushing along +x the middle fingers lead: the point lies behind (in x) and below the grasp site
    along_x = teacher.pusher_point(o, np.r_[obj[:2] + [0.1, 0.0], obj[2]])
    grip = env.unwrapped.robot.grip_pos(env.unwrapped.data)
    assert along_x[0] < grip[0] - 0.02 and along_x[2] < grip[2] - 0.03
