"""Resident memory: a 1 M-transition memmap replay buffer, and a long DDPG + HER run after its buffer is full.

Two parts (run each in a fresh process, so that the peak resident set belongs to that part alone):

* ``--part buffer``: fill a :func:`tbc.replay.make_her_buffer` with ``storage="memmap"`` and
  ``--transitions`` (default 1 000 000) FetchPush-shaped transitions in 50-step episodes (the keys
  :data:`tbc.training.ddpg.TRANSITION_KEYS`), then draw ``--samples`` HER batches of 256. Reports the
  peak resident set (``VmHWM``), the resident set at the end split into anonymous and file-backed pages,
  and the bytes on disk. Bar (issue #10): peak < 2 GiB.
* ``--part train``: :func:`tbc.training.train_ddpg` on ``--env`` with a ``--buffer-size`` agent buffer
  for ``--minutes`` of wall time (then stopped at the next cycle), sampling the resident set every ``--every`` seconds
  from a background thread. Growth is measured from the first sample after the buffer is full:
  ``growth_pct = (max RSS after full - RSS at full) / RSS at full``, plus a least-squares slope
  (MiB per hour) over the samples after full. Bar (issue #10): growth < 10 % over a 2-hour run.

Usage (one process, one thread each)::

    python benchmarks/memory.py --part buffer
    nohup python benchmarks/memory.py --part train --minutes 120 > memory_train.log 2>&1 &

Each part merges its metrics (``buffer/...`` or ``train/...``) and curves into
``benchmarks/results/memory.json``; ``--no-write`` prints the JSON only.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from _common import RESULTS, write_result

# ``python benchmarks/memory.py`` puts benchmarks/ first on sys.path, where a script named tbc.py would
# shadow the package: import the package from the installed location.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
import tbc  # noqa: E402

GIB = 1024**3
MIB = 1024**2


def proc_memory() -> dict[str, float]:
    """Resident-set figures of this process from ``/proc/self/status``, in MiB.

    Keys: ``rss`` (VmRSS), ``peak`` (VmHWM), ``anon`` (RssAnon), ``file`` (RssFile).

    Example:
        >>> m = proc_memory()
        >>> m["rss"] > 0 and m["peak"] >= m["rss"] - 1
        True
    """
    wanted = {"VmRSS": "rss", "VmHWM": "peak", "RssAnon": "anon", "RssFile": "file"}
    out = {}
    with open("/proc/self/status") as f:
        for line in f:
            key, _, value = line.partition(":")
            if key in wanted:
                out[wanted[key]] = int(value.split()[0]) / 1024.0  # kB -> MiB
    return out


def _episodes(n_episodes: int, steps: int, seed: int):
    """A block of FetchPush-shaped episodes (obs 25, goal 3, action 4) as one flat TensorDict."""
    import torch
    from tensordict import TensorDict

    g = torch.Generator().manual_seed(seed)
    n = n_episodes * steps
    last = (torch.arange(n) % steps == steps - 1).unsqueeze(-1)
    ag = torch.rand(n, 3, generator=g)

    def r(*shape):
        return torch.randn(*shape, generator=g)

    return TensorDict({
        "observation": r(n, 25), "desired_goal": r(n, 3), "achieved_goal": ag, "action": r(n, 4).clamp(-1, 1),
        "next": {"observation": r(n, 25), "desired_goal": r(n, 3), "achieved_goal": ag + 0.01,
                 "reward": -torch.ones(n, 1), "done": last, "terminated": torch.zeros(n, 1, dtype=torch.bool),
                 "truncated": last.clone()},
    }, [n])


def run_buffer(transitions: int, samples: int, scratch: Path, seed: int = 0) -> dict[str, Any]:
    """Fill a memmap HER buffer with ``transitions`` rows and sample from it; returns the measurements."""
    import torch

    from tbc.envs.factory import GoalReward
    from tbc.replay import make_her_buffer

    steps, block = 50, 1000  # 1000 episodes = 50 000 transitions per extend
    start = proc_memory()
    rb = make_her_buffer(GoalReward(), transitions, 256, storage="memmap", scratch_dir=scratch)
    t0 = time.perf_counter()
    written, k = 0, 0
    while written < transitions:
        n_eps = min(block, (transitions - written) // steps)
        rb.extend(_episodes(n_eps, steps, seed + k))
        written += n_eps * steps
        k += 1
    fill_s = time.perf_counter() - t0
    after_fill = proc_memory()
    t0 = time.perf_counter()
    for _ in range(samples):
        batch = rb.sample()
    sample_ms = (time.perf_counter() - t0) / max(samples, 1) * 1e3
    end = proc_memory()
    disk = sum(p.stat().st_size for p in scratch.rglob("*") if p.is_file())
    assert len(rb) == transitions and batch.shape == torch.Size([256])
    return {
        "transitions": transitions, "disk_mib": round(disk / MIB, 1), "fill_seconds": round(fill_s, 2),
        "sample_ms": round(sample_ms, 2), "rss_start_mib": round(start["rss"], 1),
        "rss_after_fill_mib": round(after_fill["rss"], 1), "rss_end_mib": round(end["rss"], 1),
        "rss_end_anon_mib": round(end["anon"], 1), "rss_end_file_mib": round(end["file"], 1),
        "peak_rss_mib": round(end["peak"], 1), "under_2_gib": bool(end["peak"] * MIB < 2 * GIB),
    }


def her_wrap_bug() -> bool:
    """Whether sampling a HER buffer whose storage is full and has wrapped twice raises (torchrl 0.15).

    torchrl 0.15's ``HERReplayBuffer`` keys its episode-end cache on the storage's raw ``_last_cursor``
    (a tensor after ``extend``); once the storage is full, two keys of the same length are compared
    element-wise and ``bool()`` of a tensor raises "Boolean value of Tensor ... is ambiguous".
    """
    from tbc.envs.factory import GoalReward
    from tbc.replay import make_her_buffer

    rb = make_her_buffer(GoalReward(), 120, 8)
    for k in range(4):
        rb.extend(_episodes(1, 50, k))
        try:
            rb.sample()
        except RuntimeError as err:
            if "ambiguous" in str(err):
                return True
            raise
    return False


def apply_her_wrap_workaround() -> None:
    """Key the episode-end cache on the writer's write count (what tbc.replay should do; see the report)."""
    from tbc.replay import EpisodeHERReplayBuffer

    def _storage_cache_key(self, storage):
        return (len(storage), int(self._writer._write_count), bool(getattr(storage, "_is_full", False)))

    EpisodeHERReplayBuffer._storage_cache_key = _storage_cache_key


