"""Tests of tbc.replay: HER relabelling semantics, episode-safe writing, rewards."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from tbc.replay import (
    EpisodeHERReplayBuffer,
    EpisodeWriter,
    GoalRewardFn,
    from_compute_reward,
    make_her_buffer,
    sample_with_demos,
    sparse_goal_reward,
)

torch.set_num_threads(1)

FAR = 10000.0  # original desired goals are (episode id + FAR, 0): never achieved, reward -1


def _env_stream(env: int, n_steps: int, lengths: list[int], first_id: int) -> TensorDict:
    """``n_steps`` consecutive steps of one fake env; episode e of it gets id ``first_id + e``.

    observation = (episode id, t), achieved_goal = (id, t), next achieved_goal = (id, t + 1).
    """
    ep_ids, ts, ends = [], [], []
    e = 0
    while len(ts) < n_steps:
        length = lengths[e % len(lengths)]
        ep_ids += [first_id + e] * length
        ts += list(range(length))
        ends += [t == length - 1 for t in range(length)]
        e += 1
    ep = torch.tensor(ep_ids[:n_steps], dtype=torch.float32)
    t = torch.tensor(ts[:n_steps], dtype=torch.float32)
    done = torch.tensor(ends[:n_steps]).unsqueeze(-1)
    ag = torch.stack([ep, t], -1)
    nag = torch.stack([ep, t + 1], -1)
    goal = torch.stack([ep + FAR, torch.zeros_like(ep)], -1)
    return TensorDict(
        {
            "observation": ag.clone(),
            "achieved_goal": ag,
            "desired_goal": goal,
            "action": torch.zeros(n_steps, 2),
            "collector": {"traj_ids": ep.long()},
            "next": {
                "observation": nag.clone(),
                "achieved_goal": nag,
                "desired_goal": goal.clone(),
                "reward": sparse_goal_reward(nag, goal).unsqueeze(-1),
                "done": done,
                "truncated": done.clone(),
                "terminated": torch.zeros_like(done),
            },
        },
        [n_steps],
    )


def _collector_batches(n_envs=4, frames=8, n_batches=12, traj_ids=True):
    """Batches ``[n_envs, frames]`` of envs with episode lengths 5, 7, 9, 11, cut mid-episode."""
    streams = [
        _env_stream(i, frames * n_batches, [5 + 2 * i, 6 + i], first_id=100 * i) for i in range(n_envs)
    ]
    full = torch.stack(streams, 0)
    if not traj_ids:
        full = full.exclude(("collector", "traj_ids"))
    return [full[:, k * frames:(k + 1) * frames] for k in range(n_batches)]


def _episode_lengths(data: TensorDict) -> dict[int, int]:
    lengths: dict[int, int] = {}
    for ep, t in zip(data["observation"][:, 0].tolist(), data["observation"][:, 1].tolist(), strict=True):
        lengths[int(ep)] = max(lengths.get(int(ep), 0), int(t) + 1)
    return lengths


def _check_relabelled(batch: TensorDict, lengths: dict[int, int] | None = None, strategy="future"):
    relabelled = batch["desired_goal"][:, 0] < FAR / 2
    ep, t = batch["observation"][:, 0], batch["observation"][:, 1]
    g_ep, g_t = batch["desired_goal"][:, 0], batch["desired_goal"][:, 1]
    r = relabelled
    assert torch.equal(g_ep[r], ep[r]), "a relabelled goal came from another episode"
    assert torch.equal(batch["next", "desired_goal"][r], batch["desired_goal"][r])
    expected_reward = sparse_goal_reward(batch["next", "achieved_goal"], batch["desired_goal"]).unsqueeze(-1)
    assert torch.equal(batch["next", "reward"], expected_reward)
    if strategy == "future":
        assert bool((g_t[r] >= t[r] + 1).all()), "future goal before the transition's next state"
    if lengths is not None:
        ends = torch.tensor([lengths[int(e)] for e in ep[r].tolist()], dtype=g_t.dtype)
        assert bool((g_t[r] <= ends).all())
        if strategy == "final":
            assert torch.equal(g_t[r], ends)
    return relabelled


def _tail(storage: TensorDict) -> tuple[int, int, int]:
    """(episode id, first storage index, last t) of the episode piece at the end of the storage."""
    ep = storage["observation"][:, 0]
    tail_ep = ep[-1]
    start = len(ep) - 1
    while start > 0 and ep[start - 1] == tail_ep:
        start -= 1
    return int(tail_ep), start, int(storage["observation"][-1, 1])


def test_four_envs_relabel_within_episode_only():
    torch.manual_seed(0)
    rb = make_her_buffer(sparse_goal_reward, 10_000, 256, her_ratio=0.8)
    writer = EpisodeWriter(rb)
    for batch in _collector_batches():
        writer.extend(batch)
    stored = rb[:]
    lengths = _episode_lengths(stored)
    # every stored episode is complete and contiguous
    ep = stored["observation"][:, 0]
    changes = (ep[1:] != ep[:-1]).nonzero().squeeze(-1)
    assert torch.equal(stored["next", "done"].squeeze(-1).nonzero().squeeze(-1), torch.cat([changes, torch.tensor([len(ep) - 1])]))
    assert stored["observation"][0, 1] == 0 and bool((stored["observation"][changes + 1, 1] == 0).all())
    seen_t1 = seen_final = 0
    for _ in range(20):
        batch = rb.sample()
        relabelled = _check_relabelled(batch, lengths)
        assert int(relabelled.sum()) == int(256 * 0.8)
        g_t, t = batch["desired_goal"][:, 1], batch["observation"][:, 1]
        seen_t1 += int((relabelled & (g_t == t + 1)).sum())
        ends = torch.tensor([lengths[int(e)] for e in batch["observation"][:, 0].tolist()])
        seen_final += int((relabelled & (g_t == ends)).sum())
        # the rows picked at offset 0 got the reward of reaching their own next achieved goal
        zero = relabelled & (g_t == t + 1)
        assert bool((batch["next", "reward"][zero] == 0).all())
    assert seen_t1 > 0 and seen_final > 0  # "future" may pick the current transition and the last one


@pytest.mark.parametrize("traj_ids", [True, False])
def test_writer_groups_by_traj_id_or_row(traj_ids):
    batches = _collector_batches(n_envs=4, frames=8, n_batches=6, traj_ids=traj_ids)
    rb = make_her_buffer(sparse_goal_reward, 1000, 64)
    writer = EpisodeWriter(rb)
    written = sum(writer.extend(b) for b in batches)
    assert written + writer.pending_frames == 4 * 8 * 6
    assert written == len(rb)
    stored = rb[:]
    ep, t = stored["observation"][:, 0], stored["observation"][:, 1]
    same = ep[1:] == ep[:-1]
    assert bool((t[1:][same] == t[:-1][same] + 1).all())  # steps of an episode are in order
    assert writer.flush() > 0 and writer.pending_frames == 0
    assert bool(rb[:]["next", "done"][-1])


def test_writer_handles_interleaved_workers_with_traj_ids():
    """MultiAsyncCollector-like: batches alternate between two workers of two envs each."""
    worker_a = _collector_batches(n_envs=2, frames=6, n_batches=6)
    worker_b = [b.apply(lambda x: x) for b in _collector_batches(n_envs=2, frames=6, n_batches=6)]
    for b in worker_b:  # other episode ids
        for key in ("observation", "achieved_goal", "desired_goal"):
            b[key][..., 0] += 500
            b["next", key][..., 0] += 500
        b["collector", "traj_ids"] += 500
    rb = make_her_buffer(sparse_goal_reward, 5000, 256)
    writer = EpisodeWriter(rb)
    for a, b in zip(worker_a, worker_b, strict=True):
        writer.extend(a)
        writer.extend(b)
    lengths = _episode_lengths(rb[:])
    for _ in range(5):
        _check_relabelled(rb.sample(), lengths)


def test_naive_extend_mixes_episodes():
    """The trap the writer avoids: reshape(-1) of [n_envs, T] batches interleaves episodes."""
    torch.manual_seed(0)
    rb = make_her_buffer(sparse_goal_reward, 10_000, 512, her_ratio=1.0)
    for batch in _collector_batches():
        rb.extend(batch.reshape(-1))
    batch = rb.sample()
    assert (batch["desired_goal"][:, 0] != batch["observation"][:, 0]).float().mean() > 0.05


@pytest.mark.parametrize("strategy", ["future", "final", "episode"])
def test_wrap_around_keeps_episodes(strategy):
    torch.manual_seed(0)
    capacity = 53
    rb = make_her_buffer(sparse_goal_reward, capacity, 512, her_ratio=1.0, strategy=strategy)
    writer = EpisodeWriter(rb)
    for batch in _collector_batches(n_envs=4, frames=8, n_batches=10):
        writer.extend(batch)
    storage = rb[:]
    assert len(rb) == capacity and not bool(storage["next", "done"][-1])  # an episode spans the end
    lengths = _episode_lengths(storage)  # of the kept part; the newest part (the ends) is never lost
    true_lengths = {}
    for b in _collector_batches(n_envs=4, frames=8, n_batches=10):
        true_lengths.update(_episode_lengths(b.reshape(-1)))
    lengths = {e: true_lengths[e] for e in lengths}
    tail_ep, tail_start, tail_max_t = _tail(storage)
    assert storage["observation"][0, 0] == tail_ep  # ... and continues at index 0
    beyond = 0
    for _ in range(10):
        batch = rb.sample()
        _check_relabelled(batch, lengths, strategy=strategy)
        in_tail = batch["index"] >= tail_start
        assert bool((batch["observation"][in_tail, 0] == tail_ep).all())
        beyond += int((in_tail & (batch["desired_goal"][:, 1] > tail_max_t + 1)).sum())
    assert beyond > 0  # the wrapping episode's goals come from its part at the start of the storage


def test_parent_class_cuts_wrapping_episode():
    """Documents why EpisodeHERReplayBuffer exists: the parent gives the wrap's tail no future."""
    from torchrl.data import HERReplayBuffer, LazyTensorStorage

    torch.manual_seed(0)
    rb = HERReplayBuffer(GoalRewardFn(), storage=LazyTensorStorage(53), batch_size=512, her_ratio=1.0,
                         achieved_goal_key=("next", "achieved_goal"))
    writer = EpisodeWriter(rb)
    for batch in _collector_batches(n_envs=4, frames=8, n_batches=10):
        writer.extend(batch)
    storage = rb[:]
    _, tail_start, tail_max_t = _tail(storage)
    batch = rb.sample()
    in_tail = batch["index"] >= tail_start
    assert in_tail.any()
    assert not bool((batch["desired_goal"][in_tail, 1] > tail_max_t + 1).any())
    assert isinstance(make_her_buffer(sparse_goal_reward, 10, 2), EpisodeHERReplayBuffer)


