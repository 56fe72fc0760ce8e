"""Twin-dataset throughput: the process pool vs TorchRL collectors (and Ray), same workers, in one run.

Usage: python benchmarks/twin_backends.py [--episodes 200] [--workers 2] [--backends pool collector ray]
Generates ``--episodes`` twin episodes of Fetch -> YuMi-constrained Pick & Place
(``tbc/FetchPickAndPlace-v0`` -> ``tbc/YumiConstrainedPickAndPlace-v0``) with each backend of
:class:`tbc.data.TwinConfig` into a fresh folder under ``runs/twin_backends`` and times the whole call
(worker start-up included, as a user sees it). All backends make the same dataset (checked here).
Writes ``benchmarks/results/twin_backends.json`` with ``episodes_per_s/<backend>``.
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

from _common import write_result

import tbc

RUNS = Path(__file__).resolve().parent.parent / "runs" / "twin_backends"
PAIR = ("tbc/FetchPickAndPlace-v0", "tbc/YumiConstrainedPickAndPlace-v0")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--chunk-size", type=int, default=25)
    parser.add_argument("--backends", nargs="*", default=["pool", "collector", "ray"], choices=["pool", "collector", "ray"])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    tbc.limit_threads(1)
    import torch

    from tbc.data import TwinConfig, generate_twins

    metrics: dict[str, float] = {}
    datasets = {}
    for backend in args.backends:
        out = RUNS / backend
        shutil.rmtree(out, ignore_errors=True)
        cfg = TwinConfig(*PAIR, n_episodes=args.episodes, seed=args.seed, workers=args.workers,
                         chunk_size=args.chunk_size, backend=backend)
        ray_init = 0.0
        if backend == "ray":  # a local Ray started here, as a cluster would be up already: timed apart
            import ray

            t0 = time.perf_counter()
            ray.init(num_cpus=args.workers, include_dashboard=False, _node_ip_address="127.0.0.1",
                     log_to_driver=False, configure_logging=False)
            ray_init = time.perf_counter() - t0
        t0 = time.perf_counter()
        datasets[backend] = generate_twins(cfg, out, progress=False)
        seconds = time.perf_counter() - t0
        if backend == "ray":
            ray.shutdown()
            metrics["ray_init_s"] = round(ray_init, 2)
        metrics[f"episodes_per_s/{backend}"] = round(args.episodes / seconds, 2)
        metrics[f"seconds/{backend}"] = round(seconds, 2)
        print(f"{backend:10s} {args.episodes / seconds:7.2f} episodes/s ({seconds:.1f} s)", flush=True)
    first = datasets[args.backends[0]].data
    same = all(torch.equal(first.get(k), ds.data.get(k)) for ds in datasets.values()
               for k in first.keys(include_nested=True, leaves_only=True))
    path = write_result("twin_backends", seeds=[args.seed], metrics=metrics,
                        extra={"pair": list(PAIR), "episodes": args.episodes, "workers": args.workers,
                               "chunk_size": args.chunk_size, "identical_datasets": same})
    print(f"identical datasets: {same}; wrote {path}")


if __name__ == "__main__":
    main()
