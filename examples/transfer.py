"""One transfer, end to end, from a named recipe: twins -> shared space -> zero-shot -> demos -> TBC vs scratch.

Usage:
    python examples/transfer.py --list
    python examples/transfer.py --recipe fetch_to_yumiconstrained/push --out runs/push            # as measured
    python examples/transfer.py --recipe fetch_to_yumiconstrained/pickandplace --scale 0.1 \\
        --until zero_shot --out runs/pnp_quick                                                  # a quick look

Every stage writes into ``--out`` and a killed run resumes where it stopped when the same command is given
again (zero-shot evaluation and demo collection included). The run ends with a summary table, and writes
``summary.json``, ``comparison.png`` (TBC and scratch success over student steps) and
``translated_episode.png`` (one held-out translated episode: the teacher above, the student below).
The recipes and their evidence: :mod:`tbc.recipes`, the docs' "Recipes" page.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import tbc


def main(argv: list[str] | None = None) -> dict:
    os.environ.setdefault("MUJOCO_GL", "osmesa")  # before MuJoCo is imported: the picture renders offscreen
    from tbc.recipes import RECIPES, STAGES, get_recipe, run_recipe, summary_table

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recipe", choices=sorted(RECIPES), help="the transfer to run")
    parser.add_argument("--list", action="store_true", help="list the recipes with their measured figures")
    parser.add_argument("--out", type=Path, default=None, help="run folder (default runs/<recipe>)")
    parser.add_argument("--scale", type=float, default=1.0,
                        help="multiply the recipe's counts by this (0 < scale <= 1; figures at scale < 1 are a "
                             "quick look, not the recipe's)")
    parser.add_argument("--seeds", type=int, nargs="+", default=None, help="training seeds (default: the recipe's)")
    parser.add_argument("--jobs", type=int, default=1, help="training processes at a time")
    parser.add_argument("--workers", type=int, default=1, help="twin-generation worker processes")
    parser.add_argument("--until", choices=STAGES, default="training", help="last stage to run")
    parser.add_argument("--no-picture", action="store_true", help="do not render the translated episode")
    args = parser.parse_args(argv)
    if args.list:
        for name, r in sorted(RECIPES.items()):
            figs = ", ".join(f"{k} {v}" for k, v in r.evidence.figures.items())
            print(f"{name}\n    {r.summary}\n    measured: {figs}\n    on: {r.evidence.seeds}")
        return {}
    if args.recipe is None:
        parser.error("--recipe is required (see --list)")
    if not 0 < args.scale <= 1:
        parser.error(f"--scale must be in (0, 1], got {args.scale}")
    for name in ("jobs", "workers"):
        if getattr(args, name) < 1:
            parser.error(f"--{name} must be >= 1, got {getattr(args, name)}")
    if args.seeds is not None and min(args.seeds) < 0:
        parser.error(f"--seeds must be non-negative, got {args.seeds}")
    tbc.limit_threads(1)
    out = args.out or Path("runs") / args.recipe.replace("/", "__")
    try:
        summary = run_recipe(get_recipe(args.recipe), out, scale=args.scale,
                             seeds=None if args.seeds is None else tuple(args.seeds), jobs=args.jobs,
                             workers=args.workers, until=args.until, picture=not args.no_picture)
    except ValueError as err:  # a folder of another recipe or scale, a bad progress file
        parser.error(str(err))
    print(summary_table(summary))
    print(f"outputs in {out}")
    return summary


if __name__ == "__main__":
    main()
