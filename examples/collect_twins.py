"""Collect a twin dataset: one task spec per episode on a teacher and a student robot.

Usage:
    python examples/collect_twins.py --teacher tbc/FetchPickAndPlace-v0 \
        --student tbc/FetchPickAndPlaceSphere-v0 --episodes 100 --out runs/twins [--workers 2]

Re-running the same command resumes an interrupted run. Writes the dataset (memory-mapped chunks,
``meta.json``) and ``summary.json`` (counts, rejection rate, seconds) to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import tbc


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teacher", default="tbc/FetchPickAndPlace-v0", help="teacher env id")
    parser.add_argument("--student", default="tbc/FetchPickAndPlaceSphere-v0", help="student env id")
    parser.add_argument("--episodes", type=int, default=100, help="kept twin episodes")
    parser.add_argument("--out", type=Path, default=Path("runs/twins"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--chunk-size", type=int, default=50)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--spec-from", choices=("student", "teacher"), default="student")
    parser.add_argument("--noise", type=float, default=0.0, help="teacher action noise std")
    args = parser.parse_args(argv)
    tbc.limit_threads(1)
    from tbc.data import TwinConfig, generate_twins
    from tbc.envs import ENV_IDS

    # everything is checked before the first episode runs
    for flag, env_id in (("--teacher", args.teacher), ("--student", args.student)):
        if env_id not in ENV_IDS:
            parser.error(f"{flag}: unknown env id {env_id!r}; valid: {list(ENV_IDS)}")
    if args.seed < 0:
        parser.error(f"--seed must be >= 0, got {args.seed}")
    try:
        cfg = TwinConfig(args.teacher, args.student, n_episodes=args.episodes, seed=args.seed,
                         chunk_size=args.chunk_size, workers=args.workers, spec_from=args.spec_from,
                         teacher_noise=args.noise)
    except (TypeError, ValueError) as err:
        parser.error(str(err))
    t0 = time.perf_counter()
    ds = generate_twins(cfg, args.out)
    summary = {**ds.meta["counts"], "rejection_rate": ds.meta["rejection_rate"],
               "seconds": round(time.perf_counter() - t0, 2), "episodes": len(ds)}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary))
    return summary


if __name__ == "__main__":
    main()
