"""Translated Behavior Cloning: translated teacher demos -> DDPG + HER + BC on the student, as a recipe says.

Usage:
    python examples/train_tbc.py --recipe fetch_to_yumiconstrained/push --model runs/push/shared_space/restart0.pt \
        --out runs/tbc_push [--seed 0] [--frames 100000] [--set pretrain_updates=2000]

Needs a shared-space model trained on a twin dataset of the recipe's robots (``examples/train_shared_space.py``,
or the ``shared_space/`` of an ``examples/transfer.py`` run). The teacher runs its scripted policy on the target
task, every state is cross-decoded with the recipe's demo translation, the student's tracking controller follows;
the successful student episodes of the recipe's demo attempts are the demos (``demos.pt``; every attempt's
student env steps count against the budget). TBC then trains with the recipe's training stage (``--set``
changes single fields). Writes ``demos.pt``, TorchRL CSV logs, ``curve.json``, ``curve.png`` and ``checkpoint.pt``
to ``--out``; re-running the same command resumes (the demo collection too).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import tbc
from tbc.cli import parse_overrides, success_level


def main(argv: list[str] | None = None):
    from tbc.recipes import RECIPES, get_recipe

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, nargs="+", required=True,
                        help="shared-space model (.pt), or several: translated as their ensemble")
    parser.add_argument("--recipe", choices=sorted(RECIPES), default="fetch_to_yumiconstrained/push")
    parser.add_argument("--task", default=None, help="target task (default: the recipe's)")
    parser.add_argument("--demo-attempts", type=int, default=None,
                        help="translated episodes run for demos (default: the recipe's)")
    parser.add_argument("--frames", type=int, default=None, help="online student env steps (default: the recipe's)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/tbc"))
    parser.add_argument("--eval-every", type=int, default=None)
    parser.add_argument("--eval-episodes", type=int, default=None)
    parser.add_argument("--stop-at", type=success_level, default=None, metavar="SUCCESS",
                        help="stop after the first evaluation at or above SUCCESS (default: the recipe's)")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                        help="DDPGConfig fields or tbc_config arguments on top of the recipe's, values as JSON")
    args = parser.parse_args(argv)
    for name in ("demo_attempts", "frames", "eval_every", "eval_episodes"):
        value = getattr(args, name)
        if value is not None and value < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1, got {value}")
    missing = [str(m) for m in args.model if not m.exists()]
    if missing:
        parser.error(f"--model {' '.join(missing)} does not exist; train one with examples/train_shared_space.py")
    recipe = get_recipe(args.recipe)
    t = recipe.training
    try:
        training = dataclasses.replace(
            t, frames=args.frames or t.frames, eval_every=args.eval_every or t.eval_every,
            eval_episodes=args.eval_episodes or t.eval_episodes, stop_at=args.stop_at or t.stop_at,
            tbc={**t.tbc, **parse_overrides(args.set)})
    except (TypeError, ValueError) as err:
        parser.error(str(err))
    tbc.limit_threads(1)
    from tbc.envs import ENV_IDS
    from tbc.models import load_translation_model
    from tbc.pipeline import DemoSet, train_tbc
    from tbc.pipeline.resumable import collect_demos_resumable

    task = args.task or recipe.task
    translation = recipe.demo_translation
    teacher_id, student_id = translation.ids(recipe.teacher, recipe.student, task)
    for env_id in (teacher_id, student_id):
        if env_id not in ENV_IDS:
            parser.error(f"unknown env id {env_id!r}; valid: {list(ENV_IDS)}")
    try:  # a corrupt or foreign model file, or one of another robot pair, stops here
        model = load_translation_model(args.model, {"robot_a": recipe.teacher, "robot_b": recipe.student})
    except (FileNotFoundError, ValueError) as err:
        parser.error(f"--model: {err}")
    translator = translation.build(recipe.teacher, recipe.student, task, model)
    args.out.mkdir(parents=True, exist_ok=True)
    demo_path = args.out / "demos.pt"
    if demo_path.exists():
        demos = DemoSet.load(demo_path)
    else:
        demos = collect_demos_resumable(translator, args.demo_attempts or recipe.demos.attempts, args.out / "demos",
                                        seed=recipe.demos.seed, identity={"translation": translation.to_dict()})
        demos.save(demo_path)
    print(f"{demos.episodes} demos from {demos.attempts} translated episodes ({demos.student_steps} student steps)")
    result = train_tbc(training.tbc_config(student_id, seed=args.seed), demos, args.out,
                       stop_at_success=training.stop_at)
    print(f"final success {result.curve[-1][1]:.2f} after {result.frames + demos.student_steps} student steps "
          f"(demos included); curve in {args.out / 'curve.png'}")
    return result


if __name__ == "__main__":
    main()
