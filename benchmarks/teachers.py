"""Success rate of every scripted teacher over many episodes on seeds never used for tuning.

Usage: python benchmarks/teachers.py [--episodes 300] [--seed 50000] [--ids tbc/FetchPush-v0 ...]
Writes ``benchmarks/results/teachers.json`` with metrics ``success/<env id>`` (and mean episode steps
to first success, ``steps_to_success/<env id>``).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
from _common import write_result
from tqdm import tqdm

import tbc
import tbc.envs
from tbc.teachers import make_teacher


def evaluate(env_id: str, episodes: int, seed: int) -> tuple[float, float]:
    env = gym.make(env_id)
    teacher = make_teacher(env)
    wins, first_success = [], []
    for ep in tqdm(range(episodes), desc=env_id, leave=False):
        obs, _ = env.reset(seed=seed + ep)
        first, done, t, hit = True, False, 0, None
        while not done:
            obs, _, term, trunc, info = env.step(teacher.act(obs, first=first))
            first, done, t = False, term or trunc, t + 1
            if hit is None and info["is_success"]:
                hit = t
        wins.append(float(info["is_success"]))
        if hit is not None:
            first_success.append(hit)
    return float(np.mean(wins)), float(np.mean(first_success)) if first_success else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=50_000)
    parser.add_argument("--ids", nargs="*", default=None)
    args = parser.parse_args()
    tbc.limit_threads(1)
    ids = args.ids or list(tbc.envs.ENV_IDS)
    metrics, skipped = {}, []
    for env_id in ids:
        try:
            make_teacher(gym.make(env_id))
        except ValueError:
            skipped.append(env_id)
            continue
        success, steps = evaluate(env_id, args.episodes, args.seed)
        metrics[f"success/{env_id}"] = round(success, 4)
        metrics[f"steps_to_success/{env_id}"] = round(steps, 2)
        print(f"{env_id:40s} success {success:.3f}  first success at step {steps:.1f}")
    write_result("teachers", seeds=[args.seed, args.seed + args.episodes - 1], metrics=metrics,
                 extra={"episodes": args.episodes, "no_teacher_yet": skipped})


if __name__ == "__main__":
    main()
