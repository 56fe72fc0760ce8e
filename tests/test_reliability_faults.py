"""Faults: a run killed (SIGKILL) at a random point resumes to exactly the uninterrupted result.

(a) twin generation, (b) shared-space (autoencoder) training, (c) TBC training (DDPG + HER + BC from
demos, with pre-training, an annealed BC weight, the anchor and online actor updates). Each is killed at a seeded random
moment after its first commit/checkpoint, resumed in this process, and compared with an uninterrupted
run of the same seed: no duplicated or missing episodes/transitions, bit-identical weights.

Existing tests that prove the same elsewhere: ``tests/test_twins.py::test_resume_after_sigkill_gives_
identical_dataset`` (kill right after the first chunk) and ``tests/test_training.py::test_resume_after_
sigkill_is_exact`` (scratch DDPG).
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import torch

import tbc.envs  # noqa: F401

_TIMING = ("train_seconds", "train_pairs_per_second", "realign_seconds", "cycle_seconds")


def _same(a, b) -> bool:
    if isinstance(a, torch.Tensor):
        return isinstance(b, torch.Tensor) and a.dtype == b.dtype and a.shape == b.shape and torch.equal(a, b)
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b)
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def _same_buffer(a: dict, b: dict) -> bool:
    """Replay-buffer states equal: every stored transition (rows past ``_len`` are unwritten memory) and
    every counter, cursor and cache."""
    n = a["_storage"]["_len"]
    if n != b["_storage"]["_len"] or a["_storage"]["_storage"].keys() != b["_storage"]["_storage"].keys():
        return False
    rows = all(torch.equal(v[:n], b["_storage"]["_storage"][k][:n]) for k, v in a["_storage"]["_storage"].items())
    rest = lambda d: {**d, "_storage": {k: v for k, v in d["_storage"].items() if k != "_storage"}}  # noqa: E731
    return rows and _same(rest(a), rest(b))


def _kill_when(proc: subprocess.Popen, ready, delay: float, timeout: float = 180.0, enough=None) -> None:
    """SIGKILL ``proc`` ``delay`` seconds after ``ready()`` first holds, or earlier once ``enough()`` holds.

    ``enough`` guards against a child that runs much faster than the in-process reference the delay was
    scaled by (a loaded machine during the reference): it stops the wait before the run can finish.
    """
    deadline = time.time() + timeout
    while time.time() < deadline and not ready() and proc.poll() is None:
        time.sleep(0.02)
    until = time.time() + delay
    while time.time() < until and proc.poll() is None and not (enough is not None and enough()):
        time.sleep(0.02)
    if proc.poll() is None:  # a child that already ended (and was reaped by poll) has no pid left to signal
        proc.send_signal(signal.SIGKILL)
    proc.wait()


def _spawn(script: Path, *args: str) -> subprocess.Popen:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.Popen([sys.executable, str(script), *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env=env)


# ------------------------------------------------------------------------------------------- (a) twins
def test_twins_killed_at_random_point_resume_identical(tmp_path):
    from tbc.data import TwinConfig, generate_twins

    pair = ("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0")
    cfg = TwinConfig(*pair, n_episodes=5, chunk_size=1, seed=21)
    t0 = time.perf_counter()
    ref = generate_twins(cfg, tmp_path / "ref", progress=False)
    run_s = time.perf_counter() - t0
    target = tmp_path / "killed"
    script = tmp_path / "twins_run.py"
    script.write_text(textwrap.dedent(f"""
        from tbc.data import TwinConfig, generate_twins
        if __name__ == "__main__":
            generate_twins(TwinConfig(*{pair!r}, n_episodes=5, chunk_size=1, seed=21), {str(target)!r}, progress=False)
    """))
    delay = random.Random(10).uniform(0.0, 0.5) * run_s  # within chunks 1 .. 3
    _kill_when(_spawn(script), lambda: (target / "chunks" / "chunk_00000").exists(), delay)
    assert not (target / "meta.json").exists(), "the run finished before the kill: nothing was tested"
    resumed = generate_twins(cfg, target, progress=False)
    attempts = resumed.data["attempt"].tolist()
    assert attempts == sorted(set(attempts)) == ref.data["attempt"].tolist()  # no duplicates, none missing
    assert _same(resumed.data.to_dict(), ref.data.to_dict())
    assert not list((target / "chunks").glob(".tmp_chunk_*"))  # the killed chunk's temp folder is gone


# ------------------------------------------------------------------------------- (b) shared space
AE_DATA = """
import numpy as np

def data():
    rng = np.random.default_rng(0)
    eps_a = [rng.normal(size=(int(rng.integers(20, 30)), 6)) for _ in range(24)]
    eps_b = [np.tanh(e[:, :4] * 1.5) + 0.1 for e in eps_a]
    return eps_a, eps_b
