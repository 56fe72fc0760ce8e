"""Zero-shot transfer with a trained shared space: the teacher acts, the student tracks its translation.

Usage:
    python examples/zero_shot.py --recipe fetch_to_yumiconstrained/pickandplace --model runs/shared_space.pt
    python examples/zero_shot.py --recipe fetch_to_yumiconstrained/push --model m.pt --protocol open-loop
    python examples/zero_shot.py --recipe handtips_to_yumiconstrained/push --model a.pt b.pt c.pt  # an ensemble
    python examples/zero_shot.py --model m.pt --translation anchor=true gain=0.3    # the recipe, two options changed

The translation (robots, target task and every tracker option) is the recipe's (:mod:`tbc.recipes`);
``--task`` translates another target task of the same robots, ``--translation KEY=VALUE`` changes single options
(values as JSON), ``--protocol open-loop`` runs the teacher apart from the student's simulator (no retry, no
``sync_object``). Prints and writes (``--out``, JSON) success at the last step and at any step, with the protocol.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import tbc
from tbc.cli import parse_overrides


def main(argv: list[str] | None = None) -> dict:
    from tbc.recipes import RECIPES, get_recipe

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, nargs="+", required=True,
                        help="a model from examples/train_shared_space.py, or several: translated as their "
                             "ensemble (tbc.models.PairedAutoencoderEnsemble, the mean of their decoded states)")
    parser.add_argument("--recipe", choices=sorted(RECIPES), default="fetch_to_yumiconstrained/pickandplace",
                        help="the recipe whose robots and translation are used")
    parser.add_argument("--task", default=None, help="target task (default: the recipe's)")
    parser.add_argument("--translation", nargs="*", default=[], metavar="KEY=VALUE",
                        help="change translation options of the recipe (tbc.recipes.TranslationStage fields, JSON)")
    parser.add_argument("--protocol", choices=("recipe", "open-loop"), default="recipe",
                        help="open-loop: the teacher runs its own episode (the thesis' protocol)")
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=9_000_000, help="first episode seed (9 000 000+: held out)")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--quick", action="store_true", help="5 episodes")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.seed < 0:
        parser.error(f"--seed must be >= 0, got {args.seed}")
    recipe = get_recipe(args.recipe)
    try:
        translation = recipe.translation.updated(parse_overrides(args.translation))
    except (TypeError, ValueError) as err:
        parser.error(f"--translation: {err}")
    if args.protocol == "open-loop":
        translation = translation.open_loop()
    tbc.limit_threads(1)
    from tbc.envs import ENV_IDS
    from tbc.models import load_translation_model

    task = args.task or recipe.task
    teacher_id, student_id = translation.ids(recipe.teacher, recipe.student, task)
    for env_id in (teacher_id, student_id):
        if env_id not in ENV_IDS:
            parser.error(f"unknown env id {env_id!r} (from --recipe/--task); valid: {list(ENV_IDS)}")
    try:  # a missing, corrupt or foreign model file, or one of another robot pair, stops here
        model = load_translation_model(args.model, {"robot_a": recipe.teacher, "robot_b": recipe.student})
        tr = translation.build(recipe.teacher, recipe.student, task, model)
    except (FileNotFoundError, ValueError) as err:
        parser.error(f"--model: {err}")
    n_a = tr.teacher_env.unwrapped.robot.observation_dim + 3
    n_b = tr.student_env.unwrapped.robot.observation_dim + 3
    if (model.n_a, model.n_b) != (n_a, n_b):
        parser.error(f"--model: {' '.join(map(str, args.model))} maps {model.n_a} -> {model.n_b} features, the envs need {n_a} -> {n_b}")
    n = 5 if args.quick else args.episodes
    result = {"task": task, "episodes": n, "protocol": translation.protocol,
              **tr.zero_shot(range(args.seed, args.seed + n))}
    print(json.dumps(result))
    if args.out:
        args.out.write_text(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()
