"""Zero-shot transfer with a trained shared space: the teacher acts, the student tracks its translation.

Usage:
    python examples/zero_shot.py --model runs/shared_space.pt --task PickAndPlace --episodes 300
    python examples/zero_shot.py --quick --model runs/shared_space_quick.pt          # 5 episodes
    python examples/zero_shot.py --model a.pt b.pt c.pt --teacher HandTips --task Push --anchor  # an ensemble

Prints and writes (``--out``, JSON) success at the last step and at any step.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import tbc


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, nargs="+", required=True,
                        help="a model from examples/train_shared_space.py, or several: translated as their "
                             "ensemble (tbc.models.PairedAutoencoderEnsemble, the mean of their decoded states)")
    parser.add_argument("--teacher", default="Fetch")
    parser.add_argument("--student", default="YumiConstrained")
    parser.add_argument("--task", default="PickAndPlace")
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=9_000_000)
    parser.add_argument("--gain", type=float, default=None)
    parser.add_argument("--anchor", action="store_true", help="object-anchored translation (tbc.pipeline.Translator)")
    parser.add_argument("--hold", action="store_true", help="keep the targets while the teacher holds")
    parser.add_argument("--squeeze-below", type=float, default=None,
                        help="YuMi tracker: command a firm grasp whenever the decoded gap is below this (m); "
                             "0.085 suits Pick & Place, not Push")
    parser.add_argument("--feedforward", type=float, default=0.0,
                        help="tracker velocity feed-forward (0: the thesis' P-controller; 1 with --gain 0.3 and "
                             "--feedforward-source teacher is the best measured Push tracker)")
    parser.add_argument("--feedforward-source", choices=("target", "teacher"), default="target",
                        help="what is fed forward: the target's change, or the teacher's grip displacement")
    parser.add_argument("--retry", action="store_true",
                        help="the teacher demonstrates a correction when it is done and the student is not")
    parser.add_argument("--sync-object", action="store_true",
                        help="before every teacher step the teacher's object is moved to the student's (with "
                             "--pusher-gap 0.18 --retry the best measured Push setting)")
    parser.add_argument("--pusher-gap", type=float, default=None,
                        help="YuMi pushes with one gripper, the other this far along y (m; 0.18 is the best measured "
                             "Push setting with --retry and a model trained with offset_weight=5)")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--quick", action="store_true", help="5 episodes")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.gain is not None and not args.gain > 0:
        parser.error(f"--gain must be > 0, got {args.gain}")
    if args.seed < 0:
        parser.error(f"--seed must be >= 0, got {args.seed}")
    if not args.feedforward >= 0:
        parser.error(f"--feedforward must be >= 0, got {args.feedforward}")
    tbc.limit_threads(1)
    from tbc.envs import ENV_IDS, REGISTRY
    from tbc.models import load_translation_model
    from tbc.pipeline import build_translator

    teacher_id, student_id = f"tbc/{args.teacher}{args.task}-v0", f"tbc/{args.student}{args.task}-v0"
    for env_id in (teacher_id, student_id):
        if env_id not in ENV_IDS:
            parser.error(f"unknown env id {env_id!r} (from --teacher/--student/--task); valid: {list(ENV_IDS)}")
    try:  # a missing, corrupt or foreign model file, or one of another robot pair, stops here
        model = load_translation_model(args.model, {"robot_a": REGISTRY[teacher_id].robot,
                                                    "robot_b": REGISTRY[student_id].robot})
        tr = build_translator(teacher_id, student_id, model, gain=args.gain, anchor=args.anchor, hold=args.hold,
                              squeeze_below=args.squeeze_below, feedforward=args.feedforward,
                              feedforward_source=args.feedforward_source, retry=args.retry,
                              pusher_gap=args.pusher_gap, sync_object=args.sync_object)
    except (FileNotFoundError, ValueError) as err:
        parser.error(f"--model: {err}")
    n_a = tr.teacher_env.unwrapped.robot.observation_dim + 3
    n_b = tr.student_env.unwrapped.robot.observation_dim + 3
    if (model.n_a, model.n_b) != (n_a, n_b):
        parser.error(f"--model: {' '.join(map(str, args.model))} maps {model.n_a} -> {model.n_b} features, the envs need {n_a} -> {n_b}")
    n = 5 if args.quick else args.episodes
    result = {"task": args.task, "episodes": n, **tr.zero_shot(range(args.seed, args.seed + n))}
    print(json.dumps(result))
    if args.out:
        args.out.write_text(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()
