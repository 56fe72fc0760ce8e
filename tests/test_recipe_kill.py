"""``examples/transfer.py`` killed with SIGKILL mid-run: the same command resumes and ends with the same result."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
ARGS = ["--recipe", "fetch_to_yumiconstrained/pickandplace", "--scale", "0.004", "--until", "demos", "--no-picture"]


def _command(out: Path) -> list[str]:
    return [sys.executable, str(ROOT / "examples" / "transfer.py"), *ARGS, "--out", str(out)]


def _env() -> dict[str, str]:
    return {**os.environ, "MUJOCO_GL": "osmesa", "OMP_NUM_THREADS": "1"}


def test_transfer_killed_mid_run_resumes_to_the_uninterrupted_summary(tmp_path):
    whole = tmp_path / "whole"
    subprocess.run(_command(whole), env=_env(), check=True, capture_output=True, timeout=600)
    expected = json.loads((whole / "summary.json").read_text())
    cut = tmp_path / "cut"
    delay = float(np.random.default_rng(46).uniform(6.0, 14.0))  # seeded: within the zero-shot stage or before
    proc = subprocess.Popen(_command(cut), env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(delay)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert not (cut / "summary.json").exists(), "the run finished before the kill: choose an earlier delay"
    subprocess.run(_command(cut), env=_env(), check=True, capture_output=True, timeout=600)
    assert json.loads((cut / "summary.json").read_text()) == expected
