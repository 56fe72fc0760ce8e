"""From-scratch DDPG + HER learning curves (the baseline TBC must beat).

Each (env, seed) run trains with ``tbc.training.train_ddpg`` into ``runs/scratch/<env>/seed<k>`` and is
evaluated every ``--eval-every`` steps on ``--eval-episodes`` fixed seeds (success at the last step).
``--merge-only`` updates the result file from whatever runs exist (unfinished runs are flagged); results of
runs no longer on disk are kept.

Usage: python benchmarks/scratch.py --env tbc/FetchPush-v0 --seeds 0 1 2 --frames 200000 --jobs 2
       [--set polyak=0.8 --variant pol80]   (an ablation: runs in ``runs/scratch_pol80/``)
Writes ``benchmarks/results/scratch.json`` (curves ``scratch/<env>/seed<k>``) and ``scratch.png``.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path

import numpy as np
from _common import RESULTS, reached, run_jobs, run_minutes_per_100k, seed_runs, steps_to, write_result

from tbc.cli import parse_overrides, success_level

RUNS = Path(__file__).resolve().parent.parent / "runs" / "scratch"


def _runs(variant: str | None) -> Path:
    """Where the runs of a variant live: ``runs/scratch`` for the defaults, ``runs/scratch_<variant>`` else."""
    return RUNS if variant is None else RUNS.with_name(f"scratch_{variant}")


def run_one(args: tuple[str, int, int, dict, float | None, str | None]) -> str:
    env_id, seed, frames, overrides, stop_at, variant = args
    import tbc

    tbc.limit_threads(1)
    from tbc.training import DDPGConfig, train_ddpg

    cfg = DDPGConfig.from_dict({"env_id": env_id, "seed": seed, "total_frames": frames, **overrides})
    out = _runs(variant) / env_id.replace("/", "_") / f"seed{seed}"
    if stop_at is not None and reached(out, stop_at):
        return str(out)  # already reached the level it was to stop at
    train_ddpg(cfg, out, progress=False, stop_at_success=stop_at)
    return str(out)


def merge(env_ids: list[str]) -> None:
    """Update the result file from every run on disk, of the defaults and of every ``--variant``.

    Curves and per-run metrics of runs that are no longer on disk (a fresh checkout has no ``runs/``)
    are kept from the existing file; the medians are recomputed over all curves of each group.
    """
    previous = RESULTS / "scratch.json"
    old = json.loads(previous.read_text()) if previous.exists() else {}
    curves: dict[str, list] = dict(old.get("curves", {}))
    metrics = {k: v for k, v in old.get("metrics", {}).items() if k.startswith(("minutes_per_100k/", "update_share/"))}
    unfinished: list[str] = list(old.get("unfinished", []))
    seeds = set(old.get("seeds", []))
    variants = [None] + sorted(p.name.removeprefix("scratch_") for p in RUNS.parent.glob("scratch_*") if p.is_dir())
    for variant in variants:
        kind = "scratch" if variant is None else f"scratch_{variant}"
        for env_id in env_ids:
            name = env_id if variant is None else f"{kind}/{env_id}"  # default names unchanged
            for seed, _, data in seed_runs(_runs(variant) / env_id.replace("/", "_")):
                seeds.add(seed)
                curves[f"{kind}/{env_id}/seed{seed}"] = data["curve"]
                run_name = f"{name}/seed{seed}"
                if run_name in unfinished:
                    unfinished.remove(run_name)
                if not data.get("finished"):
                    unfinished.append(run_name)
                t = data["timings"]
                if data["frames"]:
                    metrics[f"minutes_per_100k/{run_name}"] = run_minutes_per_100k(data)
                    metrics[f"update_share/{run_name}"] = round(t["update"] / max(sum(t.values()), 1e-9), 3)
    groups: dict[str, list[list]] = {}
    for label, curve in curves.items():  # label: <kind>/<env id>/seed<k>
        kind, rest = label.split("/", 1)
        env_id = rest.rsplit("/", 1)[0]
        groups.setdefault(env_id if kind == "scratch" else f"{kind}/{env_id}", []).append(curve)
    for name, group in sorted(groups.items()):
        for level in (0.5, 0.8, 0.9):
            hits = [steps_to(c, level) for c in group]
            if all(h is not None for h in hits):
                metrics[f"steps_to_{level}/{name}/median"] = float(np.median(hits))
        finals = [c[-1][1] for c in group if c]
        if finals:
            metrics[f"final_success/{name}/median"] = float(np.median(finals))
    write_result("scratch", seeds=sorted(seeds), metrics=metrics, curves=curves, extra={"unfinished": unfinished})
    _plot(curves, RESULTS / "scratch.png")


def _plot(curves: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    for label, curve in sorted(curves.items()):
        if curve:
            x, y = zip(*curve, strict=True)
            ax.plot(x, y, label=label.removeprefix("scratch/"), ls="-" if label.startswith("scratch/") else "--")
    ax.set_xlabel("env steps")
    ax.set_ylabel("success (100 fixed episodes)")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", nargs="+", default=["tbc/FetchPush-v0"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--frames", type=int, default=200_000)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--set", nargs="*", default=[], help="config overrides key=json-value")
    parser.add_argument("--stop-at", type=success_level, default=None, metavar="SUCCESS",
                        help="stop each run after its first evaluation at or above SUCCESS (resumable)")
    parser.add_argument("--variant", default=None,
                        help="name of a --set ablation: its runs go to runs/scratch_<variant>/, its curves are "
                             "labelled scratch_<variant>/<env>/seed<k> (needs --set)")
    parser.add_argument("--merge-only", action="store_true")
    args = parser.parse_args()
    try:
        overrides = parse_overrides(args.set)
    except ValueError as err:
        parser.error(str(err))
    if args.variant is not None and (not args.variant.isidentifier() or not overrides):
        parser.error(f"--variant must be a plain name and comes with --set overrides, got {args.variant!r}")
    if not args.merge_only:
        jobs = [(e, s, args.frames, overrides, args.stop_at, args.variant) for e in args.env for s in args.seeds]
        signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # so that the pool's workers stop too
        for out in run_jobs(run_one, jobs, args.jobs):
            print("finished", out, flush=True)
    merge(args.env)


if __name__ == "__main__":
    main()
