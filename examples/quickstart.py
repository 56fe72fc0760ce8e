"""Quickstart: twin episodes on two envs from one TaskSpec, a TorchRL rollout, frames and a summary.

Usage: python examples/quickstart.py --out runs/quickstart [--episodes 3] [--no-render]

Writes ``<out>/summary.json`` (task specs, start/goal distances, rollout returns) and, unless
``--no-render``, one PNG per env of the first twin start.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np
from tqdm import tqdm

import tbc


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("runs/quickstart"))
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--teacher", default="tbc/FetchPickAndPlace-v0")
    parser.add_argument("--student", default="tbc/FetchPickAndPlaceSphere-v0")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-render", action="store_true")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.seed < 0:
        parser.error(f"--seed must be >= 0, got {args.seed}")
    tbc.limit_threads(1)
    from tbc.envs import ENV_IDS

    for flag, env_id in (("--teacher", args.teacher), ("--student", args.student)):
        if env_id not in ENV_IDS:
            parser.error(f"{flag}: unknown env id {env_id!r}; valid: {list(ENV_IDS)}")
    os.environ.setdefault("MUJOCO_GL", "osmesa")

    import gymnasium as gym
    import torch

    from tbc.envs import make_env

    args.out.mkdir(parents=True, exist_ok=True)
    render_mode = None if args.no_render else "rgb_array"
    teacher = gym.make(args.teacher, render_mode=render_mode)
    student = gym.make(args.student, render_mode=render_mode)
    twins = []
    for ep in tqdm(range(args.episodes), desc="twin resets"):
        obs_t, _ = teacher.reset(seed=args.seed + ep)
        spec = teacher.unwrapped.task_spec
        obs_s, _ = student.reset(seed=args.seed + ep, options={"task": spec})
        top_t, top_s = teacher.unwrapped.robot.table_top_center, student.unwrapped.robot.table_top_center
        twins.append({
            "task": spec.to_dict(),
            "goal_mismatch_m": float(np.abs((obs_t["desired_goal"] - top_t) - (obs_s["desired_goal"] - top_s)).max()),
            "start_mismatch_xy_m": float(np.abs((obs_t["achieved_goal"] - top_t)[:2] - (obs_s["achieved_goal"] - top_s)[:2]).max()),
        })
        if ep == 0 and render_mode:
            from PIL import Image

            Image.fromarray(teacher.render()).save(args.out / "teacher_start.png")
            Image.fromarray(student.render()).save(args.out / "student_start.png")

    env = make_env(args.student)
    env.set_seed(args.seed)
    with torch.no_grad():
        rollout = env.rollout(env.transform[-1].max_steps)
    summary = {
        "teacher": args.teacher,
        "student": args.student,
        "twins": twins,
        "random_rollout": {
            "steps": int(rollout.shape[0]),
            "return": float(rollout["next", "reward"].sum()),
            "success_at_end": float(rollout["next", "is_success"][-1]),
        },
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(f"{len(twins)} twin resets, max goal mismatch {max(t['goal_mismatch_m'] for t in twins):.2e} m; "
          f"wrote {args.out / 'summary.json'}")
    return summary


if __name__ == "__main__":
    main()
