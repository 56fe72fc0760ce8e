"""Scripted YuMi teachers: success on fixed seeds, batched TorchRL use, phase resets."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import teacher_success

import tbc.envs
from tbc.envs import make_env
from tbc.teachers import YumiConstrainedTeacher, YumiFullTeacher, make_teacher

YUMI_IDS = [i for i in tbc.envs.ENV_IDS if i.startswith("tbc/Yumi")]


def test_every_yumi_id_has_a_teacher():
    for env_id in YUMI_IDS:
        env = gym.make(env_id)
        expected = YumiFullTeacher if env_id.startswith("tbc/YumiPush") or env_id.startswith("tbc/YumiPick") else YumiConstrainedTeacher
        assert type(make_teacher(env)) is expected, env_id


@pytest.mark.parametrize("env_id", YUMI_IDS)
def test_yumi_teacher_succeeds_on_fixed_seeds(env_id):
    assert teacher_success(env_id, range(20)) >= 0.8


def test_teacher_as_torchrl_policy_resets_phase_per_episode():
    env = make_env("tbc/YumiConstrainedPickAndPlace-v0")
    teacher = make_teacher(env.base_env._env)
    env.set_seed(0)
    with torch.no_grad():
        td = env.rollout(100, teacher, break_when_any_done=False)  # two episodes, auto-reset
    starts = (td["step_count"].squeeze(-1) == 0).nonzero().squeeze(-1).tolist()
    assert starts == [0, 50]
    assert teacher.phase_name(td["teacher_phase"][49].item()) == "hold"
    assert teacher.phase_name(td["teacher_phase"][51].item()) == "approach"
    assert td["next", "is_success"].reshape(-1)[[49, 99]].tolist() == [1.0, 1.0]


@pytest.mark.parametrize("env_id", ["tbc/YumiConstrainedPush-v0", "tbc/YumiPickAndPlace-v0"])
def test_teacher_batched_matches_single(env_id):
    env = gym.make(env_id)
    obs = [env.reset(seed=s)[0] for s in (1, 2, 3)]
    batch = {k: np.stack([o[k] for o in obs]) for k in obs[0]}
    a_batch = make_teacher(env).act(batch, first=True)
    a_single = np.stack([make_teacher(env).act(o, first=True) for o in obs])
    np.testing.assert_allclose(a_batch, a_single)
    assert a_batch.shape == (3, env.action_space.shape[0])
    assert np.all(np.abs(a_batch) <= 1.0)


def test_full_teacher_follows_the_constrained_plan():
    """The same phase machine through joint deltas and the IK: same phases, the object held the same way."""
    ce, fe = gym.make("tbc/YumiConstrainedPickAndPlace-v0"), gym.make("tbc/YumiPickAndPlace-v0")
    co, _ = ce.reset(seed=4)
    fo, _ = fe.reset(seed=4, options={"task": ce.unwrapped.task_spec})
    d0 = np.linalg.norm(co["achieved_goal"] - co["desired_goal"])
    ct, ft = make_teacher(ce), make_teacher(fe)
    c_phases, f_phases = [], []
    for t in range(25):
        co, *_ = ce.step(ct.act(co, first=t == 0))
        fo, *_ = fe.step(ft.act(fo, first=t == 0))
        c_phases.append(ct.phase_name(int(ct._phase[0])))
        f_phases.append(ft.phase_name(int(ft._phase[0])))
    assert list(dict.fromkeys(c_phases))[:3] == list(dict.fromkeys(f_phases))[:3] == ["approach", "squeeze", "carry"]
    assert np.linalg.norm(co["observation"][24:27]) < 0.01  # object at the grasp centre
    assert np.linalg.norm(fo["observation"][44:47]) < 0.01
    for o in (co, fo):  # both carried it most of the way
        assert np.linalg.norm(o["achieved_goal"] - o["desired_goal"]) < 0.3 * d0