def test_memmap_storage(tmp_path):
    rb = make_her_buffer(sparse_goal_reward, 500, 32, storage="memmap", scratch_dir=tmp_path)
    writer = EpisodeWriter(rb)
    for batch in _collector_batches(n_envs=2, frames=8, n_batches=4):
        writer.extend(batch)
    lengths = _episode_lengths(rb[:])
    _check_relabelled(rb.sample(), lengths)
    assert any(tmp_path.rglob("*.memmap"))


@pytest.mark.parametrize("storage", ["lazy", "memmap"])
def test_state_dict_keeps_only_the_written_rows_until_full(tmp_path, storage):
    import io

    def fill(rb, n_batches):
        writer = EpisodeWriter(rb)
        for batch in _collector_batches(n_envs=2, frames=8, n_batches=n_batches):
            writer.extend(batch)

    kw = {"storage": storage, "scratch_dir": tmp_path / "a"} if storage == "memmap" else {}
    rb = make_her_buffer(sparse_goal_reward, 100_000, 64, **kw)
    fill(rb, 4)
    n = len(rb)
    state = rb.state_dict()
    assert {v.shape[0] for v in state["_storage"]["_storage"].values()} == {n}
    size = io.BytesIO()
    torch.save(state, size)
    assert size.tell() < 100 * n * 40 * 4  # about n rows of ~30 floats, not 100 000 rows

    kw = {"storage": storage, "scratch_dir": tmp_path / "b"} if storage == "memmap" else {}
    back = make_her_buffer(sparse_goal_reward, 100_000, 64, **kw)
    back.load_state_dict(torch.load(io.BytesIO(size.getvalue()), weights_only=False))
    assert len(back) == n and back._storage.max_size == 100_000
    assert (back[:] == rb[:]).all()
    torch.manual_seed(3)
    a = rb.sample()
    torch.manual_seed(3)
    b = back.sample()
    assert (a == b).all()
    fill(back, 2)  # writing goes on after the loaded rows, into the padded capacity
    assert len(back) > n and (back[:n] == rb[:]).all()

    with pytest.raises(ValueError, match="capacity 100000, this buffer's 500"):
        make_her_buffer(sparse_goal_reward, 500, 64).load_state_dict(state)

    full = make_her_buffer(sparse_goal_reward, 53, 64)  # a full storage is saved whole, as torchrl saves it
    fill(full, 10)
    full_state = full.state_dict()
    assert len(full) == 53 and {v.shape[0] for v in full_state["_storage"]["_storage"].values()} == {53}
    again = make_her_buffer(sparse_goal_reward, 53, 64)
    again.load_state_dict(full_state)
    assert (again[:] == full[:]).all()


