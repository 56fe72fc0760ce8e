"""Memory and long runs: a 1 M-transition memmap replay buffer stays under 2 GiB resident, and a HER
buffer keeps sampling after its storage is full and wraps (what every run longer than the buffer does).

The 2-hour resident-memory run is a benchmark (``benchmarks/memory.py --part train``, numbers in
BENCHMARKS.md), not a test.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict

ROOT = Path(__file__).resolve().parent.parent


def test_one_million_transition_memmap_buffer_under_2_gib(tmp_path):
    """Fill a memmap HER buffer with 1 M FetchPush-shaped transitions and sample it, in a fresh process."""
    out = tmp_path / "memory.json"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    subprocess.run([sys.executable, str(ROOT / "benchmarks" / "memory.py"), "--part", "buffer", "--samples", "50",
                    "--no-write", "--json-out", str(out)], check=True, env=env, capture_output=True, timeout=300)
    m = json.loads(out.read_text())
    assert m["buffer/transitions"] == 1_000_000 and m["buffer/disk_mib"] > 200  # the data went to disk
    assert m["buffer/peak_rss_mib"] < 2048, m
    assert m["buffer/rss_end_anon_mib"] < 1024, m  # the buffer is not copied into anonymous memory


def _episode(steps: int, seed: int) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    ag = torch.rand(steps, 3, generator=g)
    last = (torch.arange(steps) == steps - 1).unsqueeze(-1)
    return TensorDict({
        "observation": torch.randn(steps, 4, generator=g), "desired_goal": torch.rand(steps, 3, generator=g),
        "achieved_goal": ag, "action": torch.zeros(steps, 2),
        "next": {"observation": torch.randn(steps, 4, generator=g), "desired_goal": torch.rand(steps, 3, generator=g),
                 "achieved_goal": ag + 0.01, "reward": -torch.ones(steps, 1), "done": last,
                 "terminated": torch.zeros(steps, 1, dtype=torch.bool), "truncated": last.clone()},
    }, [steps])


@pytest.mark.parametrize("storage", ["lazy", "memmap"])
def test_her_buffer_samples_after_the_storage_wraps(storage, tmp_path):
    from tbc.envs.factory import GoalReward
    from tbc.replay import make_her_buffer

    kwargs = {"scratch_dir": tmp_path} if storage == "memmap" else {}
    rb = make_her_buffer(GoalReward(), 120, 8, storage=storage, **kwargs)
    for k in range(6):  # 50-step episodes into 120 slots: full after the 3rd, wrapping from then on
        rb.extend(_episode(50, k))
        batch = rb.sample()
        assert batch.shape == torch.Size([8]) and torch.isfinite(batch["next", "reward"]).all()
    assert len(rb) == 120
