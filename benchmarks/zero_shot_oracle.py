"""Zero-shot transfer with an *exact* translation: what the tracker makes of the teacher's own path.

The learned translation (``zero_shot.py``) decodes where the student's grasp point should be. Here it is
replaced by an oracle: the student's grasp-centre target is the teacher's grip point itself, carried from
the teacher's table frame into the student's (the two scenes differ by a translation), with the gripper gap
held at a fixed value (a pusher's closed gap). No learning is involved, so this is what a tracking
controller makes of the teacher's path reproduced exactly: where the oracle fails, the tracker and the two
bodies are the limit of path-following, not the shared space. It is not an upper bound on learned
translations, which may move the student differently from the teacher (better or worse).

Usage: python benchmarks/zero_shot_oracle.py [--tasks Push] [--feedforwards 0 1] [--gains 0.5]
    [--episodes 300] [--eval-seed 9000000]
Writes ``benchmarks/results/<name>.json``: ``oracle/<teacher>_to_<student>/<task>/ff<f>_gain<g>/success_last``
and ``/success_any``.
"""

from __future__ import annotations

import argparse
import time

import torch
from _common import write_result
from tensordict import TensorDictBase

import tbc  # noqa: F401  (registers the env ids)


class TeacherPathOracle:
    """A stand-in for :class:`~tbc.transforms.CrossDecode`: the teacher's grip point, in the student's frame.

    Writes the YuMi-constrained tracker's parts (grasp centre, left and right gripper targets at ``gap``).
    """

    def __init__(self, teacher_env, student_env, gap: float) -> None:
        from tbc.controllers.tracking import tracker_parts

        self.teacher, self.student = teacher_env.unwrapped.robot, student_env.unwrapped.robot
        self.teacher_env = teacher_env
        self.gap = float(gap)
        self.parts = tracker_parts(self.student.name)

    def __call__(self, td: TensorDictBase) -> TensorDictBase:
        from tbc.controllers.diff_ik import constrained_gripper_targets

        grip = self.teacher.grip_pos(self.teacher_env.unwrapped.data)
        centre = self.student.to_world(self.teacher.to_table(grip))
        left, right = constrained_gripper_targets(centre, self.gap)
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
    parser.add_argument("--no-hold", action="store_true", help="follow the teacher through its 'hold' phase")
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--eval-seed", type=int, default=9_000_000,
                        help="first episode seed (9 000 000+: held out; 8 000 000+: tuning)")
    parser.add_argument("--name", default="zero_shot_oracle")
    args = parser.parse_args()
    if args.student != "YumiConstrained":
        parser.error("the oracle writes the YumiConstrained tracker's parts; --student must be YumiConstrained")

    import gymnasium as gym

    from tbc.controllers.tracking import YumiConstrainedTracker, tracker_parts
    from tbc.pipeline import Translator
    from tbc.teachers import make_teacher

    pair = f"{args.teacher.lower()}_to_{args.student.lower()}"
    metrics: dict[str, float] = {}
    seeds = range(args.eval_seed, args.eval_seed + args.episodes)
    for task in args.tasks:
        teacher_env, student_env = gym.make(f"tbc/{args.teacher}{task}-v0"), gym.make(f"tbc/{args.student}{task}-v0")
        oracle = TeacherPathOracle(teacher_env, student_env, args.gap)
        hold = None if args.no_hold else (("hold",), tuple(tracker_parts(args.student)))
        for ff in args.feedforwards:
            for gain in args.gains:
                t0 = time.perf_counter()
                tracker = YumiConstrainedTracker(gain=gain, feedforward=ff)
                tr = Translator(teacher_env, make_teacher(teacher_env), student_env, oracle, tracker, hold=hold)
                zs = tr.zero_shot(seeds)
                key = f"oracle/{pair}/{task.lower()}/ff{ff:g}_gain{gain:g}"
                metrics[f"{key}/success_last"] = zs["success"]
                metrics[f"{key}/success_any"] = zs["success_any"]
                print(key, zs, f"{time.perf_counter() - t0:.0f} s", flush=True)
    write_result(args.name, seeds=list(seeds), metrics=metrics,
                 extra={"episodes": args.episodes, "eval_seed": args.eval_seed, "gap": args.gap,
                        "hold": not args.no_hold, "teacher": args.teacher, "student": args.student})


if __name__ == "__main__":
    main()