def test_sparse_reward_matches_numpy_compute_reward():
    def compute_reward(achieved_goal, desired_goal, info):
        d = np.linalg.norm(achieved_goal - desired_goal, axis=-1)
        return -(d >= 0.05).astype(np.float32)

    g = torch.Generator().manual_seed(0)
    a = torch.rand(4, 50, 3, generator=g) * 0.1
    d = torch.rand(4, 50, 3, generator=g) * 0.1
    ours = sparse_goal_reward(a, d)
    assert ours.shape == (4, 50) and set(ours.unique().tolist()) == {-1.0, 0.0}
    assert torch.equal(ours, from_compute_reward(compute_reward)(a, d))
    assert torch.equal(sparse_goal_reward(a, d, threshold=1.0), torch.zeros(4, 50))
    td = TensorDict({"desired_goal": d[0], "next": {"achieved_goal": a[0]}}, [50])
    assert torch.equal(GoalRewardFn()(td), ours[0].unsqueeze(-1))


def test_sample_with_demos_marks_rows():
    rb = make_her_buffer(sparse_goal_reward, 1000, 12)
    demo = make_her_buffer(sparse_goal_reward, 1000, 4)
    EpisodeWriter(rb).extend(_collector_batches(n_envs=2, frames=10, n_batches=1)[0])
    EpisodeWriter(demo).extend(_collector_batches(n_envs=1, frames=10, n_batches=1)[0])
    batch = sample_with_demos(rb, demo, 12, 4)
    assert batch.shape == (16,)
    assert batch["is_demo"].tolist() == [False] * 12 + [True] * 4
    only_demo = sample_with_demos(rb, demo, 0, 4)
    assert bool(only_demo["is_demo"].all())
    with pytest.raises(ValueError):
        sample_with_demos(rb, demo, 0, 0)


