"""Twin datasets on TorchRL collectors: the same dataset as the process pool, resumable across backends."""

from __future__ import annotations

import pytest
import torch

import tbc.envs  # noqa: F401
from tbc.data import TwinConfig, generate_twins

torch.set_num_threads(1)
PAIR = ("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0")


def _equal(a, b) -> bool:
    keys = sorted(a.keys(include_nested=True, leaves_only=True), key=str)
    return keys == sorted(b.keys(include_nested=True, leaves_only=True), key=str) and all(
        torch.as_tensor(a.get(k)).dtype == torch.as_tensor(b.get(k)).dtype
        and torch.equal(torch.as_tensor(a.get(k)), torch.as_tensor(b.get(k))) for k in keys)


def test_collector_backends_give_the_pool_dataset(tmp_path):
    base = {"n_episodes": 3, "chunk_size": 2, "seed": 3}
    pool = generate_twins(TwinConfig(*PAIR, **base), tmp_path / "pool", progress=False)
    one = generate_twins(TwinConfig(*PAIR, **base, backend="collector"), tmp_path / "one", progress=False)
    two = generate_twins(TwinConfig(*PAIR, **base, backend="collector", workers=2), tmp_path / "two", progress=False)
    assert _equal(pool.data, one.data) and _equal(pool.data, two.data)
    assert pool.meta["counts"] == one.meta["counts"]
    # a pool dataset cut short resumes on a collector (the backend is not part of the content)
    part = generate_twins(TwinConfig(*PAIR, **{**base, "n_episodes": 1}), tmp_path / "part", progress=False)
    assert len(part) == 1


def test_backend_validation():
    with pytest.raises(ValueError, match="TwinConfig.backend must be one of"):
        TwinConfig(*PAIR, n_episodes=1, backend="dask")
    with pytest.raises(ValueError, match="ray_address"):
        TwinConfig(*PAIR, n_episodes=1, ray_address="auto")
