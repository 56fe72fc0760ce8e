"""Where translated episodes fail: for each failure, the teacher's phase when the student lost its object.

Runs translated episodes (teacher scripted, ``CrossDecode``, student tracker) on the given seeds and
sorts every failure (student's object not within the env's threshold of the goal at the last step):

* ``lost_in/<phase>``: the object was within the threshold at some step; ``<phase>`` is the scripted
  teacher's phase at the step it left for the last time (``hold``: the teacher had finished);
* ``never_reached``: it never was.

On Push tasks it also breaks the episodes down by push direction (``_common.by_push_direction``).

Usage: python benchmarks/zero_shot_failures.py --model PATH [PATH ...] [--task Push] [--episodes 60]
[--eval-seed 8000000] [--recipe NAME] [--translation KEY=VALUE ...] [--name zero_shot_failures]
Several ``--model`` paths are translated as their :class:`~tbc.models.PairedAutoencoderEnsemble` (the mean
of the members' cross-decoded states). Every model must have been trained on the ``--teacher`` and
``--student`` robots (their layouts are checked). Writes ``benchmarks/results/<name>.json``.
"""

from __future__ import annotations

import argparse
import collections
from pathlib import Path

import numpy as np
import torch
from _common import add_translation_arguments, by_push_direction, translation_from_args, write_result

import tbc


def sort_failures(episodes, threshold: float) -> dict[str, int]:
    """Counts of ``success``, ``never_reached`` and ``lost_in/<phase>`` over translated episodes."""
    counts: collections.Counter[str] = collections.Counter()
    for ep in episodes:
        if ep.success:
            counts["success"] += 1
            continue
        t = ep.transitions
        dist = torch.linalg.vector_norm(t["next", "achieved_goal"] - t["desired_goal"], dim=-1).numpy()
        inside = np.flatnonzero(dist < threshold)
        if len(inside) == 0:
            counts["never_reached"] += 1
            continue
        left = min(int(inside[-1]) + 1, len(dist) - 1)  # the step whose action took it out for good
        phase = ep.teacher_phases[left] if ep.teacher_phases else "unknown"
        counts[f"lost_in/{phase}"] += 1
    return dict(counts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, nargs="+", required=True,
                        help="a shared-space model, or several: translated as their ensemble")
    parser.add_argument("--teacher", default="Fetch")
    parser.add_argument("--student", default="YumiConstrained")
    parser.add_argument("--task", default="Push")
    parser.add_argument("--episodes", type=int, default=60)
    parser.add_argument("--eval-seed", type=int, default=8_000_000, help="8 000 000+: the tuning seeds")
    add_translation_arguments(parser)
    parser.add_argument("--name", default="zero_shot_failures")
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    translation = translation_from_args(parser, args)
    tbc.limit_threads(1)
    from tbc.envs.registry import ROBOTS
    from tbc.models import load_translation_model
    from tbc.pipeline import build_translator

    for robot in (args.teacher, args.student):
        if robot not in ROBOTS:
            parser.error(f"unknown robot {robot!r} (--teacher/--student); valid robots: {sorted(ROBOTS)}")
    try:
        model = load_translation_model(args.model, {"robot_a": args.teacher, "robot_b": args.student})
    except (FileNotFoundError, ValueError) as err:
        parser.error(f"--model: {err}")
    tr = build_translator(*translation.ids(args.teacher, args.student, args.task), model, **translation.options())
    threshold = float(tr.student_env.unwrapped.distance_threshold)
    seeds = range(args.eval_seed, args.eval_seed + args.episodes)
    episodes = [tr.run(s) for s in seeds]
    counts = sort_failures(episodes, threshold)
    key = f"{args.teacher.lower()}_to_{args.student.lower()}/{args.task.lower()}"
    metrics = {f"{key}/{k}": v for k, v in sorted(counts.items())}
    metrics[f"{key}/success_last"] = counts.get("success", 0) / args.episodes
    metrics[f"{key}/success_any"] = float(np.mean([ep.success_any for ep in episodes]))
    if translation.retry:
        metrics[f"{key}/retried_episodes"] = sum(ep.retries > 0 for ep in episodes)
    if args.task.startswith("Push"):  # per push direction (world-frame vectors: the same in the table frame)
        rows = []
        for ep in episodes:
            t = ep.transitions
            goal, start, end = (t[k].numpy()[..., :2] for k in ("desired_goal", "achieved_goal", ("next", "achieved_goal")))
            rows.append((ep.success, ep.success_any, goal[0] - start[0], end[-1] - goal[-1]))
        metrics.update(by_push_direction(f"{key}/by_direction", rows))
    print(metrics, flush=True)
    write_result(args.name, seeds=[args.eval_seed], metrics=metrics,
                 extra={"model": str(args.model[0]) if len(args.model) == 1 else [str(p) for p in args.model], **translation.to_dict(), "protocol": translation.protocol, "episodes": args.episodes, "threshold": threshold})


if __name__ == "__main__":
    main()