class _EpisodeIdEnv(EnvBase):
    """Batched pure-torch env: env i has episodes of 3 + 2 i steps; achieved goal = (episode id, t)."""

    def __init__(self, n: int = 4) -> None:
        super().__init__(batch_size=torch.Size([n]))
        self.n = n
        self.lengths = 3 + 2 * torch.arange(n)

        def vec(d):
            return Unbounded((n, d), dtype=torch.float32)

        def flag():
            return Categorical(2, (n, 1), dtype=torch.bool)

        self.observation_spec = Composite(observation=vec(2), achieved_goal=vec(2), desired_goal=vec(2), shape=(n,))
        self.action_spec = Bounded(-1, 1, (n, 2))
        self.reward_spec = Unbounded((n, 1))
        self.done_spec = Composite(done=flag(), terminated=flag(), truncated=flag(), shape=(n,))
        self.ep = torch.arange(n) * 100.0
        self.t = torch.zeros(n)

    def _obs(self, done: torch.Tensor) -> TensorDict:
        ag = torch.stack([self.ep, self.t], -1)
        goal = torch.stack([self.ep + FAR, torch.zeros(self.n)], -1)
        return TensorDict({"observation": ag.clone(), "achieved_goal": ag, "desired_goal": goal, "done": done,
                           "terminated": torch.zeros_like(done), "truncated": done.clone()}, self.batch_size)

    def _reset(self, td):
        reset = td.get("_reset", None) if td is not None else None
        mask = torch.ones(self.n, dtype=torch.bool) if reset is None else reset.reshape(self.n)
        self.ep = torch.where(mask, self.ep + 1, self.ep)
        self.t = torch.where(mask, torch.zeros_like(self.t), self.t)
        return self._obs(torch.zeros(self.n, 1, dtype=torch.bool))

    def _step(self, td):
        self.t = self.t + 1
        out = self._obs((self.t >= self.lengths).unsqueeze(-1))
        out["reward"] = sparse_goal_reward(out["achieved_goal"], out["desired_goal"]).unsqueeze(-1)
        return out

    def _set_seed(self, seed):
        return seed


