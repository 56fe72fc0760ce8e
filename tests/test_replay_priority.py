"""Episode-prioritised HER replay: ProportionalSampler, GoalMotionPriority, make_her_buffer(priority=)."""

from __future__ import annotations

import io

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, ReplayBuffer

from tbc.replay import (
    EpisodeHERReplayBuffer,
    EpisodeWriter,
    GoalRewardFn,
    make_her_buffer,
    sparse_goal_reward,
)
from tbc.replay_priority import GoalMotionPriority, ProportionalSampler

torch.set_num_threads(1)

T = 10


def _episode(e: int, motion: float) -> TensorDict:
    """Episode ``e``: its achieved goal walks ``motion`` along x (0: never moves); ids in the observation."""
    ag = torch.zeros(T + 1, 3)
    ag[:, 0] = torch.linspace(0, motion, T + 1)
    ag[:, 1] = 100.0 * e  # goals of different episodes are far apart
    obs = torch.stack([torch.full((T,), float(e)), torch.arange(T, dtype=torch.float32)], -1)
    goal = torch.full((T, 3), -50.0)
    return TensorDict({
        "observation": obs, "desired_goal": goal, "achieved_goal": ag[:-1], "action": torch.zeros(T, 1),
        "next": {"observation": obs.clone(), "desired_goal": goal.clone(), "achieved_goal": ag[1:],
                 "reward": -torch.ones(T, 1), "done": (torch.arange(T) == T - 1).unsqueeze(-1)}}, [T])


def test_goal_motion_priority_per_episode():
    data = torch.cat([_episode(0, 0.0), _episode(1, 0.03), _episode(2, 0.5)], 0)
    prio = GoalMotionPriority(clip=0.1)(data)
    assert prio.shape == (3 * T,)
    expected = torch.tensor([0.01, 0.01 + 0.03, 0.01 + 0.1]).repeat_interleave(T)
    torch.testing.assert_close(prio, expected)
    assert torch.equal(GoalMotionPriority(0.2, floor=1.0)(_episode(0, 0.0)), torch.ones(T))


@pytest.mark.parametrize("kwargs", [{"clip": 0}, {"clip": -1.0}, {"clip": True}, {"floor": 0.0}])
def test_goal_motion_priority_validation(kwargs):
    with pytest.raises(ValueError):
        GoalMotionPriority(**kwargs)


def _lift_episode(e: int, dz: float) -> TensorDict:
    """Episode ``e`` whose achieved goal rises by ``dz`` (z, component 2) and nothing else."""
    ep = _episode(e, 0.0)
    for key in ("achieved_goal", ("next", "achieved_goal")):
        ag = ep.get(key).clone()
        ag[:, 2] = torch.linspace(0, dz, T + 1)[:-1] if key == "achieved_goal" else torch.linspace(0, dz, T + 1)[1:]
        ep.set(key, ag)
    return ep


def test_goal_motion_axis_weights_favour_lifts():
    data = torch.cat([_episode(0, 0.04), _lift_episode(1, 0.04)], 0)
    plain = GoalMotionPriority(clip=0.5)(data)
    torch.testing.assert_close(plain[:T], plain[T:])  # the same path length either way
    weighted = GoalMotionPriority(clip=0.5, axis_weights=(1, 1, 3))(data)
    torch.testing.assert_close(weighted[:T], torch.full((T,), 0.05 + 0.04))
    torch.testing.assert_close(weighted[T:], torch.full((T,), 0.05 + 0.12))
    assert "axis_weights=(1.0, 1.0, 3.0)" in repr(GoalMotionPriority(axis_weights=[1, 1, 3]))


@pytest.mark.parametrize("weights, err", [((1, -1, 1), ValueError), ((0, 0, 0), ValueError),
                                          ((1, float("nan"), 1), ValueError), ((), TypeError),
                                          ("113", TypeError), ((1, True, 1), TypeError), (3, TypeError)])
def test_goal_motion_axis_weights_validation(weights, err):
    with pytest.raises(err, match="axis_weights"):
        GoalMotionPriority(axis_weights=weights)


def test_goal_motion_axis_weights_must_match_the_goal():
    with pytest.raises(ValueError, match="axis_weights has 2 entries, the goal 3"):
        GoalMotionPriority(axis_weights=(1, 1))(_episode(0, 0.1))


def test_make_her_buffer_motion_axis_weights():
    rb = make_her_buffer(sparse_goal_reward, 10 * T, 4, priority="goal_motion", motion_clip=0.4,
                         motion_axis_weights=(1, 1, 3), motion_floor=0.01)
    assert rb.priority_fn.axis_weights == (1.0, 1.0, 3.0)
    assert (rb.priority_fn.clip, rb.priority_fn.floor) == (0.4, 0.01)
    assert make_her_buffer(sparse_goal_reward, 10, 2, priority="goal_motion", motion_clip=0.4).priority_fn.floor \
        == pytest.approx(0.04)
    with pytest.raises(ValueError, match="need priority='goal_motion'"):
        make_her_buffer(sparse_goal_reward, 10, 2, motion_axis_weights=(1, 1, 3))
    with pytest.raises(ValueError, match="need priority='goal_motion'"):
        make_her_buffer(sparse_goal_reward, 10, 2, motion_floor=0.01)


def test_goal_motion_priority_needs_its_keys():
    with pytest.raises(ValueError, match="achieved_goal"):
        GoalMotionPriority()(TensorDict({"x": torch.zeros(4)}, [4]))


