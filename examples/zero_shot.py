"""Zero-shot transfer with a trained shared space: the teacher acts, the student tracks its translation.

Usage:
    python examples/zero_shot.py --model runs/shared_space.pt --task PickAndPlace --episodes 300
    python examples/zero_shot.py --quick --model runs/shared_space_quick.pt          # 5 episodes

Prints and writes (``--out``, JSON) success at the last step and at any step.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import tbc


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, required=True, help="a model from examples/train_shared_space.py")
    parser.add_argument("--teacher", default="Fetch")
    parser.add_argument("--student", default="YumiConstrained")
    parser.add_argument("--task", default="PickAndPlace")
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=9_000_000)
    parser.add_argument("--gain", type=float, default=None)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--quick", action="store_true", help="5 episodes")
    args = parser.parse_args(argv)
    tbc.limit_threads(1)
    from tbc.models import PairedAutoencoder
    from tbc.pipeline import build_translator

    model = PairedAutoencoder.load(args.model)
    tr = build_translator(f"tbc/{args.teacher}{args.task}-v0", f"tbc/{args.student}{args.task}-v0", model, gain=args.gain)
    n = 5 if args.quick else args.episodes
    result = {"task": args.task, "episodes": n, **tr.zero_shot(range(args.seed, args.seed + n))}
    print(json.dumps(result))
    if args.out:
        args.out.write_text(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()
