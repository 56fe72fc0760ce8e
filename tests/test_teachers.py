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


def test_via_points_are_shared_by_twin_teachers_and_keep_the_task_solvable():
    fetch = gym.make("tbc/FetchPickAndPlace-v0")
    yumi = gym.make("tbc/YumiConstrainedPickAndPlace-v0")
    tf, ty = make_teacher(fetch, seed=4, via_prob=0.5), make_teacher(yumi, seed=4, via_prob=0.5)
    visited, solved, offsets = 0, 0, []
    for ep in range(8):
        obs_f, _ = fetch.reset(seed=ep)
        obs_y, _ = yumi.reset(seed=ep)
        tf.act(obs_f, first=True)
        ty.act(obs_y, first=True)
        assert bool(tf._memory["via_on"][0]) == bool(ty._memory["via_on"][0])
        np.testing.assert_array_equal(tf._memory["via"][0], ty._memory["via"][0])
        offsets.append(tf._memory["via"][0].copy())
        on = bool(tf._memory["via_on"][0])
        phases = set()
        for _ in range(49):
            obs_f, r, *_ = fetch.step(tf.act(obs_f))
            phases.add(tf.phase_name(int(tf._phase[0])))
        visited += on
        if on:
            assert phases & {"via_above", "via_lower"}, phases
            solved += r == 0.0
        else:
            assert not phases & {"via_above", "via_lower"}
    assert 0 < visited < 8  # via_prob 0.5 over 8 episodes
    assert solved >= visited - 1
    d = np.linalg.norm(np.array(offsets)[:, :2], axis=1)
    lo, hi = FetchPickAndPlaceTeacher.via_distance
    assert np.all((d >= lo - 1e-9) & (d <= hi + 1e-9))


def test_hand_via_points_match_the_twin_yumi_and_put_the_rake_fingertip_on_them():
    hand = gym.make("tbc/HandPickAndPlace-v0")
    yumi = gym.make("tbc/YumiConstrainedPickAndPlace-v0")
    th, ty = make_teacher(hand, seed=4, via_prob=1.0), make_teacher(yumi, seed=4, via_prob=1.0)
    for ep in range(3):
        obs, _ = hand.reset(seed=ep)
        th.act(obs, first=True)
        ty.act(yumi.reset(seed=ep)[0], first=True)
        np.testing.assert_array_equal(th._memory["via"][0], ty._memory["via"][0])  # the same table-frame offset
        lowest_err, phases = np.inf, []
        for _ in range(hand.spec.max_episode_steps):
            action = th.act(obs)
            phases.append(th.phase(0))
            if phases[-1] == "via_lower":
                forearm, obj = obs["observation"][0:3], obs["observation"][63:66]
                via = th.via_target(0, obj)
                d = (obj - via)[:2]
                finger, _ = th._pusher(d / np.linalg.norm(d))
                tip = forearm + np.r_[finger, -th.tip_depth]
                drop = th.half - th.tip_clearance
                lowest_err = min(lowest_err, float(np.linalg.norm(tip - (via - [0, 0, drop]))))
                np.testing.assert_allclose(action[:20], th.rake_hand)
            obs, r, *_ = hand.step(action)
        assert "via_above" in phases and "via_lower" in phases
        assert phases.index("via_lower") < phases.index("rise") < phases.index("carry")
        assert lowest_err < 0.02, lowest_err
        assert r == 0.0  # the Pick & Place is still done


def test_yumi_pusher_via_puts_the_leading_gripper_on_the_point():
    env = gym.make("tbc/YumiConstrainedPickAndPlace-v0")
    default, pusher = (make_teacher(env, seed=4, via_prob=1.0, via_body=b) for b in ("default", "pusher"))
    for ep in (0, 3):  # via offsets (0.046, 0.048) and (0.008, 0.062): a gripper leads both pushes
        closest = {}
        for name, teacher in (("default", default), ("pusher", pusher)):
            obs, _ = env.reset(seed=ep)
            teacher.act(obs, first=True)
            best = np.inf
            for _ in range(30):
                o = obs["observation"]
                if teacher.phase(0) == "via_lower":
                    via = teacher.via_target(0, o[18:21])
                    lead = pusher._leading_gripper(o[18:21] - via)
                    left, right = o[6:9], o[9:12]
                    gripper = left if lead[1] > 0 else right
                    best = min(best, float(np.linalg.norm((gripper - via)[:2])))
                obs, *_ = env.step(teacher.act(obs))
            closest[name] = best
        assert closest["pusher"] < 0.012 and closest["pusher"] < 0.5 * closest["default"], closest
    np.testing.assert_array_equal(pusher._leading_gripper(np.array([1.0, 0.0, 0.0])), np.zeros(3))  # along x: both
    np.testing.assert_allclose(pusher._leading_gripper(np.array([0.0, -1.0, 0.0])), [0.0, -pusher.squeeze_gap / 2, 0.0])


def test_via_prob_errors():
    with pytest.raises(ValueError, match="via_prob"):
        make_teacher(gym.make("tbc/FetchPickAndPlace-v0"), via_prob=1.5)
    with pytest.raises(ValueError, match="no via-point phase"):
        make_teacher(gym.make("tbc/FetchPush-v0"), via_prob=0.5)
    with pytest.raises(ValueError, match="via_body"):
        make_teacher(gym.make("tbc/FetchPickAndPlace-v0"), via_prob=0.5, via_body="elbow")


