"""What exploration noise leaves of a good policy: the scripted teacher's success under DDPG's exploration.

The Fetch Pick & Place teacher's actions go through the library's own exploration module
(:class:`tbc.modules.GaussianEpsilonRandomModule`: Gaussian noise ``--sigma``, then with probability
``random_eps`` a uniform random action, gripper included), as a DDPG + HER run's collection would apply
them to its policy. Success is split into goals in the air (more than 1 cm above the object's start) and
on the table, as in ``benchmarks/diagnostics/eval_failures.py``; ``lifted`` is the share of episodes whose object rose
more than 5 cm at some step. Usage:

    python benchmarks/diagnostics/teacher_exploration.py [--env tbc/FetchPickAndPlace-v0] [--episodes 200]
        [--sigma 0.2] [--eps 0 0.02 0.05 0.1 0.2 0.3] [--seed 50000]

Writes ``benchmarks/results/teacher_exploration.json`` with metrics ``<kind>/eps<value>`` for ``kind`` in
``success``, ``success_air``, ``success_table`` and ``lifted``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # benchmarks/, for _common
from _common import write_result  # noqa: E402
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type
from tqdm import tqdm

import tbc
import tbc.envs  # noqa: F401  (registers the ids)
from tbc.modules.actor_critic import GaussianEpsilonRandomModule
from tbc.teachers import make_teacher


def run(env_id: str, episodes: int, seed: int, sigma: float, eps: float) -> dict[str, float]:
    env = gym.make(env_id)
    teacher = make_teacher(env)
    explore = GaussianEpsilonRandomModule(sigma=sigma, random_eps=eps)
    torch.manual_seed(seed)
    wins, air, lifted = [], [], []
    for ep in tqdm(range(episodes), desc=f"random_eps={eps}", leave=False):
        obs, _ = env.reset(seed=seed + ep)
        z0 = float(obs["achieved_goal"][2])
        air.append(float(obs["desired_goal"][2]) > z0 + 0.01)
        rise, first, done = 0.0, True, False
        while not done:
            action = torch.as_tensor(teacher.act(obs, first=first), dtype=torch.float32)[None]
            with set_exploration_type(ExplorationType.RANDOM):
                action = explore(TensorDict({"action": action}, [1]))["action"][0].numpy()
            obs, _, term, trunc, info = env.step(action)
            first, done = False, term or trunc
            rise = max(rise, float(obs["achieved_goal"][2]) - z0)
        wins.append(float(info["is_success"]))
        lifted.append(rise > 0.05)
    wins, air, lifted = np.array(wins), np.array(air), np.array(lifted)
    return {"success": float(wins.mean()), "success_air": float(wins[air].mean()),
            "success_table": float(wins[~air].mean()), "lifted": float(lifted.mean()),
            "episodes_air": int(air.sum())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="tbc/FetchPickAndPlace-v0")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--sigma", type=float, default=0.2)
    parser.add_argument("--eps", type=float, nargs="+", default=[0.0, 0.02, 0.05, 0.1, 0.2, 0.3])
    parser.add_argument("--seed", type=int, default=50_000)
    args = parser.parse_args()
    tbc.limit_threads(1)
    metrics, episodes_air = {}, None
    for eps in args.eps:
        res = run(args.env, args.episodes, args.seed, args.sigma, eps)
        episodes_air = res.pop("episodes_air")
        for kind, value in res.items():
            metrics[f"{kind}/eps{eps:g}"] = round(value, 4)
        print(f"random_eps={eps:<5g} success {res['success']:.3f} air {res['success_air']:.3f} "
              f"table {res['success_table']:.3f} lifted {res['lifted']:.3f}")
    write_result("teacher_exploration", seeds=[args.seed, args.seed + args.episodes - 1], metrics=metrics,
                 extra={"env": args.env, "episodes": args.episodes, "episodes_air": episodes_air,
                        "sigma": args.sigma, "random_eps": args.eps})


if __name__ == "__main__":
    main()
