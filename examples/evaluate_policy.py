"""Evaluate a trained policy (a ``train_from_scratch.py`` or ``train_tbc.py`` run) on fixed seeds.

Usage: python examples/evaluate_policy.py --run runs/scratch_push [--episodes 100] [--seed 2000000]
       [--out eval.json] [--filmstrip episode.png]

Loads the deterministic actor from the run's ``checkpoint.pt`` (:func:`tbc.training.load_policy`), runs
``--episodes`` episodes on seeds ``--seed ...`` (by default 2 000 000+, apart from the 1 000 000+ that
training evaluates on) and prints success at the last step, the final object-goal distance and the
closest gripper-object distance. ``--out`` writes them as JSON; ``--filmstrip`` renders the first episode
as one PNG (offscreen: ``MUJOCO_GL=osmesa`` or ``egl``).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import tbc


def _filmstrip(policy, env_id: str, seed: int, path: Path, frames: int = 8) -> None:
    """Render ``frames`` evenly spaced frames of one deterministic episode side by side into ``path``."""
    import gymnasium as gym
    import numpy as np
    from PIL import Image

    from tbc.training import episode_steps

    env = gym.make(env_id, render_mode="rgb_array")
    images = [env.render() for _ in episode_steps(policy, env, seed)]
    env.close()
    picks = np.linspace(0, len(images) - 1, frames).round().astype(int)
    tmp = path.with_name(path.name + ".tmp")
    Image.fromarray(np.concatenate([images[i] for i in picks], axis=1)).save(tmp, format="PNG")
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True, help="run folder (or checkpoint file) of a trained policy")
    parser.add_argument("--env", default=None, help="env id (default: the run's own env)")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=2_000_000, help="first evaluation seed")
    parser.add_argument("--out", type=Path, default=None, help="write the metrics to this JSON file")
    parser.add_argument("--filmstrip", type=Path, default=None, help="render the first episode to this PNG")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.seed < 0:
        parser.error(f"--seed must be >= 0, got {args.seed}")
    if args.filmstrip is not None:  # before MuJoCo is imported: it picks its GL backend then
        os.environ.setdefault("MUJOCO_GL", "osmesa")
    tbc.limit_threads(1)
    from tbc.training import evaluate_policy, load_policy

    try:
        policy = load_policy(args.run)
    except (FileNotFoundError, ValueError) as err:
        parser.error(str(err))
    env_id = args.env or policy.tbc_config.env_id
    metrics = evaluate_policy(policy, env_id, episodes=args.episodes, seed=args.seed)
    summary = {"run": str(args.run), "env_id": env_id, "trained_frames": policy.tbc_frames,
               "episodes": args.episodes, "seed": args.seed, **metrics}
    print(f"{env_id}: success {metrics['success']:.3f} over {args.episodes} episodes (seeds {args.seed}+), "
          f"final object-goal distance {metrics['final_distance']:.3f} m, after {policy.tbc_frames} online training steps")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.out.with_name(args.out.name + ".tmp")
        tmp.write_text(json.dumps(summary, indent=2))
        os.replace(tmp, args.out)
    if args.filmstrip is not None:
        args.filmstrip.parent.mkdir(parents=True, exist_ok=True)
        _filmstrip(policy, env_id, args.seed, args.filmstrip)
        print(f"first episode rendered to {args.filmstrip}")
    return summary


if __name__ == "__main__":
    main()
