"""Action fuzzing of every registered env: random, extreme (±1e6, clipped), NaN/inf and blown-up states.

Per env id (parametrised) one long loop mixes, in a seeded random order: uniform actions in [-1, 1],
extreme actions (components up to ±1e6, which the env clips), non-finite actions (NaN, some ±inf) that
must raise the documented ``ValueError`` without touching the simulation, and a few injected blow-ups
(joint velocities set to 1e12) that must be flagged ``info["sim_unstable"]`` and end the episode
(``truncated``). After every step no observation entry is NaN/inf and the reward is finite.

The default length is issue #10's 20 000 steps per env (about 250 s of CPU for all 20 envs, one process,
on the 2-core machine); ``TBC_FUZZ_STEPS=1000 pytest tests/test_reliability_fuzz.py`` is a quick run.
"""

from __future__ import annotations

import os
import zlib

import gymnasium as gym
import numpy as np
import pytest

import tbc.envs  # noqa: F401  (registers the ids)
from tbc.envs import ENV_IDS, REGISTRY

FUZZ_STEPS = int(os.environ.get("TBC_FUZZ_STEPS", "20000"))
LOCKSTEP_STEPS = 40  # extreme vs pre-clipped actions on two copies of the env


def _check_obs(env, obs: dict, where: str) -> None:
    space = env.observation_space
    assert set(obs) == set(space.spaces), where
    for key, value in obs.items():
        assert value.dtype == np.float32 and value.shape == space[key].shape, (where, key, value.dtype, value.shape)
        assert np.isfinite(value).all(), f"{where}: non-finite {key}: {value}"


def _sim_state(u) -> tuple[np.ndarray, ...]:
    d = u.data
    return d.qpos.copy(), d.qvel.copy(), d.ctrl.copy(), d.mocap_pos.copy(), np.array([d.time])


def _extreme(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.uniform(-1e6, 1e6, n)
    corners = rng.random(n) < 0.5
    a[corners] = np.sign(a[corners]) * 1e6
    return a


def _non_finite(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.uniform(-1.0, 1.0, n)
    bad = rng.random(n) < 0.5
    bad[rng.integers(n)] = True
    a[bad] = rng.choice([np.nan, np.nan, np.inf, -np.inf], size=int(bad.sum()))
    return a


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_fuzz_actions_never_crash_or_emit_nan(env_id, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its instability warnings to ./MUJOCO_LOG.TXT
    rng = np.random.default_rng(zlib.crc32(env_id.encode()))
    env = gym.make(env_id)
    u = env.unwrapped
    n = u.robot.action_dim
    max_steps = REGISTRY[env_id].max_episode_steps

    # 1) extreme actions are clipped: bit-identical to the same actions pre-clipped, on a twin env
    twin = gym.make(env_id)
    obs, _ = env.reset(seed=1)
    obs_twin, _ = twin.reset(seed=1)
    for t in range(LOCKSTEP_STEPS):
        a = _extreme(rng, n)
        obs, r, term, trunc, info = env.step(a.astype(np.float32) if t % 2 else a)
        obs_twin, r2, *_ = twin.step(np.clip(a, -1.0, 1.0))
        for key in obs:
            np.testing.assert_array_equal(obs[key], obs_twin[key], err_msg=f"{env_id} step {t} {key}")
        assert r == r2
        _check_obs(env, obs, f"{env_id} lockstep {t}")
        if term or trunc:
            break
    twin.close()

    # 2) the long mixed loop
    kinds = rng.choice(3, size=FUZZ_STEPS, p=[0.5, 0.3, 0.2])  # uniform, extreme, non-finite
    blowups = set(rng.choice(np.arange(20, FUZZ_STEPS), size=max(3, FUZZ_STEPS // 1000), replace=False).tolist())
    kinds[sorted(blowups)] = 0  # a blow-up is injected before a finite action
    counts = {"uniform": 0, "extreme": 0, "non_finite": 0, "blowup": 0, "unstable": 0, "episodes": 1}
    obs, _ = env.reset(seed=int(rng.integers(1 << 30)))
    _check_obs(env, obs, f"{env_id} reset")
    ep_len = 0
    for t in range(FUZZ_STEPS):
        where = f"{env_id} step {t}"
        kind = int(kinds[t])
        if kind == 2:
            before = _sim_state(u)
            with pytest.raises(ValueError, match="finite"):
                env.step(_non_finite(rng, n))
            after = _sim_state(u)
            assert all(np.array_equal(x, y) for x, y in zip(before, after, strict=True)), f"{where}: state changed"
            counts["non_finite"] += 1
            continue
        a = rng.uniform(-1.0, 1.0, n) if kind == 0 else _extreme(rng, n)
        counts["uniform" if kind == 0 else "extreme"] += 1
        injected = t in blowups
        if injected:
            u.data.qvel[:] = 1e12  # blow the state up: the next step must be flagged and end the episode
            counts["blowup"] += 1
        obs, reward, terminated, truncated, info = env.step(a)
        ep_len += 1
        _check_obs(env, obs, where)
        assert np.isfinite(reward) and np.isfinite(info["is_success"]), where
        unstable = bool(info["sim_unstable"])
        assert isinstance(info["sim_unstable"], np.ndarray) and info["sim_unstable"].dtype == bool
        if injected:
            assert unstable, f"{where}: blown-up state not flagged"
        if unstable:
            counts["unstable"] += 1
            assert truncated, f"{where}: unstable step did not end the episode"
        assert ep_len <= max_steps, where
        if terminated or truncated:
            obs, _ = env.reset(seed=int(rng.integers(1 << 30)) if t % 3 else None)
            _check_obs(env, obs, f"{where} reset")
            counts["episodes"] += 1
            ep_len = 0
    env.close()
    assert counts["uniform"] + counts["extreme"] + counts["non_finite"] == FUZZ_STEPS
    assert counts["blowup"] == len(blowups) and counts["unstable"] >= counts["blowup"]
    assert counts["episodes"] >= FUZZ_STEPS * 0.8 // max_steps