def test_sampler_draws_in_proportion_and_never_zero():
    torch.manual_seed(0)
    rb = ReplayBuffer(storage=LazyTensorStorage(8), sampler=ProportionalSampler(8), batch_size=40_000)
    index = rb.extend(torch.arange(4))
    rb.update_priority(index, torch.tensor([0.0, 1.0, 2.0, 5.0]))
    counts = torch.bincount(rb.sample(), minlength=4).double() / 40_000
    assert counts[0] == 0
    torch.testing.assert_close(counts[1:], torch.tensor([1 / 8, 2 / 8, 5 / 8], dtype=torch.float64), atol=0.01, rtol=0)
    rb.extend(torch.arange(4, 6))  # new rows start at priority 1 and are drawn
    assert set(rb.sample().tolist()) == {1, 2, 3, 4, 5}


def test_sampler_validation_and_state():
    with pytest.raises(ValueError):
        ProportionalSampler(0)
    sampler = ProportionalSampler(4)
    with pytest.raises(ValueError, match="finite"):
        sampler.update_priority(torch.tensor([0]), torch.tensor([float("nan")]))
    with pytest.raises(ValueError, match="priorities for"):
        sampler.update_priority(torch.tensor([0, 1]), torch.tensor([1.0, 2.0, 3.0]))
    sampler.update_priority(torch.tensor([0, 1]), torch.tensor([1.0, 2.0]))
    other = ProportionalSampler(4)
    other.load_state_dict(sampler.state_dict())
    assert torch.equal(other.state_dict()["priority"], sampler.state_dict()["priority"])
    with pytest.raises(ValueError, match="shape"):
        ProportionalSampler(5).load_state_dict(sampler.state_dict())
    # only the written rows' priorities are saved; the older full-length state loads too
    big = ProportionalSampler(1_000_000)
    big.update_priority(torch.tensor([0, 2]), torch.tensor([1.0, 3.0]))
    state = big.state_dict()
    assert state["priority"].tolist() == [1.0, 0.0, 3.0] and state["capacity"] == 1_000_000
    for saved in (state, {"priority": big._priority.clone()}):
        back = ProportionalSampler(1_000_000)
        back.load_state_dict(saved)
        assert torch.equal(back._priority, big._priority)
    assert ProportionalSampler(3).state_dict()["priority"].numel() == 0


def test_goal_motion_buffer_favours_moving_episodes_and_relabels_within_episode():
    torch.manual_seed(0)
    rb = make_her_buffer(sparse_goal_reward, 10_000, 4096, her_ratio=0.8, priority="goal_motion")
    writer = EpisodeWriter(rb, traj_key=None)
    episodes = [_episode(e, 0.2 if e % 10 == 0 else 0.0) for e in range(50)]  # 5 of 50 move
    writer.extend(torch.stack(episodes, 0).reshape(-1).unsqueeze(0))
    batch = rb.sample()
    moved = (batch["observation"][:, 0] % 10 == 0).double().mean()
    expected = 5 * 0.11 / (5 * 0.11 + 45 * 0.01)  # priorities 0.01 + min(0.2, 0.1) and 0.01
    assert abs(float(moved) - expected) < 0.03
    relabelled = batch["desired_goal"][:, 0] > -40
    assert int(relabelled.sum()) == int(4096 * 0.8)
    ep = batch["observation"][:, 0]
    assert torch.equal(batch["desired_goal"][relabelled, 1], 100.0 * ep[relabelled]), "goal from another episode"
    expected_reward = sparse_goal_reward(batch["next", "achieved_goal"], batch["desired_goal"]).unsqueeze(-1)
    assert torch.equal(batch["next", "reward"], expected_reward)
    uniform = make_her_buffer(sparse_goal_reward, 10_000, 4096)
    EpisodeWriter(uniform, traj_key=None).extend(torch.stack(episodes, 0).reshape(-1).unsqueeze(0))
    assert abs(float((uniform.sample()["observation"][:, 0] % 10 == 0).double().mean()) - 0.1) < 0.03


def test_goal_motion_buffer_state_round_trip():
    rb = make_her_buffer(sparse_goal_reward, 1000, 64, priority="goal_motion")
    for e in range(20):
        rb.extend(_episode(e, 0.05 * (e % 3)))
    buf = io.BytesIO()
    torch.save(rb.state_dict(), buf)
    buf.seek(0)
    again = make_her_buffer(sparse_goal_reward, 1000, 64, priority="goal_motion")
    again.load_state_dict(torch.load(buf, weights_only=False))
    torch.manual_seed(3)
    first = rb.sample()
    torch.manual_seed(3)
    second = again.sample()
    assert torch.equal(first["observation"], second["observation"])
    assert torch.equal(first["desired_goal"], second["desired_goal"])


def test_priority_options_validation():
    with pytest.raises(ValueError, match="priority"):
        make_her_buffer(sparse_goal_reward, 10, 2, priority="td_error")
    with pytest.raises(ValueError, match="sampler"):
        make_her_buffer(sparse_goal_reward, 10, 2, priority="goal_motion", sampler=ProportionalSampler(10))
    with pytest.raises(ValueError, match="clip"):
        make_her_buffer(sparse_goal_reward, 10, 2, priority="goal_motion", motion_clip=0.0)
    with pytest.raises(ValueError, match="ProportionalSampler"):
        EpisodeHERReplayBuffer(GoalRewardFn(), storage=LazyTensorStorage(10), priority_fn=GoalMotionPriority())
    with pytest.raises(TypeError, match="callable"):
        EpisodeHERReplayBuffer(GoalRewardFn(), storage=LazyTensorStorage(10), priority_fn=3,
                               sampler=ProportionalSampler(10))
