"""Twin-dataset generation speed and rejection rate for the teacher/student pairs of the thesis.

Usage: python benchmarks/twins.py [--episodes 5000] [--workers 2] [--pairs fetch_to_yumiconstrained ...]
Datasets are kept in ``runs/twins/<pair>`` (``benchmarks/zero_shot.py`` reuses them); an existing one is
deleted first so the timing covers a full generation. Writes ``benchmarks/results/twins.json`` with ``<pair>/seconds_per_5000`` (measured seconds scaled to
5 000 episodes when ``--episodes`` is smaller; ``<pair>/episodes_measured`` says how many were made) and
``<pair>/rejection_rate``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

from _common import RESULTS, write_result

import tbc

RUNS = Path(__file__).resolve().parent.parent / "runs" / "twins"
PAIRS = {
    "fetch_to_yumiconstrained": ("tbc/FetchPickAndPlace-v0", "tbc/YumiConstrainedPickAndPlace-v0"),
    "hand_to_yumiconstrained": ("tbc/HandPickAndPlace-v0", "tbc/YumiConstrainedPickAndPlace-v0"),
    "handtips_to_yumiconstrained": ("tbc/HandTipsPickAndPlace-v0", "tbc/YumiConstrainedPickAndPlace-v0"),
    "fetch_to_fetchsphere": ("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0"),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=5000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--pairs", nargs="*", default=["fetch_to_yumiconstrained", "hand_to_yumiconstrained"],
                        choices=sorted(PAIRS))
    args = parser.parse_args()
    tbc.limit_threads(1)
    from tbc.data import TwinConfig, generate_twins

    metrics = {}
    for name in args.pairs:
        teacher, student = PAIRS[name]
        out = RUNS / name
        shutil.rmtree(out, ignore_errors=True)
        t0 = time.perf_counter()
        ds = generate_twins(TwinConfig(teacher, student, n_episodes=args.episodes, seed=args.seed,
                                       workers=args.workers, chunk_size=50), out)
        seconds = time.perf_counter() - t0
        metrics[f"{name}/seconds_per_5000"] = round(seconds * 5000 / args.episodes, 1)
        metrics[f"{name}/episodes_measured"] = args.episodes
        metrics[f"{name}/rejection_rate"] = round(ds.meta["rejection_rate"], 4)
        print(name, metrics)
    previous = RESULTS / "twins.json"  # keep the other pairs' numbers from earlier runs
    if previous.exists():
        old = json.loads(previous.read_text())["metrics"]
        metrics = {**{k: v for k, v in old.items() if k.split("/")[0] not in args.pairs}, **metrics}
    write_result("twins", seeds=[args.seed], metrics=metrics, extra={"workers": args.workers})


if __name__ == "__main__":
    main()
