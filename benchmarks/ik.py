"""Batched pytorch-kinematics IK of one YuMi arm: accuracy and time per call (issue #4).

For each arm and seed: 256 targets = forward kinematics of random configurations around the ready pose
(0.6 rad per joint, clamped to the limits), solved from the ready pose with 20 iterations and no
restarts, float64, one thread. Reports the share within 5 mm, the worst error and the median time of
one batched call over ``--repeats`` calls.

Usage: python benchmarks/ik.py [--seeds 100 101 102] [--repeats 5]
Writes ``benchmarks/results/ik.json``.
"""

from __future__ import annotations

import argparse
import statistics
import time

from _common import write_result

import tbc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[100, 101, 102])
    parser.add_argument("--targets", type=int, default=256)
    parser.add_argument("--iterations", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    tbc.limit_threads(1)
    import torch

    from tbc.controllers.ik import YumiArmIK

    metrics: dict[str, float] = {}
    for arm in ("l", "r"):
        ik = YumiArmIK(arm, iterations=args.iterations, restarts=0)
        ready = ik.ready_qpos()
        within, worst, times = [], [], []
        for seed in args.seeds:
            gen = torch.Generator().manual_seed(seed)
            noise = 0.6 * torch.randn(args.targets, 7, generator=gen, dtype=torch.float64)
            pos, _ = ik.forward_kinematics(torch.clamp(ready + noise, ik.low, ik.high))
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                q = ik(ready.expand(args.targets, 7), pos)
                times.append(time.perf_counter() - t0)
            err = (ik.forward_kinematics(q)[0] - pos).norm(dim=-1)
            within.append(float((err < 5e-3).double().mean()))
            worst.append(float(err.max()))
        metrics[f"{arm}/within_5mm"] = min(within)
        metrics[f"{arm}/max_error_m"] = max(worst)
        metrics[f"{arm}/ms_per_call"] = 1e3 * statistics.median(times)
        print(arm, metrics[f"{arm}/within_5mm"], metrics[f"{arm}/max_error_m"], metrics[f"{arm}/ms_per_call"])
    write_result("ik", seeds=args.seeds, metrics=metrics,
                 extra={"targets": args.targets, "iterations": args.iterations, "restarts": 0})


if __name__ == "__main__":
    main()