"""


def _ae_cfg(**kw):
    from tbc.models import SharedSpaceConfig

    base = {"cycles": 5, "epochs_per_cycle": 8, "hidden": (16,), "latent_dim": 3, "lr": 3e-3, "batch_size": 16,
            "seed": 2}
    return SharedSpaceConfig(**{**base, **kw})


def _strip(history):
    return [{k: v for k, v in h.items() if k not in _TIMING} for h in history]


def _ae_data():
    ns: dict = {}
    exec(AE_DATA, ns)  # the same data the killed subprocess builds
    return ns["data"]()


def _score(model) -> float:
    """A select_fn that depends on the weights only (so a resumed run scores cycles as the original)."""
    with torch.no_grad():
        return -float(model.encode_a(torch.linspace(-1, 1, model.n_a).unsqueeze(0)).abs().sum())


def _crash_on_call(n: int):
    calls = []

    def select(model) -> float:
        calls.append(1)
        if len(calls) == n:
            raise KeyboardInterrupt("simulated crash")
        return _score(model)

    return select


@pytest.mark.parametrize("reinit", [True, False], ids=["reinit", "continue"])
def test_shared_space_crash_between_cycles_resumes_bit_identical(tmp_path, reinit):
    """A crash in cycle 3 (an exception from ``select_fn``) loses only the cycle in progress."""
    from tbc.models import train_shared_space

    eps_a, eps_b = _ae_data()
    cfg = _ae_cfg(cycles=4, epochs_per_cycle=4, reinit_each_cycle=reinit)
    ref = train_shared_space(eps_a, eps_b, cfg, select_fn=_score, progress=False)
    ckpt = tmp_path / "ae.ckpt"
    with pytest.raises(KeyboardInterrupt):
        train_shared_space(eps_a, eps_b, cfg, checkpoint_path=ckpt, select_fn=_crash_on_call(4), progress=False)
    assert torch.load(ckpt, weights_only=True)["body"]["cycles_done"] == 3
    resumed = train_shared_space(eps_a, eps_b, cfg, checkpoint_path=ckpt, select_fn=_score, progress=False)
    assert [h["cycle"] for h in resumed.history] == [0, 1, 2, 3]
    assert resumed.best_cycle == ref.best_cycle and resumed.best_score == ref.best_score
    assert _strip(resumed.history) == _strip(ref.history)
    assert _same(resumed.model.state_dict(), ref.model.state_dict())
    # a finished checkpoint resumes to the same result without training
    again = train_shared_space(eps_a, eps_b, cfg, checkpoint_path=ckpt, select_fn=_crash_on_call(1), progress=False)
    assert _same(again.model.state_dict(), ref.model.state_dict())


def test_shared_space_killed_at_random_point_resumes_bit_identical(tmp_path):
    from tbc.models import train_shared_space

    ckpt = tmp_path / "ae.ckpt"
    script = tmp_path / "ae_run.py"
    script.write_text(AE_DATA + textwrap.dedent(f"""
        import sys, torch
        from tbc.models import SharedSpaceConfig, train_shared_space
        if __name__ == "__main__":
            torch.set_num_threads(1)
            eps_a, eps_b = data()
            cfg = SharedSpaceConfig(cycles=5, epochs_per_cycle=8, hidden=(16,), latent_dim=3, lr=3e-3,
                                    batch_size=16, seed=2)
            train_shared_space(eps_a, eps_b, cfg, checkpoint_path={str(ckpt)!r}, progress=False)
    """))
    eps_a, eps_b = _ae_data()
    ref = train_shared_space(eps_a, eps_b, _ae_cfg(), progress=False)
    per_cycle = float(np.median([h["cycle_seconds"] for h in ref.history]))
    delay = random.Random(20).uniform(0.0, 2.5) * per_cycle  # somewhere in cycles 1 .. 3
    _kill_when(_spawn(script), ckpt.exists, delay,
               enough=lambda: torch.load(ckpt, weights_only=True)["body"]["cycles_done"] >= 3)
    done = torch.load(ckpt, weights_only=True)["body"]["cycles_done"]
    assert 1 <= done < 5, f"killed after {done} cycles: nothing to resume"
    resumed = train_shared_space(eps_a, eps_b, _ae_cfg(), checkpoint_path=ckpt, progress=False)
    assert [h["cycle"] for h in resumed.history] == list(range(5))
    assert _strip(resumed.history) == _strip(ref.history)
    assert resumed.best_cycle == ref.best_cycle
    assert _same(resumed.model.state_dict(), ref.model.state_dict())
    assert _same([torch.as_tensor(p) for p in resumed.train_paths], [torch.as_tensor(p) for p in ref.train_paths])


def test_fit_shared_space_resumes_and_removes_its_checkpoint(tmp_path):
    """The pipeline stage checkpoints next to its model file and deletes the checkpoint when done."""
    from tbc.data import TwinConfig, generate_twins
    from tbc.models import PairedAutoencoder
    from tbc.pipeline import fit_shared_space

    ds = generate_twins(TwinConfig("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0", n_episodes=3,
                                   chunk_size=3, seed=4), tmp_path / "tw", progress=False)
    cfg = _ae_cfg(cycles=2, epochs_per_cycle=2)
    out = tmp_path / "ae.pt"
    ref = fit_shared_space(ds, cfg, select_fn=_score, progress=False)
    with pytest.raises(KeyboardInterrupt):
        fit_shared_space(ds, cfg, out_path=out, select_fn=_crash_on_call(2), progress=False)
    assert (tmp_path / "ae.pt.ckpt").exists() and not out.exists()
    res = fit_shared_space(ds, cfg, out_path=out, select_fn=_score, progress=False)
    assert out.exists() and not (tmp_path / "ae.pt.ckpt").exists()
    assert _same(PairedAutoencoder.load(out).state_dict(), res.model.state_dict())
    assert _same(res.model.state_dict(), ref.model.state_dict())


# ------------------------------------------------------------------------------------------- (c) TBC
TBC_SCRIPT = """
import sys
import torch

