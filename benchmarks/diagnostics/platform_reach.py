"""Why a translated platform turn cannot work: where the Fetch teacher pushes the plate, against YuMi's reach.

The rotating-platform task starts with the object in the plate's pocket beyond the table corner; each robot's
scripted teacher first turns the plate (pushing it near its end) until the pocket is within reach, then does
the Pick & Place. A translated episode asks the student to reproduce the teacher's *states*; for the turn that
means putting its grasp centre where the teacher's gripper is while it pushes. This script runs both scripted
teachers on the same seeds and measures:

* ``fetch_rotate_outside_yumi_reach``: share of the Fetch teacher's ``rotate``-phase steps whose grip point
  (table frame, xy) lies outside the YuMi-constrained workspace's reach box;
* ``fetch_turn_outside_yumi_reach``: share of the plate angle Fetch turns during those steps;
* ``fetch_turn_rad`` / ``yumi_turn_rad``: the whole turn of the plate over the episode for each teacher;
* ``fetch_push_radius_m`` / ``yumi_push_radius_m``: mean distance of the pushing grip point (grasp centre for
  YuMi) from the hinge during ``rotate``: where along the plate each robot pushes;
* ``fetch_push_on_pocket_arm`` / ``yumi_push_on_pocket_arm``: share of ``rotate`` steps with the grip point on
  the pocket's half of the plate (the rest push the other half);
* ``fetch_success`` / ``yumi_success``: the teachers' own success on these seeds.

Usage::

    python benchmarks/diagnostics/platform_reach.py [--episodes 20] [--seed 8000000] [--name platform_reach]

Writes ``benchmarks/results/<name>.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

_HERE = Path(__file__).resolve().parent.parent  # benchmarks/, for _common
sys.path.insert(0, str(_HERE))
from _common import write_result  # noqa: E402

sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
import tbc  # noqa: E402

FETCH, YUMI = "tbc/FetchPickAndPlacePlatform-v0", "tbc/YumiConstrainedPickAndPlacePlatform-v0"


def _teacher_episode(env, teacher, seed: int) -> tuple[list[tuple[str, np.ndarray, float]], bool]:
    """``(phase, grip point in the table frame, plate angle)`` per step of one scripted episode, and its success."""
    u = env.unwrapped
    obs, _ = env.reset(seed=seed)
    first, done, rows, info = True, False, [], {"is_success": 0.0}
    while not done:
        action = teacher.act(obs, first=first)
        first = False
        obs, _, term, trunc, info = env.step(action)
        done = term or trunc
        rows.append((teacher.phase(0), u.robot.to_table(u.robot.grip_pos(u.data)).copy(), u.task.platform_angle(u.data)))
    return rows, bool(info["is_success"])


def _on_pocket_arm(rows: list[tuple[str, np.ndarray, float]], hinge: np.ndarray) -> float:
    """Share of ``rotate`` steps whose grip point is on the pocket's half of the plate (positive along it)."""
    on = [float(np.dot(g[:2] - hinge, [np.cos(a), np.sin(a)]) > 0) for phase, g, a in rows if phase == "rotate"]
    return float(np.mean(on)) if on else float("nan")


def measure(episodes: int, seed: int) -> dict[str, float]:
    import gymnasium as gym
    from tqdm import tqdm

    import tbc.envs  # noqa: F401
    from tbc.teachers import make_teacher

    if episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    fetch_env, yumi_env = gym.make(FETCH), gym.make(YUMI)
    fetch, yumi = make_teacher(fetch_env), make_teacher(yumi_env)
    ws = yumi_env.unwrapped.robot.workspace
    lo, hi = np.asarray(ws.reach_low[:2]), np.asarray(ws.reach_high[:2])
    hinge = np.asarray(fetch_env.unwrapped.task.hinge_pos)
    acc: dict[str, list[float]] = {k: [] for k in ("out_steps", "out_turn", "fetch_turn", "yumi_turn", "fetch_r",
                                                   "yumi_r", "fetch_pocket", "yumi_pocket", "fetch_ok", "yumi_ok")}
    for s in tqdm(range(seed, seed + episodes), desc="platform episodes"):
        rows, ok = _teacher_episode(fetch_env, fetch, s)
        rot = [(g, a) for phase, g, a in rows if phase == "rotate"]
        if len(rot) < 2:
            raise RuntimeError(f"seed {s}: the Fetch teacher never turned the plate ({len(rot)} rotate steps)")
        outside = np.array([not (np.all(g[:2] >= lo) and np.all(g[:2] <= hi)) for g, _ in rot])
        turn = np.abs(np.diff([a for _, a in rot]))
        acc["out_steps"].append(outside.mean())
        acc["out_turn"].append(turn[outside[1:]].sum() / max(turn.sum(), 1e-9))
        acc["fetch_turn"].append(rows[-1][2] - rows[0][2])
        acc["fetch_r"].append(np.mean([np.linalg.norm(g[:2] - hinge) for g, _ in rot]))
        acc["fetch_pocket"].append(_on_pocket_arm(rows, hinge))
        acc["fetch_ok"].append(ok)
        yrows, yok = _teacher_episode(yumi_env, yumi, s)
        acc["yumi_turn"].append(yrows[-1][2] - yrows[0][2])
        acc["yumi_r"].append(np.mean([np.linalg.norm(g[:2] - hinge) for phase, g, _ in yrows if phase == "rotate"]))
        acc["yumi_pocket"].append(_on_pocket_arm(yrows, hinge))
        acc["yumi_ok"].append(yok)
    mean = {k: float(np.mean(v)) for k, v in acc.items()}
    return {
        "fetch_rotate_outside_yumi_reach": round(mean["out_steps"], 3),
        "fetch_turn_outside_yumi_reach": round(mean["out_turn"], 3),
        "fetch_turn_rad": round(mean["fetch_turn"], 3),
        "yumi_turn_rad": round(mean["yumi_turn"], 3),
        "fetch_push_radius_m": round(mean["fetch_r"], 3),
        "yumi_push_radius_m": round(mean["yumi_r"], 3),
        "fetch_push_on_pocket_arm": round(mean["fetch_pocket"], 3),
        "yumi_push_on_pocket_arm": round(mean["yumi_pocket"], 3),
        "fetch_success": round(mean["fetch_ok"], 3),
        "yumi_success": round(mean["yumi_ok"], 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=8_000_000, help="first episode seed (8 000 000+: tuning seeds)")
    parser.add_argument("--name", default="platform_reach", help="results/<name>.json")
    args = parser.parse_args()
    tbc.limit_threads(1)
    metrics = measure(args.episodes, args.seed)
    path = write_result(args.name, seeds=list(range(args.seed, args.seed + args.episodes)), metrics=metrics)
    for k, v in metrics.items():
        print(f"{k}: {v}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
