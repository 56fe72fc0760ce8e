"""Where DDPG's wall time goes, and two levers: fused Adam and collection overlapped with updates.

Part ``update``: one DDPG + HER update of the default networks (3 x 256, batch 256) on FetchPush-shaped
data, timed as the trainer runs it (HER sample + :class:`~tbc.objectives.DDPGBCLoss` + both optimiser
steps), with the single-tensor Adam the trainer uses and with ``fused=True``, alternating rounds, median
over rounds.

Part ``train``: :func:`tbc.training.train_ddpg` on ``tbc/FetchPush-v0`` for ``--frames`` steps, same seed,
with ``collector="single"`` (collection and updates take turns on one core) and ``collector="multiasync"``
(one worker process collects the next cycle while the learner updates: two cores). Reported: minutes per
100 k env steps (collection + updates, evaluation excluded) and the share of the learner's time spent
waiting for data.

Usage::

    python benchmarks/update_cost.py [--frames 20000] [--parts update train]

Writes ``benchmarks/results/update_cost.json``. Run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

_HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(_HERE))  # spawned collector workers re-import this script with the parent's sys.path
from _common import write_result  # noqa: E402

sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
import tbc  # noqa: E402


def _update_part(rounds: int, updates: int) -> dict[str, float]:
    import torch

    from tbc.envs import make_env
    from tbc.replay import EpisodeWriter
    from tbc.training.config import DDPGConfig
    from tbc.training.ddpg import TRANSITION_KEYS, _build, _update

    cfg = DDPGConfig("tbc/FetchPush-v0")
    env = make_env(cfg.env_id)
    ac, buffer, loss, _, optim_actor, optim_critic = _build(cfg, env)
    writer = EpisodeWriter(buffer, traj_key=None)
    for _ in range(20):
        writer.extend(env.rollout(50, ac.exploration_policy).unsqueeze(0).select(*TRANSITION_KEYS))
    optims = {
        "single_tensor": (optim_actor, optim_critic),
        "fused": (torch.optim.Adam(loss.actor_network_params.values(True, True), lr=cfg.actor_lr, fused=True),
                  torch.optim.Adam(loss.value_network_params.values(True, True), lr=cfg.critic_lr, fused=True)),
    }
    times: dict[str, list[float]] = {k: [] for k in optims}
    sample_times = []
    for _ in range(rounds):
        for name, (oa, oc) in optims.items():
            t0 = time.perf_counter()
            for _ in range(updates):
                _update(loss, oa, oc, buffer.sample())
            times[name].append((time.perf_counter() - t0) / updates * 1e3)
        t0 = time.perf_counter()
        for _ in range(updates):
            buffer.sample()
        sample_times.append((time.perf_counter() - t0) / updates * 1e3)
    out = {f"update_ms/{k}": round(statistics.median(v), 2) for k, v in times.items()}
    out["sample_ms"] = round(statistics.median(sample_times), 2)
    out["update_speedup_fused"] = round(out["update_ms/single_tensor"] / out["update_ms/fused"], 3)
    return out


def _train_part(frames: int) -> dict[str, float]:
    from tbc.training import DDPGConfig, train_ddpg

    out = {}
    for collector in ("single", "multiasync"):
        cfg = DDPGConfig("tbc/FetchPush-v0", seed=0, total_frames=frames, eval_every=frames, eval_episodes=10,
                         collector=collector)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            res = train_ddpg(cfg, tmp, progress=False)
            wall = time.perf_counter() - t0
        t = res.timings
        work = t["collect"] + t["update"]
        out[f"minutes_per_100k/{collector}"] = round(work / res.frames * 1e5 / 60, 2)
        out[f"share_waiting_for_data/{collector}"] = round(t["collect"] / work, 3)
        out[f"wall_s/{collector}"] = round(wall, 1)
    out["speedup_multiasync"] = round(out["minutes_per_100k/single"] / out["minutes_per_100k/multiasync"], 3)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--parts", nargs="+", default=["update", "train"], choices=["update", "train"])
    parser.add_argument("--frames", type=int, default=20_000)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--updates", type=int, default=100)
    args = parser.parse_args()
    tbc.limit_threads(1)
    metrics: dict[str, float] = {}
    if "update" in args.parts:
        metrics.update(_update_part(args.rounds, args.updates))
        print(metrics)
    if "train" in args.parts:
        metrics.update(_train_part(args.frames))
    path = write_result("update_cost", seeds=[0], metrics=metrics)
    for k, v in metrics.items():
        print(f"{k}: {v}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
