"""Train the shared feature space (paired autoencoders + DTW cycles) on a twin dataset.

Usage:
    python examples/train_shared_space.py --twins runs/twins --out runs/shared_space.pt [--cycles 12 --epochs 80]
    python examples/train_shared_space.py --quick --out runs/shared_space_quick.pt   # makes a small dataset first

Writes the model (atomically, with scalers and both robots' layouts) and ``<out>.history.json`` (losses and
validation scores per cycle). The config (``--cycles``, ``--epochs``, ``--lr``, ``--set KEY=VALUE`` for any
other :class:`~tbc.models.SharedSpaceConfig` field) is validated before anything runs; ``<out>.ckpt`` holds a
per-cycle checkpoint, so re-running the same command after a crash resumes.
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
    parser.add_argument("--cycles", type=int, default=12)
    parser.add_argument("--epochs", type=int, default=80)
    parser.add_argument("--lr", type=float, default=1e-4)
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
    try:
        cfg = SharedSpaceConfig.from_dict({"cycles": args.cycles, "epochs_per_cycle": args.epochs, "lr": args.lr,
                                           "seed": args.seed, **overrides})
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
