"""Collection throughput: frames/s of the single-process collector vs 1 and 2 local Ray workers, in one run.

Usage: python benchmarks/collectors.py [--frames 4000] [--backends single ray1 ray2 multisync2]
FetchPush (``tbc/FetchPush-v0``), the DDPG exploration policy with the default networks (3 x 256), as
``train_ddpg`` collects: whole episodes (``reset_at_each_iter``), ``--batch`` frames per batch split over
the workers, the learner's weights pushed to the workers after every batch (TorchRL weight-sync
schemes). One warm-up batch per backend is not timed; Ray's start-up is reported apart
(``ray_init_s``). Ray runs locally (``num_cpus`` = workers, loopback, no dashboard). Writes
``benchmarks/results/collectors.json`` with ``frames_per_s/<backend>``.
"""

from __future__ import annotations

import argparse
import time

from _common import write_result

import tbc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=4000, help="timed frames per backend")
    parser.add_argument("--batch", type=int, default=200, help="frames per batch (whole episodes per worker)")
    parser.add_argument("--backends", nargs="*", default=["single", "ray1", "ray2", "multisync2"])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    tbc.limit_threads(1)
    import ray
    import torch
    from torchrl.envs.utils import ExplorationType

    from tbc.collectors import EnvFactory, make_collector, sync_policy_weights
    from tbc.modules import make_ddpg_actor_critic

    torch.manual_seed(args.seed)
    ac = make_ddpg_actor_critic(25, 3, 4)
    metrics: dict[str, float] = {}
    if any(b.startswith("ray") for b in args.backends):
        t0 = time.perf_counter()
        ray.init(num_cpus=max(int(b[3:]) for b in args.backends if b.startswith("ray")), include_dashboard=False,
                 _node_ip_address="127.0.0.1", log_to_driver=False, configure_logging=False)
        metrics["ray_init_s"] = round(time.perf_counter() - t0, 2)
    try:
        for name in args.backends:
            backend = "single" if name == "single" else name.rstrip("0123456789")
            workers = 1 if name == "single" else int(name[len(backend):])
            t0 = time.perf_counter()
            collector = make_collector(EnvFactory("tbc/FetchPush-v0", threads=None if backend == "single" else 1),
                                       ac.exploration_policy, frames_per_batch=args.batch, backend=backend,
                                       num_workers=workers, reset_at_each_iter=True,
                                       exploration_type=ExplorationType.RANDOM, auto_register_policy_transforms=False)
            collector.set_seed(args.seed)
            it = iter(collector)
            next(it)  # warm-up: workers up, first episode done
            startup = time.perf_counter() - t0
            frames, t0 = 0, time.perf_counter()
            while frames < args.frames:
                frames += next(it).numel()
                sync_policy_weights(collector, ac.exploration_policy)
            rate = frames / (time.perf_counter() - t0)
            collector.shutdown()
            metrics[f"frames_per_s/{name}"] = round(rate, 1)
            metrics[f"startup_s/{name}"] = round(startup, 2)
            print(f"{name:12s} {rate:8.1f} frames/s (start-up {startup:.1f} s)", flush=True)
    finally:
        if ray.is_initialized():
            ray.shutdown()
    path = write_result("collectors", seeds=[args.seed], metrics=metrics,
                        extra={"env_id": "tbc/FetchPush-v0", "frames_per_batch": args.batch,
                               "timed_frames": args.frames, "policy": "DDPG exploration policy, hidden 3 x 256"})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
