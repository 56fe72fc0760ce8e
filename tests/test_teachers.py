"""Scripted teachers: success on fixed seeds, batched TorchRL use, phase resets."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import teacher_success

import tbc.envs  # noqa: F401
from tbc.envs import make_env
from tbc.teachers import FetchPickAndPlaceTeacher, make_teacher

FETCH_IDS = [i for i in tbc.envs.ENV_IDS if i.startswith("tbc/Fetch")]


@pytest.mark.parametrize("env_id", FETCH_IDS)
def test_fetch_teacher_succeeds_on_fixed_seeds(env_id):
    assert teacher_success(env_id, range(20)) >= 0.8


def test_teacher_as_torchrl_policy_resets_phase_per_episode():
    env = make_env("tbc/FetchPickAndPlace-v0")
    teacher = make_teacher(env.base_env._env)
    env.set_seed(0)
    with torch.no_grad():
        td = env.rollout(120, teacher, break_when_any_done=False)  # 2.4 episodes, auto-reset
    phases = td["teacher_phase"]
    starts = (td["step_count"].squeeze(-1) == 0).nonzero().squeeze(-1).tolist()
    assert starts == [0, 50, 100]
    assert all(phases[s].item() == 0 or teacher.phase_name(phases[s].item()) != "hold" for s in starts)
    success_at_end = td["next", "is_success"].reshape(-1)[[49, 99]]
    assert success_at_end.tolist() == [1.0, 1.0]


def test_teacher_batched_matches_single():
    env = gym.make("tbc/FetchPush-v0")
    obs = [env.reset(seed=s)[0] for s in (1, 2, 3)]
    batch = {k: np.stack([o[k] for o in obs]) for k in obs[0]}
    t_batch, t_single = make_teacher(env), make_teacher(env)
    a_batch = t_batch.act(batch, first=True)
    a_single = np.stack([make_teacher(env).act(o, first=True) for o in obs])
    np.testing.assert_allclose(a_batch, a_single)
    assert a_batch.shape == (3, 4) and t_single is not t_batch


def test_make_teacher_errors_and_noise():
    class Fake:
        class robot:  # noqa: N801
            name = "Nobody"

        class task:  # noqa: N801
            name = "Push"

    with pytest.raises(ValueError, match="no scripted teacher"):
        make_teacher(Fake())
    with pytest.raises(ValueError, match="noise"):
        FetchPickAndPlaceTeacher(gym.make("tbc/FetchPickAndPlace-v0"), noise=-1)
