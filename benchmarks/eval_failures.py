"""Why trained policies fail: each run's deterministic policy on its fixed evaluation episodes, failures sorted.

For every run folder given, :func:`tbc.training.load_policy` reloads the policy and it plays the run's own
evaluation episodes (``eval_seed ...``, ``eval_episodes`` of them, as in training). A failure (object not
within the env's threshold of the goal at the last step) is

* ``lost``: the object was within the threshold at some earlier step (pushed past, or dragged away);
* ``near``: never within it, but less than twice the threshold away at the end (stopped short);
* ``far``: never within it and farther than that.

Also reported: how many failing episodes two runs share (same seeds), to tell hard episodes from
imprecise policies.

Usage: python benchmarks/eval_failures.py --runs NAME=RUN_DIR [NAME=RUN_DIR ...] [--episodes 100]
Writes ``benchmarks/results/eval_failures.json``.
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

import numpy as np
from _common import write_result

import tbc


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
            else:
                closest = min(closest, float(np.linalg.norm(obs["achieved_goal"] - goal)))
        final = float(np.linalg.norm(obs["achieved_goal"] - goal))
        if info["is_success"]:
            kind = "success"
        elif closest < threshold:
            kind = "lost"
        else:
            kind = "near" if final < 2 * threshold else "far"
        rows.append({"episode": ep, "kind": kind, "final_distance": final, "closest_distance": closest})
    env.close()
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", nargs="+", required=True, metavar="NAME=RUN_DIR")
    parser.add_argument("--episodes", type=int, default=None, help="default: the run's eval_episodes")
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
        failing[name] = {r["episode"] for r in rows if r["kind"] != "success"}
        print(name, {k.split("/", 1)[1]: v for k, v in metrics.items() if k.startswith(name + "/")}, flush=True)
    for a, b in itertools.combinations(runs, 2):
        metrics[f"shared_failures/{a}/{b}"] = len(failing[a] & failing[b])
    write_result("eval_failures", seeds=[], metrics=metrics,
                 extra={"runs": {k: str(v) for k, v in runs.items()}, "episodes": episodes_of})


if __name__ == "__main__":
    main()
