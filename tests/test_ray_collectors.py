"""Ray collection: a short TBC (DDPG + HER) training with 2 Ray actors on a local, loopback-only Ray.

What it proves: every transition of both workers reaches the replay buffer, as whole episodes in
worker order (worker 0's episode then worker 1's, each cycle), each episode contiguous and
consistent (one goal, ``next`` of step t = step t + 1), so HER relabelling can only pick goals from
the transition's own episode; the policy weights reach the actors (TorchRL's RayWeightSyncScheme).
Ray is started by the test (2 CPUs, no dashboard, 127.0.0.1) and shut down at the end; a SIGALRM
bounds the whole module.
"""

from __future__ import annotations

import signal

import pytest
import torch

import tbc.envs  # noqa: F401  (registers the ids)
from tbc.collectors import EnvFactory, make_collector, sync_policy_weights

ray = pytest.importorskip("ray")

torch.set_num_threads(1)
LIMIT_S = 900  # hard bound of the module against a hung Ray (~45 s on an idle 2-core machine; it ran past
# 400 s with five training processes beside it)
STEPS = 50
CFG = {"env_id": "tbc/FetchPush-v0", "total_frames": 3 * 2 * STEPS, "episodes_per_cycle": 2, "updates_per_cycle": 4,
       "batch_size": 32, "buffer_size": 1000, "hidden": [32, 32], "eval_every": 10_000, "eval_episodes": 1,
       "seed": 3, "collector": "ray", "num_workers": 2, "device": "cpu"}


def _timeout(signum, frame):  # noqa: ARG001
    raise TimeoutError(f"test_ray_collectors ran past {LIMIT_S} s")


@pytest.fixture(scope="module")
def local_ray():
    old = signal.signal(signal.SIGALRM, _timeout)
    signal.alarm(LIMIT_S)
    ray.init(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False,
             configure_logging=False)
    try:
        yield
    finally:
        ray.shutdown()
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _worker_start_goals(seed: int, n_workers: int) -> list[torch.Tensor]:
    """Initial desired goal of each worker's episode after ``RayCollector.set_seed(seed)``.

    RayCollector seeds its actors in turn, each with the seed the previous one returned.
    """
    goals = []
    for _ in range(n_workers):
        env = EnvFactory(CFG["env_id"], threads=None)()
        nxt = env.set_seed(seed)
        goals.append(env.reset()["desired_goal"])
        seed = nxt
    return goals


@pytest.mark.filterwarnings("ignore:Got conflicting batch_sizes")
def test_two_ray_workers_fill_the_buffer_with_whole_episodes(local_ray, tmp_path):
    from tbc.envs.factory import GoalReward
    from tbc.replay import make_her_buffer
    from tbc.training import train_ddpg

    res = train_ddpg(CFG, tmp_path, progress=False)
    assert res.frames == CFG["total_frames"] and res.extra["collector"] == "ray"
    state = torch.load(tmp_path / "checkpoint.pt", weights_only=False)
    rb = make_her_buffer(GoalReward(), CFG["buffer_size"], CFG["batch_size"])
    rb.load_state_dict(state["buffer"])
    data = rb[:]
    assert len(rb) == CFG["total_frames"]  # nothing held back, nothing lost
    done = data["next", "done"].squeeze(-1)
    assert done.nonzero().squeeze(-1).tolist() == list(range(STEPS - 1, len(rb), STEPS))
    episodes = data.reshape(-1, STEPS)
    # each stored episode is one env's contiguous trajectory: one goal, and next(t) == state(t + 1)
    goal = episodes["desired_goal"]
    assert torch.equal(goal, goal[:, :1].expand_as(goal))
    assert torch.equal(episodes["next", "observation"][:, :-1], episodes["observation"][:, 1:])
    assert torch.equal(episodes["next", "achieved_goal"][:, :-1], episodes["achieved_goal"][:, 1:])
    assert (episodes["next", "truncated"][:, -1]).all()
    # episode 2c is worker 0's and 2c + 1 worker 1's: both reached the buffer, in order
    for cycle in range(CFG["total_frames"] // (2 * STEPS)):
        expected = _worker_start_goals(CFG["seed"] * 1_000_003 + cycle, 2)
        assert not torch.equal(expected[0], expected[1])
        for worker in range(2):
            torch.testing.assert_close(goal[2 * cycle + worker, 0], expected[worker])
    # HER: every relabelled goal is an achieved goal of the sampled transition's own episode
    torch.manual_seed(0)
    batch = rb.sample(256)
    ep_of = {tuple(o.tolist()): e for e in range(len(episodes)) for o in episodes["observation"][e]}
    achieved = episodes["next", "achieved_goal"]
    relabelled = 0
    for obs, g in zip(batch["observation"], batch["desired_goal"], strict=True):
        e = ep_of[tuple(obs.tolist())]
        if torch.equal(g, goal[e, 0]):
            continue
        relabelled += 1
        assert (achieved[e] == g).all(-1).any(), "HER goal from another episode"
    assert relabelled > 100


def test_ray_weight_sync_reaches_the_actors(local_ray):
    from torchrl.envs.utils import ExplorationType

    from tbc.modules import make_ddpg_actor_critic

    ac = make_ddpg_actor_critic(25, 3, 4, hidden=(16,))
    collector = make_collector(EnvFactory(CFG["env_id"]), ac.exploration_policy, frames_per_batch=20, backend="ray",
                               num_workers=2, exploration_type=ExplorationType.DETERMINISTIC,
                               auto_register_policy_transforms=False)
    try:
        it = iter(collector)
        first = next(it)
        assert first.shape == (2, 10) and first["action"].abs().sum() > 0
        with torch.no_grad():
            for p in ac.actor.parameters():
                p.zero_()
        assert sync_policy_weights(collector, ac.exploration_policy)
        assert torch.equal(next(it)["action"], torch.zeros(2, 10, 4))  # a zero actor, on both actors
    finally:
        collector.shutdown()


def test_twin_dataset_on_two_ray_workers_equals_the_pool(local_ray, tmp_path):
    from tbc.data import TwinConfig, generate_twins

    pair = ("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0")
    base = {"n_episodes": 3, "chunk_size": 1, "seed": 5}
    pool = generate_twins(TwinConfig(*pair, **base), tmp_path / "pool", progress=False)
    on_ray = generate_twins(TwinConfig(*pair, **base, backend="ray", workers=2), tmp_path / "ray", progress=False)
    keys = list(pool.data.keys(include_nested=True, leaves_only=True))
    assert all(torch.equal(pool.data.get(k), on_ray.data.get(k)) for k in keys)
    assert on_ray.meta["config"]["backend"] == "ray"
