"""Zero-shot transfer with an *exact* translation: what the tracker makes of the teacher's own path.

The learned translation (``zero_shot.py``) decodes where the student's grasp point should be. Here it is
replaced by an oracle: the student's grasp-centre target is the teacher's grip point itself, carried from
the teacher's table frame into the student's (the two scenes differ by a translation), with the gripper gap
held at a fixed value (a pusher's closed gap). No learning is involved, so this is what a tracking
controller makes of the teacher's path reproduced exactly: where the oracle fails, the tracker and the two
bodies are the limit of path-following, not the shared space. It is not an upper bound on learned
translations, which may move the student differently from the teacher (better or worse).

``--pusher-gaps`` adds runs in which YuMi pushes with **one** gripper: that gripper on the teacher's grip
point, the other ``gap`` m away along y, on the side towards which the object has to move in y (chosen once
per episode from the start and the goal), instead of the two grippers side by side around the grip point.

Usage: python benchmarks/zero_shot_oracle.py [--tasks Push] [--feedforwards 0 1] [--gains 0.5]
    [--pusher-gaps 0.18] [--episodes 300] [--eval-seed 9000000]
Writes ``benchmarks/results/<name>.json``: ``oracle/<teacher>_to_<student>/<task>/<run>/success_last`` and
``/success_any`` (``<run>``: ``ff<f>_gain<g>``, with ``_pusher<gap>`` for the one-gripper runs), and per push
direction (the angle between the start-to-goal line and the x axis, folded into 0-90 degrees; episodes whose
goal is within 5 cm of the start left out) ``/<run>/angle<lo>-<hi>/success_last``, ``/along_median`` (the
final object-to-goal error along the push line, > 0: pushed past) and ``/lateral_abs_median``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from _common import by_push_direction, write_result
from tensordict import TensorDictBase

import tbc  # noqa: F401  (registers the env ids)


class TeacherPathOracle:
    """A stand-in for :class:`~tbc.transforms.CrossDecode`: the teacher's grip point, in the student's frame.

    Writes the YuMi-constrained tracker's parts (grasp centre, left and right gripper targets at ``gap``).
    With ``side`` = +1 / -1 the right / left gripper goes on the teacher's grip point and the grasp centre
    lies ``gap / 2`` beside it (a one-gripper push); 0: the grasp centre on the grip point.
    """

    side = 0.0

    def __init__(self, teacher_env, student_env, gap: float, pusher_of=None) -> None:
        from tbc.controllers.tracking import tracker_parts

        self.teacher, self.student = teacher_env.unwrapped.robot, student_env.unwrapped.robot
        self.teacher_env = teacher_env
        self.gap = float(gap)
        self.parts = tracker_parts(self.student.name)
        self.pusher_of = pusher_of  # a teacher with ``pusher_point``: follow that instead of the grip point

    def __call__(self, td: TensorDictBase) -> TensorDictBase:
        from tbc.controllers.diff_ik import pusher_gripper_targets

        if self.pusher_of is not None:
            grip = self.pusher_of.pusher_point(td.get("observation")[0].numpy(), td.get("desired_goal")[0].numpy())
        else:
            grip = self.teacher.grip_pos(self.teacher_env.unwrapped.data)
        centre, left, right = pusher_gripper_targets(self.student.to_world(self.teacher.to_table(grip)), self.gap, self.side)
        for key, value in (("target_grasp_centre", centre), ("target_left", left), ("target_right", right)):
            td.set(key, torch.as_tensor(value, dtype=torch.float32).reshape(1, 3))
        return td


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teacher", default="Fetch")
    parser.add_argument("--student", default="YumiConstrained")
    parser.add_argument("--tasks", nargs="*", default=["Push"])
    parser.add_argument("--feedforwards", type=float, nargs="+", default=[0.0, 1.0])
    parser.add_argument("--gains", type=float, nargs="+", default=[0.5])
    parser.add_argument("--gap", type=float, default=0.05, help="the student's gripper gap (m), held fixed")
    parser.add_argument("--pusher-gaps", type=float, nargs="*", default=[],
                        help="also run one-gripper pushes with these gaps (m) between the pusher and the idle gripper")
    parser.add_argument("--teacher-point", choices=["grip", "pusher"], default="grip",
                        help="what the student follows: the teacher's grip point, or (Hand) its pushing fingertips")
    parser.add_argument("--no-hold", action="store_true", help="follow the teacher through its 'hold' phase")
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--eval-seed", type=int, default=9_000_000,
                        help="first episode seed (9 000 000+: held out; 8 000 000+: tuning)")
    parser.add_argument("--name", default="zero_shot_oracle")
    args = parser.parse_args()
    if args.student != "YumiConstrained":
        parser.error("the oracle writes the YumiConstrained tracker's parts; --student must be YumiConstrained")
    from tbc.controllers.diff_ik import GAP_RANGE

    bad = [g for g in [args.gap, *args.pusher_gaps] if not GAP_RANGE[0] <= g <= GAP_RANGE[1]]
    if bad:
        parser.error(f"gaps must lie in YuMi's range {GAP_RANGE} m, got {bad}")

    import gymnasium as gym

    from tbc.controllers.tracking import YumiConstrainedTracker, tracker_parts
    from tbc.pipeline import Translator
    from tbc.teachers import make_teacher

    pair = f"{args.teacher.lower()}_to_{args.student.lower()}"
    metrics: dict[str, float] = {}
    seeds = range(args.eval_seed, args.eval_seed + args.episodes)
    if args.teacher_point == "pusher":  # checked before any episode runs
        for task in args.tasks:
            teacher = make_teacher(gym.make(f"tbc/{args.teacher}{task}-v0"))
            if not hasattr(teacher, "pusher_point"):
                parser.error(f"--teacher-point pusher: {type(teacher).__name__} ({task}) has no pusher_point")
    for task in args.tasks:
        teacher_env, student_env = gym.make(f"tbc/{args.teacher}{task}-v0"), gym.make(f"tbc/{args.student}{task}-v0")
        hold = None if args.no_hold else (("hold",), tuple(tracker_parts(args.student)))
        for pusher in [None, *args.pusher_gaps]:
            for ff in args.feedforwards:
                for gain in args.gains:
                    t0 = time.perf_counter()
                    teacher = make_teacher(teacher_env)
                    oracle = TeacherPathOracle(teacher_env, student_env, args.gap if pusher is None else pusher,
                                               teacher if args.teacher_point == "pusher" else None)
                    tracker = YumiConstrainedTracker(gain=gain, feedforward=ff)
                    tr = Translator(teacher_env, teacher, student_env, oracle, tracker, hold=hold)
                    key = f"oracle/{pair}/{task.lower()}/ff{ff:g}_gain{gain:g}" + ("" if pusher is None else f"_pusher{pusher:g}")
                    rows = []
                    for seed in seeds:
                        u = student_env.unwrapped
                        spec = u.task.sample_spec(np.random.default_rng(seed), u.robot)
                        line = (np.asarray(spec.goal) - np.asarray(spec.object_pos))[:2]
                        oracle.side = 0.0 if pusher is None else (1.0 if line[1] >= 0 else -1.0)
                        ep = tr.run(seed, spec)
                        end = u.robot.to_table(ep.transitions.get(("next", "achieved_goal"))[-1].numpy())[:2]
                        rows.append((ep.success, ep.success_any, line, end - np.asarray(spec.goal)[:2]))
                    metrics[f"{key}/success_last"] = float(np.mean([r[0] for r in rows]))
                    metrics[f"{key}/success_any"] = float(np.mean([r[1] for r in rows]))
                    if task.startswith("Push"):
                        metrics.update(by_push_direction(key, rows))
                    print(key, {k[len(key) + 1:]: round(v, 3) for k, v in metrics.items() if k.startswith(key)},
                          f"{time.perf_counter() - t0:.0f} s", flush=True)
    write_result(args.name, seeds=list(seeds), metrics=metrics,
                 extra={"episodes": args.episodes, "eval_seed": args.eval_seed, "gap": args.gap,
                        "pusher_gaps": args.pusher_gaps,
                        "hold": not args.no_hold, "teacher_point": args.teacher_point, "teacher": args.teacher, "student": args.student})


if __name__ == "__main__":
    main()
