"""Train the shared feature space (paired autoencoders + DTW cycles) on a twin dataset.

Usage:
    python examples/train_shared_space.py --twins runs/twins --out runs/shared_space.pt [--recipe NAME | --thesis]
    python examples/train_shared_space.py --quick --out runs/shared_space_quick.pt   # makes a small dataset first

Writes the model (atomically, with scalers and both robots' layouts) and ``<out>.history.json`` (losses and
validation scores per cycle). The config — :class:`~tbc.models.SharedSpaceConfig`'s defaults (the best measured
schedule), a recipe's settings (``--recipe``, restart 0 of its shared-space stage) or the 2019 schedule
(``--thesis``), then ``--cycles``, ``--epochs``, ``--lr``, ``--set KEY=VALUE`` for any other field — is validated
before anything runs; ``<out>.ckpt`` holds a per-cycle checkpoint, so re-running the same command after a crash
resumes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import tbc
from tbc.cli import parse_overrides


def main(argv: list[str] | None = None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--twins", type=Path, default=None, help="twin dataset folder (examples/collect_twins.py)")
    parser.add_argument("--out", type=Path, default=Path("runs/shared_space.pt"))
    parser.add_argument("--recipe", default=None, help="start from this recipe's shared-space settings (tbc.recipes)")
    parser.add_argument("--thesis", action="store_true", help="start from the 2019 schedule (12 x 80 epochs, lr 1e-4)")
    parser.add_argument("--cycles", type=int, default=None)
    parser.add_argument("--epochs", type=int, default=None)
    parser.add_argument("--lr", type=float, default=None)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="generate 30 Fetch->YuMi twins; 2 cycles x 10 epochs")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                        help="other SharedSpaceConfig fields, values as JSON (e.g. hidden=[64,64] latent_dim=12)")
    args = parser.parse_args(argv)
    tbc.limit_threads(1)
    from tbc.data import TwinConfig, TwinDataset, generate_twins
    from tbc.models import SharedSpaceConfig
    from tbc.pipeline import fit_shared_space

    if args.quick:
        args.cycles, args.epochs, args.lr = 2, 10, 1e-3
    elif args.twins is None:
        parser.error("--twins is required (or use --quick)")
    # the whole config is checked before any twin episode or epoch runs
    try:
        overrides = parse_overrides(args.set)
    except ValueError as err:
        parser.error(str(err))
    if args.recipe and args.thesis:
        parser.error("--recipe and --thesis are two starting points; give one")
    base: dict = {}
    try:
        if args.recipe:
            from tbc.recipes import get_recipe

            base = vars(get_recipe(args.recipe).shared_space.config(0)).copy()
        elif args.thesis:
            base = vars(SharedSpaceConfig.thesis()).copy()
        given = {k: v for k, v in (("cycles", args.cycles), ("epochs_per_cycle", args.epochs), ("lr", args.lr))
                 if v is not None}
        cfg = SharedSpaceConfig.from_dict({**base, **given, "seed": args.seed, **overrides})
    except (TypeError, ValueError) as err:
        parser.error(str(err))
    if args.quick:
        twins_dir = args.twins or args.out.parent / "quick_twins"
        ds = generate_twins(TwinConfig("tbc/FetchPickAndPlace-v0", "tbc/YumiConstrainedPickAndPlace-v0",
                                       n_episodes=30, chunk_size=30, seed=args.seed), twins_dir)
    else:
        try:
            ds = TwinDataset.load(args.twins)
        except (FileNotFoundError, ValueError) as err:
            parser.error(f"--twins: {err}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    res = fit_shared_space(ds, cfg, out_path=args.out)
    print(f"best cycle {res.best_cycle} (score {res.best_score:.4f}); model in {args.out}")
    return res


if __name__ == "__main__":
    main()