def test_touches_are_shared_by_twin_teachers_and_stop_at_each_robots_table():
    fetch = gym.make("tbc/FetchPickAndPlace-v0")
    yumi = gym.make("tbc/YumiConstrainedPickAndPlace-v0")
    tf, ty = make_teacher(fetch, seed=5, touch_prob=1.0), make_teacher(yumi, seed=5, touch_prob=1.0)
    for ep in range(3):
        obs_y, _ = yumi.reset(seed=100 + ep)
        obs_f, _ = fetch.reset(seed=100 + ep, options={"task": yumi.unwrapped.task.spec})
        tf.act(obs_f, first=True)
        ty.act(obs_y, first=True)
        point_f = tf._memory["touch_point"][0] - tf.top
        np.testing.assert_allclose(point_f, ty._memory["touch_point"][0] - ty.top, atol=1e-9)
        obj_xy = fetch.unwrapped.task.spec.object_pos[:2]
        assert np.linalg.norm(point_f[:2] - obj_xy) >= tf.touch_clearance - 1e-9
        assert np.all(np.abs(point_f[:2]) <= tf.touch_range + 1e-9)
        lowest, lowered = np.inf, 0
        for _ in range(49):
            obs_f, r, *_ = fetch.step(tf.act(obs_f))
            if tf.phase(0) == "via_lower":
                lowered += 1
                lowest = min(lowest, fetch.unwrapped.robot.grip_pos(fetch.unwrapped.data)[2] - tf.top[2])
        # the table stops the gripper above its target (1.5 cm under the table top); the task still gets done
        assert lowered >= tf.touch_dwell and 0.0 < lowest < 0.03, (lowered, lowest)
        assert r == 0.0


def test_touches_leave_the_via_points_of_a_seed_unchanged():
    env = gym.make("tbc/FetchPickAndPlace-v0")
    plain, touching = make_teacher(env, seed=7, via_prob=0.5), make_teacher(env, seed=7, via_prob=0.5, touch_prob=0.5)
    touched = 0
    for ep in range(8):
        obs, _ = env.reset(seed=ep)
        plain.act(obs, first=True)
        touching.act(obs, first=True)
        if touching._memory["touch_on"][0]:
            touched += 1
            assert touching.via_target(0, obs["observation"][3:6])[2] < touching.top[2]  # a table point
        else:
            np.testing.assert_array_equal(plain._memory["via"][0], touching._memory["via"][0])
            assert plain._memory["via_on"][0] == touching._memory["via_on"][0]
    assert 0 < touched < 8
    with pytest.raises(ValueError, match="touch_prob"):
        make_teacher(env, touch_prob=2.0)
    with pytest.raises(ValueError, match="no touch phase"):
        make_teacher(gym.make("tbc/FetchPush-v0"), touch_prob=0.5)
    with pytest.raises(ValueError, match="no touch phase"):
        make_teacher(gym.make("tbc/HandPickAndPlace-v0"), touch_prob=0.5)


@pytest.mark.parametrize("env_id", ["tbc/FetchPickAndPlaceButton-v0", "tbc/YumiConstrainedPickAndPlaceButton-v0"])
def test_press_dwell_keeps_pressing_after_the_object_appeared(env_id):
    env = gym.make(env_id)
    pressing_after = {}
    for dwell in (0, 4):
        teacher = make_teacher(env, press_dwell=dwell)
        obs, _ = env.reset(seed=3)
        n = 0
        for t in range(80):
            obs, r, *_ = env.step(teacher.act(obs, first=t == 0))
            n += env.unwrapped.task.pressed and teacher.phase(0) == "press"
        pressing_after[dwell] = n
    # the step that pressed still shows the press phase; with a dwell, four more follow it
    assert pressing_after[0] == 1 and pressing_after[4] == 5, pressing_after
    with pytest.raises(ValueError, match="press_dwell"):
        make_teacher(env, press_dwell=-1)


def test_press_lift_leaves_the_button_upwards_with_closed_fingers():
    env = gym.make("tbc/FetchPickAndPlaceButton-v0")
    teacher = make_teacher(env, press_dwell=2, press_lift=0.1)
    u = env.unwrapped
    obs, _ = env.reset(seed=3)
    first_rise = None
    for t in range(80):
        action = teacher.act(obs, first=t == 0)
        if u.task.pressed and teacher.phase(0) == "press":
            assert action[3] < 0  # fingers stay closed while lifting
        if teacher.phase(0) != "press" and first_rise is None:
            first_rise = u.robot.grip_pos(u.data)[2] - teacher.top[2]
        obs, r, *_ = env.step(action)
    assert first_rise is not None and first_rise >= 0.09, first_rise
    assert r == 0.0  # and the Pick & Place still gets done
    with pytest.raises(ValueError, match="press_lift"):
        make_teacher(env, press_lift=0.5)
    with pytest.raises(ValueError, match="no lift after the press"):
        make_teacher(gym.make("tbc/YumiConstrainedPickAndPlaceButton-v0"), press_lift=0.1)
