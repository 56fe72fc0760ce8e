"""Train DDPG + HER from scratch on a tbc env (the baseline TBC has to beat).

Usage: python examples/train_from_scratch.py --env tbc/FetchPush-v0 --frames 200000 --out runs/scratch_push
       [--seed 0] [--recipe fetch_push] [--set batch_size=512 updates_per_cycle=80]

``--recipe`` starts from a measured preset of :mod:`tbc.recipes.scratch` (e.g. ``fetch_push``: goal-motion
replay and 2 x 256 networks); ``--set`` overrides it. Without it the run uses the 2018 HER-baselines defaults.

Writes TorchRL CSV logs, ``curve.json``/``curve.png`` and ``checkpoint.pt`` to ``--out``; re-running the
same command resumes from the checkpoint.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import tbc
from tbc.cli import parse_overrides, success_level
from tbc.recipes.scratch import SCRATCH_RECIPES, ScratchRecipe


def main(argv: list[str] | None = None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default=None,
                        help="env id (default: the recipe's env, or tbc/FetchPush-v0 without --recipe)")
    parser.add_argument("--frames", type=int, default=200_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/scratch"))
    parser.add_argument("--eval-every", type=int, default=10_000)
    parser.add_argument("--eval-episodes", type=int, default=100)
    parser.add_argument("--checkpoint-every", type=int, default=20_000)
    parser.add_argument("--stop-at", type=success_level, default=None, metavar="SUCCESS",
                        help="stop after the first evaluation at or above SUCCESS (the run stays resumable)")
    parser.add_argument("--recipe", default=None, choices=sorted(SCRATCH_RECIPES),
                        help="start from a measured preset (tbc.recipes.scratch); --set overrides it")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                        help="other DDPGConfig fields, values as JSON (e.g. batch_size=512)")
    args = parser.parse_args(argv)
    tbc.limit_threads(1)
    from tbc.training import train_ddpg

    try:
        overrides = parse_overrides(args.set)
    except ValueError as err:
        parser.error(str(err))
    if args.seed < 0:
        parser.error(f"--seed must be >= 0, got {args.seed}")
    try:
        base = SCRATCH_RECIPES[args.recipe] if args.recipe else ScratchRecipe("tbc/FetchPush-v0")
        run = {"seed": args.seed, "total_frames": args.frames, "eval_every": args.eval_every,
               "eval_episodes": args.eval_episodes, "checkpoint_every": args.checkpoint_every}
        if args.env:
            run["env_id"] = args.env
        cfg = base.config(**{**run, **overrides})
    except (TypeError, ValueError) as err:
        parser.error(str(err))
    result = train_ddpg(cfg, args.out, stop_at_success=args.stop_at)
    print(f"final success {result.curve[-1][1]:.2f} after {result.frames} steps; curve in {args.out / 'curve.png'}")
    return result


if __name__ == "__main__":
    main()
