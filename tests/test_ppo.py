"""The PPO baseline: config checks, a small run, exact resume."""

from __future__ import annotations

import json

import pytest
import torch

from tbc.training.ppo import PPOConfig, train_ppo

TINY = {"total_frames": 200, "num_envs": 2, "steps_per_env": 50, "epochs": 2, "minibatch_size": 50,
        "hidden": [16], "eval_every": 100, "eval_episodes": 2}


@pytest.mark.parametrize(("field", "value", "err"), [
    ("num_envs", 0, ValueError), ("gamma", 1.5, ValueError), ("lr", 0.0, ValueError), ("epochs", 1.5, TypeError),
    ("steps_per_env", 70, ValueError), ("minibatch_size", 10_000, ValueError), ("env_id", "tbc/Nope-v0", ValueError),
    ("hidden", [0], ValueError), ("make_kwargs", [], TypeError),
])
def test_config_rejects_bad_values(field, value, err):
    with pytest.raises(err, match=field if field != "env_id" else "unknown env id"):
        PPOConfig.from_dict({**TINY, field: value})


def test_unknown_field_is_named():
    with pytest.raises(ValueError, match=r"unknown PPOConfig fields \['lr_actor'\]"):
        PPOConfig.from_dict({"lr_actor": 1e-3})


def _weights(out):
    state = torch.load(out / "checkpoint.pt", weights_only=False)
    return state["loss"], state


def test_small_run_learns_and_writes_its_files(tmp_path):
    res = train_ppo(TINY, tmp_path / "run", progress=False)
    assert res.frames == 200 and [x for x, _ in res.curve] == [0, 100, 200]
    for name in ("curve.png", "curve.json", "config.json", "checkpoint.pt"):
        assert (tmp_path / "run" / name).exists(), name
    data = json.loads((tmp_path / "run" / "curve.json").read_text())
    assert data["finished"] and len(data["returns"]) == 2 and all(r > 0 for _, r in data["returns"])
    loss, state = _weights(tmp_path / "run")
    assert state["frames"] == 200 and state["iteration"] == 2
    # the normalisers saw the two batches' observations (shared by policy and value networks)
    counts = [v for k, v in loss.items() if k.endswith("obs_normalizer.count")]
    assert counts and all(float(c) == 200 for c in counts)


def test_extended_run_equals_an_uninterrupted_one(tmp_path):
    train_ppo(TINY, tmp_path / "full", progress=False)
    train_ppo({**TINY, "total_frames": 100}, tmp_path / "split", progress=False)
    train_ppo(TINY, tmp_path / "split", progress=False, extend=True)
    full, _ = _weights(tmp_path / "full")
    split, state = _weights(tmp_path / "split")
    assert state["frames"] == 200
    assert full.keys() == split.keys()
    for k in full:
        assert torch.equal(full[k], split[k]), k


def test_refuses_another_config_in_the_same_folder(tmp_path):
    train_ppo({**TINY, "total_frames": 100}, tmp_path / "r", progress=False)
    with pytest.raises(ValueError, match="different config"):
        train_ppo({**TINY, "total_frames": 100, "lr": 1e-3}, tmp_path / "r", progress=False)
