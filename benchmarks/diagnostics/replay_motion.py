"""How often the episodes in a run's replay buffer moved the object, and how often they are sampled.

For each run folder given, reads the agent replay buffer saved in its ``checkpoint.pt`` and reports, per
block of ``--block`` env steps, the share of episodes whose achieved goal moved more than ``--moved`` m
from its start at some step; for a run with ``replay_priority="goal_motion"`` also the share of the
sampler's probability mass that sits on those episodes.

Usage: python benchmarks/diagnostics/replay_motion.py --runs NAME=RUN_DIR [NAME=RUN_DIR ...] [--block 20000]
Writes ``benchmarks/results/replay_motion.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # benchmarks/, for _common
from _common import write_result  # noqa: E402


def motion_shares(checkpoint: Path, episode_len: int, block: int, moved: float) -> dict[str, float]:
    """Moved-episode share per block of steps, and the sampled share of moved episodes (if prioritised)."""
    state = torch.load(checkpoint, map_location="cpu", weights_only=False, mmap=True)
    storage = state["buffer"]["_storage"]
    n = int(storage["_len"])
    ag = torch.as_tensor(storage["_storage"]["achieved_goal"][:n])
    episodes = n // episode_len
    ep = ag[: episodes * episode_len].reshape(episodes, episode_len, -1)
    was_moved = torch.linalg.vector_norm(ep - ep[:, :1], dim=-1).amax(1) > moved
    per_block = block // episode_len
    out = {f"moved_share/steps_{i * block // 1000}k-{(i + 1) * block // 1000}k":
           round(float(was_moved[i * per_block:(i + 1) * per_block].float().mean()), 3)
           for i in range(-(-episodes // per_block))}
    sampler = state["buffer"].get("_sampler") or {}
    if "priority" in sampler:
        prio = torch.as_tensor(sampler["priority"][: episodes * episode_len]).reshape(episodes, episode_len)
        out["sampled_share_of_moved_episodes"] = round(float(prio[was_moved].sum() / prio.sum()), 3)
    out["transitions"] = n
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", nargs="+", required=True, metavar="NAME=RUN_DIR")
    parser.add_argument("--block", type=int, default=20_000, help="env steps per reported block")
    parser.add_argument("--moved", type=float, default=0.01, help="displacement (m) that counts as moved")
    parser.add_argument("--episode-len", type=int, default=50)
    args = parser.parse_args()
    metrics = {}
    for spec in args.runs:
        name, sep, folder = spec.partition("=")
        path = Path(folder) / "checkpoint.pt"
        if not sep or not path.is_file():
            parser.error(f"--runs wants NAME=RUN_DIR with a checkpoint.pt, got {spec!r}")
        for key, value in motion_shares(path, args.episode_len, args.block, args.moved).items():
            metrics[f"{name}/{key}"] = value
        print(name, {k.split("/", 1)[1]: v for k, v in metrics.items() if k.startswith(name + "/")}, flush=True)
    write_result("replay_motion", seeds=[], metrics=metrics,
                 extra={"block": args.block, "moved": args.moved, "episode_len": args.episode_len})


if __name__ == "__main__":
    main()
