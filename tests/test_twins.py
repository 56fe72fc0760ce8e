"""Twin dataset generation: content, rejection accounting, resume after SIGKILL, load checks."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import gymnasium as gym
import pytest
import torch

import tbc.envs  # noqa: F401
from tbc.data import TwinConfig, TwinDataset, generate_twins

PAIR = ("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0")


def _equal(a, b) -> bool:
    return all(torch.equal(torch.as_tensor(a.get(k)), torch.as_tensor(b.get(k)))
               for k in a.keys(include_nested=True, leaves_only=True))


def test_twins_content_and_metadata(tmp_path):
    cfg = TwinConfig(*PAIR, n_episodes=3, chunk_size=2, seed=5)
    ds = generate_twins(cfg, tmp_path / "ds", progress=False)
    assert len(ds) == 3
    meta = json.loads((tmp_path / "ds" / "meta.json").read_text())
    assert meta["robots"]["teacher"]["robot"] == "Fetch" and meta["tbc_version"] == tbc.__version__
    assert meta["counts"]["attempts"] >= 3 and 0.0 <= meta["rejection_rate"] <= 1.0
    for role in ("teacher", "student"):
        part = ds.data[role]
        assert (part["length"] == 51).all()
        assert part["success"][:, -1].eq(1).all()  # kept only when both succeed
        # twins share start and goal (table frame = world - table top, same table here)
    torch.testing.assert_close(ds.data["teacher"]["desired_goal"][:, 0], ds.data["student"]["desired_goal"][:, 0])
    feats = ds.features("student")
    assert feats[0].shape == (51, 28)


def test_resume_after_sigkill_gives_identical_dataset(tmp_path):
    cfg = TwinConfig(*PAIR, n_episodes=6, chunk_size=2, seed=11)
    ref = generate_twins(cfg, tmp_path / "ref", progress=False)
    target = tmp_path / "killed"
    code = (
        "import sys; from tbc.data import TwinConfig, generate_twins; "
        f"generate_twins(TwinConfig(*{PAIR!r}, n_episodes=6, chunk_size=2, seed=11), {str(target)!r}, progress=False)"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not (target / "chunks" / "chunk_00000").exists():
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    chunks_before = sorted(p.name for p in (target / "chunks").glob("chunk_*"))
    assert chunks_before and not (target / "meta.json").exists()
    resumed = generate_twins(cfg, target, progress=False)
    assert len(resumed) == 6
    assert torch.equal(resumed.data["attempt"], ref.data["attempt"])
    assert _equal(resumed.data, ref.data)


def test_config_and_load_errors(tmp_path):
    with pytest.raises(ValueError, match="n_episodes"):
        TwinConfig(*PAIR, n_episodes=0)
    with pytest.raises(ValueError, match="unknown TwinConfig fields"):
        TwinConfig.from_dict({"teacher_id": PAIR[0], "student_id": PAIR[1], "n_episodes": 1, "nope": 3})
    cfg = TwinConfig(*PAIR, n_episodes=1, chunk_size=1)
    generate_twins(cfg, tmp_path / "d", progress=False)
    with pytest.raises(ValueError, match="different config"):
        generate_twins(TwinConfig(*PAIR, n_episodes=2, chunk_size=1), tmp_path / "d", progress=False)
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "meta.json").write_text("{not json")
    with pytest.raises(ValueError, match="corrupt metadata"):
        TwinDataset.load(tmp_path / "bad")
    ds = TwinDataset.load(tmp_path / "d", teacher_env=gym.make(PAIR[0]))
    assert len(ds) == 1


def test_worker_count_does_not_change_the_dataset(tmp_path):
    one = generate_twins(TwinConfig(*PAIR, n_episodes=2, chunk_size=1, seed=3), tmp_path / "a", progress=False)
    two = generate_twins(TwinConfig(*PAIR, n_episodes=2, chunk_size=1, seed=3, workers=2), tmp_path / "b", progress=False)
    assert _equal(one.data, two.data)
    # and a run made with one worker may be resumed with two
    again = generate_twins(TwinConfig(*PAIR, n_episodes=2, chunk_size=1, seed=3, workers=2), tmp_path / "a", progress=False)
    assert _equal(again.data, one.data)


def test_via_prob_config_and_effect(tmp_path):
    with pytest.raises(ValueError, match="via_prob"):
        TwinConfig(*PAIR, n_episodes=1, via_prob=-0.1)
    plain = generate_twins(TwinConfig(*PAIR, n_episodes=2, chunk_size=2, seed=3), tmp_path / "a", progress=False)
    via = generate_twins(TwinConfig(*PAIR, n_episodes=2, chunk_size=2, seed=3, via_prob=1.0), tmp_path / "b",
                         progress=False)
    assert json.loads((tmp_path / "b" / "config.json").read_text())["via_prob"] == 1.0
    # with a via point the gripper first comes down beside the object: the episodes differ from plain ones
    assert not torch.equal(plain.data["teacher", "observation"], via.data["teacher", "observation"])


def test_via_body_config():
    with pytest.raises(ValueError, match="via_body"):
        TwinConfig(*PAIR, n_episodes=1, via_prob=0.5, via_body="elbow")
    assert TwinConfig(*PAIR, n_episodes=1, via_prob=0.5, via_body="pusher").via_body == "pusher"


def test_touch_prob_config():
    with pytest.raises(ValueError, match="touch_prob"):
        TwinConfig(*PAIR, n_episodes=1, touch_prob=1.5)
    assert TwinConfig(*PAIR, n_episodes=1, touch_prob=0.3).touch_prob == 0.3


def test_workers_that_cannot_start_fail_the_run_at_once_with_the_fix(tmp_path):
    """A script read from standard input cannot be re-imported by spawned workers: the run must stop with a
    clear error within seconds, not respawn dying workers for ever (issue #51)."""
    import os
    import subprocess
    import sys

    script = (f"from tbc.data import TwinConfig, generate_twins\n"
              f"generate_twins(TwinConfig('tbc/FetchPickAndPlace-v0', 'tbc/YumiConstrainedPickAndPlace-v0', "
              f"n_episodes=4, chunk_size=2, workers=2), {str(tmp_path / 'tw')!r}, progress=False)\n")
    proc = subprocess.run([sys.executable, "-"], input=script, text=True, capture_output=True, timeout=180,
                          env={**os.environ, "MUJOCO_GL": "osmesa", "OMP_NUM_THREADS": "1"})
    assert proc.returncode != 0
    assert "a twin-generation worker process died" in proc.stderr and "Run it from a file" in proc.stderr
