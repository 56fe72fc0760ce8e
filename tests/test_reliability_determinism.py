"""Determinism: the same seed gives bit-identical twin datasets and autoencoder weights on one machine,
in one process and in worker processes.

Proven elsewhere and not repeated: ``tests/test_twins.py::test_worker_count_does_not_change_the_dataset``
(1 vs 2 worker processes, and resuming a 1-worker run with 2) and
``tests/test_paired_autoencoder.py::test_standardiser_fitted_on_train_split_only_and_determinism``
(two shared-space trainings in one process).
"""

from __future__ import annotations

import multiprocessing as mp

import numpy as np
import torch

import tbc.envs  # noqa: F401
from tbc.data import TwinConfig, generate_twins
from tbc.models import SharedSpaceConfig, train_shared_space
from tbc.threads import limit_threads

_TIMING = ("train_seconds", "train_pairs_per_second", "realign_seconds", "cycle_seconds")


def _equal_td(a, b) -> bool:
    keys = sorted(a.keys(include_nested=True, leaves_only=True), key=str)
    return keys == sorted(b.keys(include_nested=True, leaves_only=True), key=str) and all(
        a.get(k).dtype == b.get(k).dtype and torch.equal(torch.as_tensor(a.get(k)), torch.as_tensor(b.get(k)))
        for k in keys
    )


def _same_state(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_twins_same_seed_twice_in_one_process_is_bit_identical(tmp_path):
    cfg = TwinConfig("tbc/FetchPickAndPlace-v0", "tbc/YumiConstrainedPickAndPlace-v0", n_episodes=2, chunk_size=2,
                     seed=8, teacher_noise=0.05)  # noise: the teachers' own RNG is seeded too
    one = generate_twins(cfg, tmp_path / "a", progress=False)
    two = generate_twins(cfg, tmp_path / "b", progress=False)
    assert _equal_td(one.data, two.data)
    assert one.meta["counts"] == two.meta["counts"]
    other = generate_twins(TwinConfig(**{**cfg.__dict__, "seed": 9}), tmp_path / "c", progress=False)
    assert not torch.equal(one.data["teacher"]["desired_goal"], other.data["teacher"]["desired_goal"])


def _data():
    rng = np.random.default_rng(5)
    eps_a = [rng.normal(size=(int(rng.integers(15, 25)), 5)) for _ in range(16)]
    eps_b = [np.sin(e[:, :3]) + 0.05 * rng.normal(size=(len(e), 3)) for e in eps_a]
    return eps_a, eps_b


CFG = SharedSpaceConfig(cycles=3, epochs_per_cycle=3, hidden=(12,), latent_dim=3, lr=3e-3, batch_size=16, seed=7)


def _strip(history):
    return [{k: v for k, v in h.items() if k not in _TIMING} for h in history]


def test_autoencoder_weights_identical_in_a_worker_process_and_with_parallel_dtw():
    eps_a, eps_b = _data()
    here = train_shared_space(eps_a, eps_b, CFG, progress=False)
    with mp.get_context("spawn").Pool(1, initializer=limit_threads, initargs=(1,)) as pool:
        there = pool.apply(train_shared_space, (eps_a, eps_b, CFG), {"progress": False})
    assert _same_state(here.model.state_dict(), there.model.state_dict())
    assert _strip(here.history) == _strip(there.history)
    assert here.best_cycle == there.best_cycle
    threaded = train_shared_space(eps_a, eps_b, SharedSpaceConfig(**{**CFG.__dict__, "dtw_parallel": True}),
                                  progress=False)
    assert _same_state(here.model.state_dict(), threaded.model.state_dict())
    assert all(np.array_equal(p, q) for p, q in zip(here.train_paths, threaded.train_paths, strict=True))
    reseeded = train_shared_space(eps_a, eps_b, SharedSpaceConfig(**{**CFG.__dict__, "seed": 8}), progress=False)
    assert not _same_state(here.model.state_dict(), reseeded.model.state_dict())