@pytest.mark.parametrize("mode", ["traj_ids", "rows", "naive"])
def test_real_collector_batches(mode):
    """A TorchRL Collector over a batched env of 4: episodes (3, 5, 7, 9 steps) straddle batches of 7."""
    torch.manual_seed(0)
    env = _EpisodeIdEnv(4)
    collector = Collector(env, policy=None, frames_per_batch=4 * 7, total_frames=4 * 7 * 6)
    rb = make_her_buffer(sparse_goal_reward, 10_000, 512, her_ratio=1.0)
    writer = EpisodeWriter(rb, traj_key=None if mode == "rows" else ("collector", "traj_ids"))
    for batch in collector:
        assert batch.shape == (4, 7)
        if mode == "naive":
            rb.extend(batch.reshape(-1))
        else:
            writer.extend(batch)
    collector.shutdown()
    sample = rb.sample()
    cross = (sample["desired_goal"][:, 0] != sample["observation"][:, 0]).float().mean().item()
    if mode == "naive":
        assert cross > 0.05
    else:
        assert cross == 0.0
        _check_relabelled(sample, _episode_lengths(rb[:]))


@pytest.mark.parametrize(
    "kwargs",
    [{"capacity": 0}, {"batch_size": 0}, {"her_ratio": 1.5}, {"strategy": "past"}, {"storage": "disk"},
     {"scratch_dir": "/tmp/x"}],
)
def test_make_her_buffer_validation(kwargs):
    args = {"reward_fn": sparse_goal_reward, "capacity": 10, "batch_size": 2, **kwargs}
    with pytest.raises(ValueError):
        make_her_buffer(**args)


def test_writer_validation():
    with pytest.raises(TypeError):
        EpisodeWriter(object())
    writer = EpisodeWriter(make_her_buffer(sparse_goal_reward, 10, 2))
    with pytest.raises(ValueError):
        writer.extend(TensorDict({"x": torch.zeros(3)}, [3]))
    with pytest.raises(ValueError, match="does not fit"):
        writer.extend(_env_stream(0, 11, [11], 0))


