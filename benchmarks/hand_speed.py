"""Env step rate of every tbc Hand env vs gymnasium-robotics' own HandManipulateBlock-v1, in one run.

Rounds alternate between the reference and each Hand env so machine noise hits both alike; the ratio is
the median over rounds of (env rate / reference rate in the same round). Random actions, one process.
The bar (issue 5) is a ratio >= 0.6.

Usage: python benchmarks/hand_speed.py [--steps 2000] [--rounds 5] [--ids tbc/HandPush-v0 ...]
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import gymnasium_robotics
import numpy as np
from _common import write_result

import tbc
import tbc.envs

REFERENCE = "HandManipulateBlock-v1"
HAND_IDS = [i for i in tbc.envs.ENV_IDS if i.startswith("tbc/Hand")]


def rate(env, steps: int, rng: np.random.Generator) -> float:
    """Random-action env steps per second (resets inside the timed loop, as training would see them)."""
    env.reset(seed=int(rng.integers(1 << 30)))
    actions = rng.uniform(-1, 1, size=(steps, *env.action_space.shape)).astype(np.float32)
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--ids", nargs="*", default=HAND_IDS)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    tbc.limit_threads(1)
    gym.register_envs(gymnasium_robotics)
    rng = np.random.default_rng(args.seed)
    ref = gym.make(REFERENCE)
    envs = {i: gym.make(i) for i in args.ids}
    rates = {i: [] for i in envs}
    ratios = {i: [] for i in envs}
    ref_rates = []
    for _ in range(args.rounds):
        for env_id, env in envs.items():
            r_ref = rate(ref, args.steps, rng)
            r = rate(env, args.steps, rng)
            ref_rates.append(r_ref)
            rates[env_id].append(r)
            ratios[env_id].append(r / r_ref)
    metrics = {f"steps_per_s/{REFERENCE}": statistics.median(ref_rates)}
    for env_id in envs:
        metrics[f"steps_per_s/{env_id}"] = statistics.median(rates[env_id])
        metrics[f"ratio_vs_reference/{env_id}"] = statistics.median(ratios[env_id])
    path = write_result("hand_speed", seeds=[args.seed], metrics={k: round(v, 3) for k, v in metrics.items()},
                        extra={"reference": REFERENCE, "steps_per_round": args.steps, "rounds": args.rounds, "bar": 0.6})
    for k, v in metrics.items():
        print(f"{k:55s} {v:9.2f}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
