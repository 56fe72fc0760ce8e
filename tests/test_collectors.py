"""tbc.collectors: factory validation, picklable env factory, local worker processes with weight sync."""

from __future__ import annotations

import pickle
import subprocess
import sys

import pytest
import torch

import tbc.envs  # noqa: F401  (registers the ids)
from tbc.collectors import BACKENDS, EnvFactory, collection_policy, make_collector, sync_policy_weights

torch.set_num_threads(1)


def _policy():
    from tbc.modules import make_ddpg_actor_critic

    return make_ddpg_actor_critic(25, 3, 4, hidden=(16,))


def test_factory_validation():
    ac = _policy()
    env_fn = EnvFactory("tbc/FetchPush-v0")
    with pytest.raises(ValueError, match="backend must be one of"):
        make_collector(env_fn, ac.actor, frames_per_batch=10, backend="dask")
    with pytest.raises(ValueError, match="'single' runs one worker"):
        make_collector(env_fn, ac.actor, frames_per_batch=10, num_workers=2)
    with pytest.raises(ValueError, match="multiple of num_workers"):
        make_collector(env_fn, ac.actor, frames_per_batch=11, backend="multisync", num_workers=2)
    with pytest.raises(ValueError, match="num_workers must be a positive int"):
        make_collector(env_fn, ac.actor, frames_per_batch=10, backend="ray", num_workers=0)
    with pytest.raises(ValueError, match="are for backend='ray'"):
        make_collector(env_fn, ac.actor, frames_per_batch=10, ray_address="auto")
    with pytest.raises(TypeError, match="env_id must be a str"):
        EnvFactory(3)
    assert BACKENDS == ("single", "multisync", "multiasync", "ray")


def test_env_factory_pickles_and_limits_threads():
    factory = pickle.loads(pickle.dumps(EnvFactory("tbc/FetchPush-v0", threads=1, max_episode_steps=7)))
    env = factory()
    assert env.rollout(20).shape == (7,)  # the keyword argument travelled
    assert torch.get_num_threads() == 1


def test_single_backend_shares_the_learner_modules():
    ac = _policy()
    policy = collection_policy(ac.exploration_policy, torch.device("cpu"))
    assert policy is ac.exploration_policy
    collector = make_collector(EnvFactory("tbc/FetchPush-v0", threads=None), policy, frames_per_batch=10,
                               total_frames=20)
    try:
        assert [b.shape for b in collector] == [torch.Size([10])] * 2
        assert not sync_policy_weights(collector, ac.exploration_policy, policy)  # nothing to send
    finally:
        collector.shutdown()


def test_in_process_copy_gets_the_weights():
    """A learner on another device hands the collector a copy; sync writes the weights into it."""
    ac = _policy()
    copy = collection_policy(ac.exploration_policy, torch.device("meta"))  # any non-CPU device
    assert copy is not ac.exploration_policy
    collector = make_collector(EnvFactory("tbc/FetchPush-v0", threads=None), copy, frames_per_batch=10)
    try:
        with torch.no_grad():
            for p in ac.actor.parameters():
                p.add_(1.0)
            ac.obs_normalizer.count.fill_(9.0)
        assert sync_policy_weights(collector, ac.exploration_policy, copy)
        for a, b in zip(ac.exploration_policy.parameters(), copy.parameters(), strict=True):
            assert torch.equal(a, b) and a.data_ptr() != b.data_ptr()
        assert float(copy[0].module.obs_normalizer.count) == 9.0  # buffers travel too
    finally:
        collector.shutdown()


def test_multisync_two_workers_whole_episodes_and_weight_sync():
    from torchrl.envs.utils import ExplorationType

    from tbc.replay import EpisodeWriter, make_her_buffer

    ac = _policy()
    env = EnvFactory("tbc/FetchPush-v0", threads=None)()
    collector = make_collector(EnvFactory("tbc/FetchPush-v0", max_episode_steps=10), ac.exploration_policy,
                               frames_per_batch=20, backend="multisync", num_workers=2, reset_at_each_iter=True,
                               exploration_type=ExplorationType.DETERMINISTIC, auto_register_policy_transforms=False)
    try:
        collector.set_seed(0)
        it = iter(collector)
        batch = next(it)
        assert batch.shape == (2, 10)
        assert batch["next", "done"].squeeze(-1)[:, -1].all()
        assert not torch.equal(batch["desired_goal"][0, 0], batch["desired_goal"][1, 0])  # two seeds
        rb = make_her_buffer(env.reward_fn, 100, 8)
        assert EpisodeWriter(rb, traj_key=None).extend(batch) == 20
        with torch.no_grad():
            for p in ac.actor.parameters():
                p.zero_()
        assert sync_policy_weights(collector, ac.exploration_policy)
        assert torch.equal(next(it)["action"], torch.zeros(2, 10, 4))  # both workers act with the new weights
    finally:
        collector.shutdown()


def test_multiasync_one_worker_collects_ahead_and_takes_new_weights():
    from torchrl.envs.utils import ExplorationType

    ac = _policy()
    collector = make_collector(EnvFactory("tbc/FetchPush-v0", max_episode_steps=10), ac.exploration_policy,
                               frames_per_batch=20, backend="multiasync", num_workers=1, reset_at_each_iter=True,
                               exploration_type=ExplorationType.DETERMINISTIC, auto_register_policy_transforms=False)
    try:
        collector.set_seed(0)
        it = iter(collector)
        batch = next(it)
        assert batch.shape == (20,)  # one worker's whole batch, two whole episodes
        assert batch["next", "done"].squeeze(-1)[[9, 19]].all() and batch["next", "step_count"][0].item() == 1
        assert not batch["action"].eq(0).all()
        with torch.no_grad():
            for p in ac.actor.parameters():
                p.zero_()
        assert sync_policy_weights(collector, ac.exploration_policy)
        next(it)  # may have been collected (in part) before the sync: one batch of policy lag
        assert torch.equal(next(it)["action"], torch.zeros(20, 4))
    finally:
        collector.shutdown()


def test_import_tbc_collectors_is_light():
    code = ("import sys, tbc.collectors; "
            "print(int(any(m in sys.modules for m in ('torch', 'torchrl', 'ray'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "0"
