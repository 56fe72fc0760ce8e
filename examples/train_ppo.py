"""Train the PPO baseline with the thesis' shaped ("stepped") reward on Fetch Pick & Place.

Usage: python examples/train_ppo.py --frames 1000000 --out runs/ppo_pnp [--seed 0] [--set lr=1e-4 num_envs=16]
       python examples/train_ppo.py --quick        # a 4 000-step smoke run

Writes TorchRL CSV logs (``eval/success``, ``train/episode_return`` ...), ``curve.json``/``curve.png`` and
``checkpoint.pt`` to ``--out``; re-running the same command resumes from the checkpoint.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import tbc
from tbc.cli import parse_overrides


def main(argv: list[str] | None = None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="tbc/FetchPickAndPlace-v0")
    parser.add_argument("--frames", type=int, default=1_000_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/ppo"))
    parser.add_argument("--eval-every", type=int, default=50_000)
    parser.add_argument("--eval-episodes", type=int, default=100)
    parser.add_argument("--checkpoint-every", type=int, default=100_000)
    parser.add_argument("--quick", action="store_true", help="4 000 steps, 2 envs, 5 evaluation episodes")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                        help="other PPOConfig fields, values as JSON (e.g. lr=1e-4)")
    args = parser.parse_args(argv)
    tbc.limit_threads(1)
    from tbc.training.ppo import PPOConfig, train_ppo

    try:
        overrides = parse_overrides(args.set)
    except ValueError as err:
        parser.error(str(err))
    base = {"env_id": args.env, "seed": args.seed, "total_frames": args.frames, "eval_every": args.eval_every,
            "eval_episodes": args.eval_episodes, "checkpoint_every": args.checkpoint_every}
    if args.quick:
        base.update(total_frames=4000, num_envs=2, steps_per_env=100, minibatch_size=100, eval_every=2000,
                    eval_episodes=5, checkpoint_every=0)
    try:
        cfg = PPOConfig.from_dict({**base, **overrides})
    except (TypeError, ValueError) as err:
        parser.error(str(err))
    result = train_ppo(cfg, args.out)
    print(f"final success {result.curve[-1][1]:.2f} after {result.frames} steps; curve in {args.out / 'curve.png'}")
    return result


if __name__ == "__main__":
    main()
