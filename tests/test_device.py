"""Learner device: config validation, a clear error for CUDA without CUDA, the CPU path unchanged.

The CUDA test runs only where CUDA is available (none on the project machine).
"""

from __future__ import annotations

import json

import pytest
import torch

import tbc.envs  # noqa: F401  (registers the ids)
from tbc.collectors import resolve_device
from tbc.training import DDPGConfig, train_ddpg

torch.set_num_threads(1)
TINY = {"env_id": "tbc/FetchPush-v0", "total_frames": 150, "episodes_per_cycle": 1, "updates_per_cycle": 3,
        "batch_size": 16, "buffer_size": 500, "hidden": [16, 16], "eval_every": 100, "eval_episodes": 1}
no_cuda = pytest.mark.skipif(torch.cuda.is_available(), reason="checks the behaviour without CUDA")


def test_config_device_and_collector_validation():
    for bad in ("tpu", "cuda:x", "CPU", ""):
        with pytest.raises(ValueError, match="DDPGConfig.device must be"):
            DDPGConfig("tbc/FetchPush-v0", device=bad)
    with pytest.raises(ValueError, match="DDPGConfig.collector must be one of"):
        DDPGConfig("tbc/FetchPush-v0", collector="dask")
    with pytest.raises(ValueError, match="'single' runs one worker"):
        DDPGConfig("tbc/FetchPush-v0", num_workers=2)
    with pytest.raises(ValueError, match=r"episodes_per_cycle \(3\) must be a multiple of num_workers \(2\)"):
        DDPGConfig("tbc/FetchPush-v0", collector="ray", num_workers=2, episodes_per_cycle=3)
    with pytest.raises(ValueError, match="ray_address"):
        DDPGConfig("tbc/FetchPush-v0", ray_address="auto")
    cfg = DDPGConfig("tbc/FetchPush-v0", collector="ray", num_workers=2, ray_address="ray://head:10001")
    assert DDPGConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    assert DDPGConfig("tbc/FetchPush-v0").device == "auto"


@no_cuda
def test_cuda_without_cuda_is_a_clear_value_error(tmp_path):
    with pytest.raises(ValueError, match="CUDA is not available"):
        resolve_device("cuda")
    with pytest.raises(ValueError, match="'cuda:1' was asked for but CUDA is not available"):
        train_ddpg({**TINY, "device": "cuda:1"}, tmp_path, progress=False)
    assert resolve_device("auto") == torch.device("cpu")


def _state(path):
    return torch.load(path / "checkpoint.pt", weights_only=False)


def _same(a, b) -> bool:
    if isinstance(a, torch.Tensor):
        return torch.equal(a, b)
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


@no_cuda
def test_cpu_path_is_unchanged(tmp_path):
    """device='cpu' and 'auto' (no CUDA here) give the same run, all on CPU; old config files resume."""
    cpu = train_ddpg({**TINY, "device": "cpu"}, tmp_path / "cpu", progress=False)
    auto = train_ddpg(TINY, tmp_path / "auto", progress=False)
    assert cpu.extra["device"] == auto.extra["device"] == "cpu"
    assert cpu.curve == auto.curve
    a, b = _state(tmp_path / "cpu"), _state(tmp_path / "auto")
    assert _same(a["loss"], b["loss"]) and _same(a["optim_actor"], b["optim_actor"])
    assert all(p.device.type == "cpu" for p in cpu.actor.parameters())
    assert "cuda" not in a["rng"]
    # a run folder written before the device/collector fields existed still resumes (defaults fill in)
    saved = json.loads((tmp_path / "auto" / "config.json").read_text())
    for key in ("device", "collector", "num_workers", "ray_address"):
        saved.pop(key)
    (tmp_path / "auto" / "config.json").write_text(json.dumps(saved))
    again = train_ddpg(TINY, tmp_path / "auto", progress=False)
    assert again.frames == TINY["total_frames"] and again.curve == auto.curve


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_cuda_learner_with_cpu_collection(tmp_path):
    res = train_ddpg({**TINY, "device": "cuda"}, tmp_path, progress=False)
    assert res.extra["device"].startswith("cuda")
    assert all(p.device.type == "cuda" for p in res.actor.parameters())
    state = torch.load(tmp_path / "checkpoint.pt", weights_only=False, map_location="cpu")
    assert res.frames == TINY["total_frames"] and state["frames"] == TINY["total_frames"]