def run(out):
    torch.set_num_threads(1)
    import gymnasium as gym
    import tbc.envs  # noqa: F401
    from tbc.models import PairedAutoencoder
    from tbc.pipeline import DemoSet, build_translator
    from tbc.pipeline.tbc_training import tbc_config, train_tbc
    from tbc.pipeline.transfer import _to_transitions
    from tbc.teachers import make_teacher

    env = gym.make("tbc/FetchPush-v0")
    teacher = make_teacher(env)
    rows = []
    for seed in (0, 1):  # two scripted student episodes stand in for translated demos
        obs, _ = env.reset(seed=seed)
        done, first = False, True
        while not done:
            action = teacher.act(obs, first=first).astype("float32")
            nxt, r, term, trunc, _ = env.step(action)
            done, first = term or trunc, False
            rows.append((obs, action, r, nxt, term, done))
            obs = nxt
    demos = DemoSet(_to_transitions(rows), 2, 2, len(rows))
    torch.manual_seed(0)
    ae = PairedAutoencoder(28, 28, hidden=(8,))
    ae.fit_scalers(torch.randn(64, 28), torch.randn(64, 28))
    cfg = tbc_config("tbc/FetchPush-v0", total_frames=600, seed=3, demo_batch_size=8, pretrain_updates=5,
                     episodes_per_cycle=1, updates_per_cycle=4, batch_size=32, hidden=[32, 32],
                     buffer_size=2000, actor_frozen_frames=100, normalizer_frozen_frames=200,
                     eval_every=200, eval_episodes=1, checkpoint_every=100)
    return train_tbc(cfg, demos, out, progress=False)

if __name__ == "__main__":
    run(sys.argv[1])
"""


def test_tbc_training_killed_at_random_point_resumes_exactly(tmp_path):
    script = tmp_path / "tbc_run.py"
    script.write_text(TBC_SCRIPT)
    ns: dict = {}
    exec(TBC_SCRIPT, ns)
    ref_res = ns["run"](tmp_path / "ref")
    training_s = sum(ref_res.timings.values())
    killed = tmp_path / "killed"
    delay = random.Random(30).uniform(0.0, 0.5) * training_s  # the first checkpoint is at 100 of 600 frames
    _kill_when(_spawn(script, str(killed)), (killed / "checkpoint.pt").exists, delay)
    at_kill = torch.load(killed / "checkpoint.pt", weights_only=False)
    assert at_kill["frames"] < 600, "the run finished before the kill: nothing was tested"
    res = ns["run"](killed)
    assert res.frames == ref_res.frames == 600 and res.curve == ref_res.curve
    ref = torch.load(tmp_path / "ref" / "checkpoint.pt", weights_only=False)
    got = torch.load(killed / "checkpoint.pt", weights_only=False)
    assert got["frames"] == ref["frames"] and got["cycle"] == ref["cycle"]
    assert got["buffer"]["_storage"]["_len"] == 600  # 12 collected episodes of 50 steps
    assert _same_buffer(got["buffer"], ref["buffer"])  # every transition once, in order: none lost or doubled
    assert _same(got["loss"], ref["loss"])  # networks, targets, normalisers, BC schedule
    assert _same(got["optim_actor"], ref["optim_actor"]) and _same(got["optim_critic"], ref["optim_critic"])
