"""Why trained policies fail: each run's deterministic policy on its fixed evaluation episodes, failures sorted.

For every run folder given, :func:`tbc.training.load_policy` reloads the policy and it plays the run's own
evaluation episodes (``eval_seed ...``, ``eval_episodes`` of them, as in training). A failure (object not
within the env's threshold of the goal at the last step) is

* ``lost``: the object was within the threshold at some earlier step (pushed past, or dragged away);
* ``near``: never within it, but less than twice the threshold away at the end (stopped short);
* ``far``: never within it and farther than that.

Also reported: how many failing episodes two runs share (same seeds), to tell hard episodes from
imprecise policies, and, where some goals lie above the object's start (Pick & Place: half of them in
the air), the success on those (``success_air``, goal more than 1 cm above the object's start height) and
on the others (``success_table``).

Usage: python benchmarks/diagnostics/eval_failures.py --runs NAME=RUN_DIR [NAME=RUN_DIR ...] [--episodes 100]
    [--name eval_failures]
Writes ``benchmarks/results/<name>.json``.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # benchmarks/, for _common
from _common import write_result  # noqa: E402

import tbc

AIR_HEIGHT = 0.01  # m: a goal this far above the object's start height is "in the air"


def _episodes(policy, env_id: str, seed: int, episodes: int) -> list[dict]:
    import gymnasium as gym

    from tbc.training import episode_steps

    env = gym.make(env_id)
    threshold = float(env.unwrapped.distance_threshold)
    rows = []
    for ep in range(episodes):
        closest, goal = np.inf, None
        for t, obs, info in episode_steps(policy, env, seed + ep):  # noqa: B007 (the last info is read below)
            if t == 0:
                goal = obs["desired_goal"].copy()
                height = float(goal[2] - obs["achieved_goal"][2]) if goal.shape[-1] == 3 else 0.0
            else:
                closest = min(closest, float(np.linalg.norm(obs["achieved_goal"] - goal)))
        final = float(np.linalg.norm(obs["achieved_goal"] - goal))
        if info["is_success"]:
            kind = "success"
        elif closest < threshold:
            kind = "lost"
        else:
            kind = "near" if final < 2 * threshold else "far"
        rows.append({"episode": ep, "kind": kind, "final_distance": final, "closest_distance": closest,
                     "goal_height": height})
    env.close()
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", nargs="+", required=True, metavar="NAME=RUN_DIR")
    parser.add_argument("--episodes", type=int, default=None, help="default: the run's eval_episodes")
    parser.add_argument("--name", default="eval_failures", help="results/<name>.json")
    args = parser.parse_args()
    runs = {}
    for item in args.runs:
        name, sep, path = item.partition("=")
        if not sep or not name or not Path(path).is_dir():
            parser.error(f"--runs takes NAME=RUN_DIR with an existing folder, got {item!r}")
        runs[name] = Path(path)
    tbc.limit_threads(1)
    from tbc.training import load_policy

    metrics, failing, episodes_of = {}, {}, {}
    for name, path in runs.items():
        policy = load_policy(path)
        cfg = policy.tbc_config
        n = args.episodes or cfg.eval_episodes
        rows = _episodes(policy, cfg.env_id, cfg.eval_seed, n)
        episodes_of[name] = rows
        metrics[f"{name}/success"] = float(np.mean([r["kind"] == "success" for r in rows]))
        metrics[f"{name}/trained_frames"] = policy.tbc_frames
        for kind in ("lost", "near", "far"):
            metrics[f"{name}/failures_{kind}"] = sum(r["kind"] == kind for r in rows)
        air = [r["goal_height"] > AIR_HEIGHT for r in rows]
        if any(air):
            for label, group in (("air", [r for r, a in zip(rows, air, strict=True) if a]),
                                 ("table", [r for r, a in zip(rows, air, strict=True) if not a])):
                metrics[f"{name}/episodes_{label}"] = len(group)
                if group:
                    metrics[f"{name}/success_{label}"] = float(np.mean([r["kind"] == "success" for r in group]))
        failing[name] = {r["episode"] for r in rows if r["kind"] != "success"}
        print(name, {k.split("/", 1)[1]: v for k, v in metrics.items() if k.startswith(name + "/")}, flush=True)
    for a, b in itertools.combinations(runs, 2):
        metrics[f"shared_failures/{a}/{b}"] = len(failing[a] & failing[b])
    write_result(args.name, seeds=[], metrics=metrics,
                 extra={"runs": {k: str(v) for k, v in runs.items()}, "episodes": episodes_of})


if __name__ == "__main__":
    main()