def _line_episodes(lengths, capacity=100):
    """Episodes whose achieved goal walks along x, one unit per step, stored back to back."""
    rb = make_her_buffer(sparse_goal_reward, capacity=capacity, batch_size=64, her_ratio=0.5, n_steps=3, gamma=0.9)
    for e, T in enumerate(lengths):
        ag = torch.zeros(T + 1, 2)
        ag[:, 0] = torch.arange(T + 1) * 1.0
        ag[:, 1] = 100.0 * e  # episodes far apart: a goal from another episode would show
        rb.extend(TensorDict({
            "observation": ag[:-1].clone(), "desired_goal": torch.full((T, 2), -50.0), "achieved_goal": ag[:-1],
            "action": torch.zeros(T, 1),
            "next": {"observation": ag[1:].clone(), "desired_goal": torch.full((T, 2), -50.0), "achieved_goal": ag[1:],
                     "reward": -torch.ones(T, 1), "done": (torch.arange(T) == T - 1).unsqueeze(-1),
                     "terminated": torch.zeros(T, 1, dtype=torch.bool),
                     "truncated": (torch.arange(T) == T - 1).unsqueeze(-1)}}, [T]))
    return rb


def test_n_step_returns_match_brute_force():
    torch.manual_seed(0)
    lengths = (7, 5, 2)
    rb = _line_episodes(lengths)
    stored = rb.storage[:]
    ends = np.cumsum(lengths) - 1
    for _ in range(5):
        batch, info = rb.sample(return_info=True)
        for row, t in enumerate(info["index"].tolist()):
            end = int(ends[np.searchsorted(ends, t)])
            m = min(3, end - t + 1)
            goal = batch["desired_goal"][row]
            expect = sum(0.9 ** k * float(sparse_goal_reward(stored["next", "achieved_goal"][t + k], goal))
                         for k in range(m))
            assert int(batch["steps_to_next_obs"][row]) == m
            assert float(batch["next", "reward"][row]) == pytest.approx(expect, abs=1e-6)
            assert torch.equal(batch["next", "observation"][row], stored["next", "observation"][t + m - 1])
            assert torch.equal(batch["next", "desired_goal"][row], goal)  # the relabelled goal is kept
            assert bool(batch["next", "done"][row]) == (t + m - 1 == end)
            assert torch.equal(batch["observation"][row], stored["observation"][t])  # the start is untouched


def test_n_step_one_is_plain_her_and_needs_gamma():
    torch.manual_seed(0)
    rb = _line_episodes((6,))
    rb.n_steps = 1
    assert "steps_to_next_obs" not in rb.sample().keys()
    with pytest.raises(ValueError, match="gamma"):
        make_her_buffer(sparse_goal_reward, capacity=10, batch_size=2, n_steps=2)
    with pytest.raises(ValueError, match="n_steps"):
        make_her_buffer(sparse_goal_reward, capacity=10, batch_size=2, n_steps=0, gamma=0.9)


def test_n_step_target_discounts_the_bootstrap():
    """The loss bootstraps n-step rows with gamma ** steps_to_next_obs (TorchRL's TD(0) reads the key)."""
    from tbc.modules import make_ddpg_actor_critic
    from tbc.objectives import DDPGBCLoss

    torch.manual_seed(0)
    ac = make_ddpg_actor_critic(obs_dim=2, goal_dim=2, action_dim=1, hidden=(8,))
    loss = DDPGBCLoss(ac.actor, ac.critic, gamma=0.9, target_clip=None)
    B = 4
    batch = TensorDict({"observation": torch.randn(B, 2), "desired_goal": torch.randn(B, 2), "action": torch.zeros(B, 1),
                        "next": {"observation": torch.randn(B, 2), "desired_goal": torch.randn(B, 2),
                                 "reward": torch.zeros(B, 1), "done": torch.zeros(B, 1, dtype=torch.bool),
                                 "terminated": torch.zeros(B, 1, dtype=torch.bool)}}, [B])
    one = loss.value_estimator.value_estimate(batch.clone(), target_params=loss._cached_target_params)
    batch["steps_to_next_obs"] = torch.full((B, 1), 3)
    three = loss.value_estimator.value_estimate(batch.clone(), target_params=loss._cached_target_params)
    torch.testing.assert_close(three, one * 0.9 ** 2)