class _TimeUp(Exception):
    """Raised from the agent-buffer writer when the wall-clock budget is spent (ends ``train_ddpg``)."""


class _Sampler(threading.Thread):
    """Samples (seconds, buffer length, RSS) every ``every`` seconds until stopped; prints each as JSON."""

    def __init__(self, every: float, state: dict[str, Any]) -> None:
        super().__init__(daemon=True)
        self.every, self.state = every, state
        self.samples: list[list[float]] = []
        self.t0 = time.perf_counter()
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.is_set():
            buf = self.state.get("buffer")
            m = proc_memory()
            row = [round(time.perf_counter() - self.t0, 1), len(buf) if buf is not None else 0,
                   self.state.get("written", 0), round(m["rss"], 1), round(m["anon"], 1)]
            self.samples.append(row)
            print(json.dumps({"t": row[0], "buffer": row[1], "written": row[2], "rss_mib": row[3], "anon_mib": row[4]}),
                  flush=True)
            self.stop.wait(self.every)


def run_train(env_id: str, minutes: float, buffer_size: int, every: float, seed: int = 0) -> tuple[dict, dict]:
    """Train DDPG + HER for ``minutes`` of wall time; returns (metrics, curves)."""
    import numpy as np

    import tbc.replay
    from tbc.training import DDPGConfig, train_ddpg

    workaround = her_wrap_bug()
    if workaround:  # without it the run stops with a RuntimeError at the first sample after the second wrap
        apply_her_wrap_workaround()
        assert not her_wrap_bug()
    state: dict[str, Any] = {}
    base = tbc.replay.EpisodeWriter

    class CountingWriter(base):  # train_ddpg imports the writer at call time: record its buffer
        def __init__(self, buffer, **kwargs):
            super().__init__(buffer, **kwargs)
            state["buffer"] = buffer

        def extend(self, batch):
            n = super().extend(batch)
            state["written"] = state.get("written", 0) + n
            if time.perf_counter() - t_start > minutes * 60:
                raise _TimeUp
            return n

    tbc.replay.EpisodeWriter = CountingWriter
    cfg = DDPGConfig(env_id, seed=seed, total_frames=10**9, buffer_size=buffer_size, eval_every=10_000,
                     eval_episodes=10, checkpoint_every=20_000)
    out = Path(tempfile.mkdtemp(prefix="tbc_memory_train_"))
    sampler = _Sampler(every, state)
    t_start = time.perf_counter()
    sampler.start()
    try:
        train_ddpg(cfg, out, progress=False)
    except _TimeUp:
        pass
    finally:
        sampler.stop.set()
        sampler.join()
        tbc.replay.EpisodeWriter = base
        shutil.rmtree(out, ignore_errors=True)
    s = np.array(sampler.samples, dtype=float)  # seconds, buffer len, written, rss, anon
    metrics: dict[str, Any] = {"her_wrap_workaround_applied": workaround, "env": env_id, "buffer_size": buffer_size, "minutes": minutes,
                               "frames_written": int(s[-1, 2]), "rss_start_mib": float(s[0, 3]),
                               "rss_end_mib": float(s[-1, 3]), "rss_max_mib": float(s[:, 3].max())}
    full = np.nonzero(s[:, 1] >= buffer_size)[0]
    if len(full) >= 2:
        i = int(full[0])
        after = s[i:]
        at_full = float(after[0, 3])
        slope = float(np.polyfit(after[:, 0] / 3600.0, after[:, 3], 1)[0])
        metrics.update({
            "seconds_to_full": float(after[0, 0]), "minutes_after_full": round((after[-1, 0] - after[0, 0]) / 60, 2),
            "rss_at_full_mib": at_full, "rss_max_after_full_mib": float(after[:, 3].max()),
            "growth_pct": round(100 * (float(after[:, 3].max()) - at_full) / at_full, 2),
            "end_vs_full_pct": round(100 * (float(after[-1, 3]) - at_full) / at_full, 2),
            "slope_mib_per_hour": round(slope, 2),
            "growth_pct_2h_extrapolated": round(100 * max(slope, 0.0) * 2.0 / at_full, 2),
        })
    else:
        metrics["note"] = "the buffer never filled: run longer or use a smaller --buffer-size"
    curves = {"train/rss_mib": s[:, [0, 3]].tolist(), "train/buffer_len": s[:, [0, 1]].tolist()}
    return metrics, curves


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("buffer", "train"), required=True)
    parser.add_argument("--transitions", type=int, default=1_000_000, help="buffer part: rows written")
    parser.add_argument("--samples", type=int, default=200, help="buffer part: HER batches drawn")
    parser.add_argument("--scratch-dir", type=Path, default=None, help="buffer part: memmap folder (default: temp)")
    parser.add_argument("--minutes", type=float, default=120.0, help="train part: wall-clock minutes")
    parser.add_argument("--env", default="tbc/FetchPush-v0", help="train part: env id")
    parser.add_argument("--buffer-size", type=int, default=20_000, help="train part: agent buffer capacity")
    parser.add_argument("--every", type=float, default=5.0, help="train part: seconds between RSS samples")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-write", action="store_true", help="print the JSON, do not touch results/")
    parser.add_argument("--json-out", type=Path, default=None, help="also write this part's metrics to this file")
    args = parser.parse_args(argv)
    for name in ("transitions", "samples", "buffer_size"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.part == "buffer" and args.transitions % 50:
        parser.error(f"--transitions must be a multiple of the 50-step episode, got {args.transitions}")
    if not args.minutes > 0 or not args.every > 0:
        parser.error("--minutes and --every must be > 0")
    tbc.limit_threads(1)
    curves: dict[str, list] = {}
    if args.part == "buffer":
        scratch = args.scratch_dir or Path(tempfile.mkdtemp(prefix="tbc_memory_buffer_"))
        try:
            result = run_buffer(args.transitions, args.samples, scratch, args.seed)
        finally:
            if args.scratch_dir is None:
                shutil.rmtree(scratch, ignore_errors=True)
    else:
        result, curves = run_train(args.env, args.minutes, args.buffer_size, args.every, args.seed)
    metrics = {f"{args.part}/{k}": v for k, v in result.items()}
    print(json.dumps(metrics, indent=1))
    if args.json_out is not None:
        args.json_out.write_text(json.dumps(metrics, indent=1))
    if not args.no_write:
        previous = RESULTS / "memory.json"  # keep the other part's numbers
        old_m, old_c, commands = {}, {}, {}
        if previous.exists():
            old = json.loads(previous.read_text())
            commands = dict(old.get("commands", {}))
            old_m = {k: v for k, v in old.get("metrics", {}).items() if not k.startswith(args.part + "/")}
            old_c = {k: v for k, v in old.get("curves", {}).items() if not k.startswith(args.part + "/")}
        commands[args.part] = " ".join(["python", "benchmarks/memory.py", *(argv if argv is not None else sys.argv[1:])])
        path = write_result("memory", seeds=[args.seed], metrics={**old_m, **metrics}, curves={**old_c, **curves},
                            extra={"commands": commands})
        print(f"wrote {path}", file=sys.stderr)
    return metrics


if __name__ == "__main__":
    main()
