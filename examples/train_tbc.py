"""Translated Behavior Cloning: translated teacher demos -> DDPG + HER + BC on the student.

Usage:
    python examples/train_tbc.py --model runs/fetch_to_yumi/shared_space.pt --task Push \
        --demos 100 --frames 150000 --out runs/tbc_push [--seed 0] [--set pretrain_updates=2000]

Needs a shared-space model trained on a twin dataset of the two robots (``examples/train_shared_space.py``).
The teacher runs its scripted policy on the target task, every state is cross-decoded, the student's
tracking controller follows; the successful student episodes are the demos (saved as ``demos.pt``, their
student env steps count against the budget). Writes ``demos.pt``, TorchRL CSV logs, ``curve.json``,
``curve.png`` and ``checkpoint.pt`` to ``--out``; re-running the same command resumes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import tbc
from tbc.cli import parse_overrides, success_level


def main(argv: list[str] | None = None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, required=True, help="shared-space model (.pt)")
    parser.add_argument("--teacher", default="Fetch", help="teacher robot name")
    parser.add_argument("--student", default="YumiConstrained", help="student robot name")
    parser.add_argument("--task", default="Push", help="target task (Push, PushSphere, PickAndPlaceButton ...)")
    parser.add_argument("--demos", type=int, default=100, help="successful translated episodes to keep")
    parser.add_argument("--frames", type=int, default=150_000, help="online student env steps")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/tbc"))
    parser.add_argument("--eval-every", type=int, default=10_000)
    parser.add_argument("--eval-episodes", type=int, default=100)
    parser.add_argument("--stop-at", type=success_level, default=None, metavar="SUCCESS",
                        help="stop after the first evaluation at or above SUCCESS (the run stays resumable)")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                        help="DDPGConfig fields or tbc_config arguments, values as JSON (e.g. demo_batch_size=128)")
    args = parser.parse_args(argv)
    if args.demos < 1 or args.frames < 1:
        parser.error(f"--demos and --frames must be >= 1, got {args.demos} and {args.frames}")
    if not args.model.exists():
        parser.error(f"--model {args.model} does not exist; train one with examples/train_shared_space.py")
    try:
        overrides = parse_overrides(args.set)
    except ValueError as err:
        parser.error(str(err))
    tbc.limit_threads(1)
    from tbc.envs import ENV_IDS, REGISTRY
    from tbc.models import PairedAutoencoder
    from tbc.pipeline import DemoSet, build_translator, generate_demos
    from tbc.pipeline.tbc_training import tbc_config, train_tbc

    teacher_id, student_id = f"tbc/{args.teacher}{args.task}-v0", f"tbc/{args.student}{args.task}-v0"
    for env_id in (teacher_id, student_id):
        if env_id not in ENV_IDS:
            parser.error(f"unknown env id {env_id!r}; valid: {list(ENV_IDS)}")
    try:
        cfg = tbc_config(student_id, total_frames=args.frames, seed=args.seed, eval_every=args.eval_every,
                         eval_episodes=args.eval_episodes, checkpoint_every=args.eval_every, **overrides)
    except (TypeError, ValueError) as err:
        parser.error(str(err))
    try:  # a corrupt or foreign model file, or one of another robot pair, stops here
        model = PairedAutoencoder.load(args.model)
        if model.layout and "robot_a" in model.layout:
            model.check_layout({"robot_a": REGISTRY[teacher_id].robot, "robot_b": REGISTRY[student_id].robot},
                               source=str(args.model))
    except (FileNotFoundError, ValueError) as err:
        parser.error(f"--model: {err}")
    translator = build_translator(teacher_id, student_id, model)
    args.out.mkdir(parents=True, exist_ok=True)
    demo_path = args.out / "demos.pt"
    if demo_path.exists():
        demos = DemoSet.load(demo_path)
    else:
        demos = generate_demos(translator, args.demos, seed=3_000_000 + 10_000 * args.seed)
        demos.save(demo_path)
    print(f"{demos.episodes} demos from {demos.attempts} translated episodes ({demos.student_steps} student steps)")
    result = train_tbc(cfg, demos, args.out, translator=translator, stop_at_success=args.stop_at)
    print(f"final success {result.curve[-1][1]:.2f} after {result.frames + demos.student_steps} student steps "
          f"(demos included); curve in {args.out / 'curve.png'}")
    return result


if __name__ == "__main__":
    main()
