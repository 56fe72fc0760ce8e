"""What undoes a BC-pre-trained policy in its first online steps: the actor's updates or the normalisers' drift.

From one demo set (by default the Push demos from the teacher's Pick & Place, which the cloned policy
already solves), TBC runs of the ``tbc_vs_scratch.py`` recipe (``tbc_config`` defaults, polyak 0.8, fused
Adam) differ only in what is frozen during the first online steps:

* ``none``: nothing (the recipe as it was);
* ``actor_frozen``: the actor's weights, the whole run, while the running normalisers follow the new data;
* ``normalizers_frozen``: the normalisers (kept at the demos' statistics), the whole run, the actor learning;
* ``both_20k``: both for the first 20 k online steps, then only the normalisers stay frozen;
* ``both_20k_thaw``: both for the first 20 k online steps, then both learn.

The BC schedule is that of a 100 k-step run in every variant (``--schedule-frames``). Runs live in
``runs/bc_online_drift/<variant>/seed<k>`` and resume. Writes ``benchmarks/results/bc_online_drift.json``
(curves ``<variant>/seed<k>``, metric ``<variant>/success_after_<k>k`` per evaluation) and a PNG beside it.

Usage: python benchmarks/bc_online_drift.py --seeds 0 --jobs 2
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from _common import RESULTS, run_jobs, seed_runs, write_result

ROOT = Path(__file__).resolve().parent.parent
RUNS = ROOT / "runs" / "bc_online_drift"
DEMOS = ROOT / "runs" / "tbc" / "fetch_to_yumiconstrained" / "Push" / "demos_pnpteacher_squeeze.pt"
# variant -> (actor_frozen_frames, normalizer_frozen_frames, online frames)
VARIANTS = {
    "none": (0, 0, 20_000),
    "actor_frozen": (100_000, 0, 20_000),
    "normalizers_frozen": (0, 100_000, 20_000),
    "both_20k": (20_000, 100_000, 50_000),
    "both_20k_thaw": (20_000, 20_000, 50_000),
}


def run_one(job: tuple) -> str:
    variant, seed, env_id, demos_path, schedule_frames = job
    import tbc

    tbc.limit_threads(1)
    from tbc.pipeline import DemoSet
    from tbc.pipeline.tbc_training import tbc_config, train_tbc

    actor_frozen, normalizer_frozen, frames = VARIANTS[variant]
    cfg = tbc_config(env_id, total_frames=schedule_frames, seed=seed, polyak=0.8, fused_adam=True,
                     checkpoint_every=10_000, actor_frozen_frames=actor_frozen,
                     normalizer_frozen_frames=normalizer_frozen)
    cfg = dataclasses.replace(cfg, total_frames=frames)  # the BC schedule of a schedule_frames run
    out = RUNS / variant / f"seed{seed}"
    train_tbc(cfg, DemoSet.load(demos_path), out, progress=False)
    return str(out)


def merge(variants: list[str]) -> Path:
    """Write the result file from the runs on disk, keeping the curves of runs no longer there."""
    import json

    curves, metrics, seeds, unfinished = {}, {}, set(), set()
    previous = RESULTS / "bc_online_drift.json"
    if previous.exists():
        old = json.loads(previous.read_text())
        curves, metrics = old.get("curves", {}), old.get("metrics", {})
        seeds, unfinished = set(old.get("seeds", [])), set(old.get("unfinished", []))
    for variant in variants:
        for seed, _, data in seed_runs(RUNS / variant):
            label = f"{variant}/seed{seed}"
            seeds.add(seed)
            curves[label] = data["curve"]
            metrics = {k: v for k, v in metrics.items() if not k.startswith(label + "/")}
            for x, y in data["curve"]:
                metrics[f"{label}/success_at_{int(x) // 1000}k"] = y
            (unfinished.discard if data.get("finished") else unfinished.add)(label)
    path = write_result("bc_online_drift", seeds=sorted(seeds), metrics=metrics, curves=curves,
                        extra={"unfinished": sorted(unfinished),
                               "variants": {v: dict(zip(("actor_frozen_frames", "normalizer_frozen_frames",
                                                         "online_frames"), VARIANTS[v], strict=True)) for v in VARIANTS}})
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for label, curve in sorted(curves.items()):
        ax.plot([x / 1000 for x, _ in curve], [y for _, y in curve], marker="o", label=label)
    ax.set_xlabel("student env steps (k, demos' included)")
    ax.set_ylabel("success (last step)")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("BC-pre-trained policy in its first online steps")
    fig.tight_layout()
    fig.savefig(RESULTS / "bc_online_drift.png", dpi=120)
    plt.close(fig)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="tbc/YumiConstrainedPush-v0")
    parser.add_argument("--demos", type=Path, default=DEMOS, help="a saved DemoSet (.pt)")
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--schedule-frames", type=int, default=100_000,
                        help="the run length whose BC schedule every variant keeps")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--merge-only", action="store_true")
    args = parser.parse_args()
    if not args.merge_only:
        if not args.demos.is_file():
            raise SystemExit(f"no demo set at {args.demos}; make one with benchmarks/tbc_vs_scratch.py")
        jobs = [(v, s, args.env, args.demos, args.schedule_frames) for v in args.variants for s in args.seeds]
        for out in run_jobs(run_one, jobs, args.jobs):
            print("done", out, flush=True)
    print(merge(args.variants))


if __name__ == "__main__":
    main()
