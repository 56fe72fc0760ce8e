"""What survives of the demos after pre-training and the first online cycles: an ablation of TBC's levers.

Each variant pre-trains on a saved demo set (``runs/tbc/<pair>/<task>/<demo-set>.pt``, written by
``benchmarks/tbc_vs_scratch.py``) and then trains online for ``--online-frames`` student steps, evaluated on
the usual 100 fixed episodes every ``--eval-every`` steps (the first point is the pre-trained policy, at
the demos' student steps). Variants (all with the BC weight annealed as a 150 k-step TBC run would):

* ``ddpg_bc_pre1000_qf_bc1`` — the earlier TBC default: 1 000 pre-training updates of the online loss
  (DDPG actor loss + Q-filtered BC) on 64-row demo batches, Q-filter on, BC weight 1;
* ``bc_pre3000_qf_bc1`` — 3 000 updates of plain behaviour cloning (``pretrain_actor="bc"``, 256 rows) while
  the critic pre-trains, then the same online loss;
* ``bc_pre3000_noqf_bc1`` / ``bc_pre3000_noqf_bc10`` — the same pre-training, no Q-filter online, BC weight
  1 or 10;
* ``bc_pre3000_noqf_bc10_dher0`` — the last, with the demo rows never HER-relabelled (``demo_her_ratio=0``:
  each demo action is cloned for the goal it was taken for; the others relabel 80 % of the demo rows, as
  the agent's buffer);
* ``bc_pre10000_noqf_bc10`` — ``bc_pre3000_noqf_bc10`` with 10 000 pre-training updates;
* ``bc_pre10000_noqf_bc10_dher0`` / ``bc_pre30000_noqf_bc10_dher0`` — ``bc_pre3000_noqf_bc10_dher0`` with
  10 000 or 30 000 pre-training updates.

``--keep-success`` keeps only the demo episodes that succeed at their last step (label suffix
``_success``). ``--online-frames 100 --eval-every 100`` measures the pre-trained policy (first point) and
what one online cycle leaves of it.

Usage::

    python benchmarks/bc_pretraining.py --task PickAndPlace --demo-set demos [--seed 0]

Writes ``benchmarks/results/bc_pretraining.json`` (curves ``<variant>/<env id>/seed<k>``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
from pathlib import Path

from _common import RESULTS, write_result

_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
import tbc  # noqa: E402

VARIANTS = {
    "ddpg_bc_pre1000_qf_bc1": {"pretrain_actor": "ddpg_bc", "pretrain_updates": 1000, "q_filter": True, "bc_coef": 1.0},
    "bc_pre3000_qf_bc1": {"pretrain_actor": "bc", "pretrain_updates": 3000, "q_filter": True, "bc_coef": 1.0},
    "bc_pre3000_noqf_bc1": {"pretrain_actor": "bc", "pretrain_updates": 3000, "q_filter": False, "bc_coef": 1.0},
    "bc_pre3000_noqf_bc10": {"pretrain_actor": "bc", "pretrain_updates": 3000, "q_filter": False, "bc_coef": 10.0},
    "bc_pre3000_noqf_bc10_dher0": {"pretrain_actor": "bc", "pretrain_updates": 3000, "q_filter": False,
                                   "bc_coef": 10.0, "demo_her_ratio": 0.0},
    "bc_pre10000_noqf_bc10": {"pretrain_actor": "bc", "pretrain_updates": 10000, "q_filter": False, "bc_coef": 10.0},
    "bc_pre10000_noqf_bc10_dher0": {"pretrain_actor": "bc", "pretrain_updates": 10000, "q_filter": False,
                                    "bc_coef": 10.0, "demo_her_ratio": 0.0},
    "bc_pre30000_noqf_bc10_dher0": {"pretrain_actor": "bc", "pretrain_updates": 30000, "q_filter": False,
                                    "bc_coef": 10.0, "demo_her_ratio": 0.0},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teacher", default="Fetch")
    parser.add_argument("--student", default="YumiConstrained")
    parser.add_argument("--task", default="PickAndPlace")
    parser.add_argument("--demo-set", default="demos")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--online-frames", type=int, default=3000)
    parser.add_argument("--eval-every", type=int, default=1000)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--seeds", type=int, nargs="+", help="several training seeds (overrides --seed)")
    parser.add_argument("--keep-success", action="store_true",
                        help="only the demo episodes successful at their last step")
    parser.add_argument("--name", default="bc_pretraining", help="results/<name>.json (merged with what is there)")
    args = parser.parse_args()
    tbc.limit_threads(1)
    from tbc.pipeline import DemoSet
    from tbc.pipeline.tbc_training import tbc_config, train_tbc

    root = _HERE.parent / "runs" / "tbc" / f"{args.teacher.lower()}_to_{args.student.lower()}" / args.task
    demo_file = root / f"{args.demo_set}.pt"
    if not demo_file.exists():
        parser.error(f"no demo set {demo_file}: make it with benchmarks/tbc_vs_scratch.py --demo-set")
    demos = DemoSet.load(demo_file)
    if args.keep_success:
        demos = successful_episodes(demos)
    env_id = f"tbc/{args.student}{args.task}-v0"
    previous = RESULTS / f"{args.name}.json"
    old = json.loads(previous.read_text()) if previous.exists() else {}
    curves, metrics = old.get("curves", {}), old.get("metrics", {})
    seeds = args.seeds or [args.seed]
    suffix = "_success" if args.keep_success else ""
    for seed in seeds:
        for name in args.variants:
            cfg = tbc_config(env_id, total_frames=150_000, seed=seed, anneal_fraction=0.2,
                             eval_every=args.eval_every, **VARIANTS[name])
            cfg = dataclasses.replace(cfg, total_frames=args.online_frames)  # a 150 k run's schedule, stopped early
            with tempfile.TemporaryDirectory() as out:
                res = train_tbc(cfg, demos, out, progress=False)
            label = f"{name}{suffix}/{env_id}/seed{seed}"
            curves[label] = res.curve
            metrics[f"success_after_pretraining/{label}"] = res.curve[0][1]
            metrics[f"success_at_end/{label}"] = res.curve[-1][1]
            print(label, res.curve, flush=True)
    write_result(args.name, seeds=sorted({*seeds, *old.get("seeds", [])}), metrics=metrics, curves=curves,
                 extra={"demo_sets": {**old.get("demo_sets", {}),
                                      f"{env_id}{suffix}": {"file": str(demo_file.relative_to(_HERE.parent)),
                                                            "episodes": demos.episodes}}})


def successful_episodes(demos):
    """The episodes of ``demos`` whose last step succeeded (reward 0), as a new DemoSet (same costs)."""
    from tbc.pipeline import DemoSet

    td = demos.transitions
    ends = td["next", "done"].reshape(-1).nonzero().reshape(-1).tolist()
    starts = [0, *[e + 1 for e in ends[:-1]]]
    keep = [(s, e) for s, e in zip(starts, ends, strict=True) if float(td["next", "reward"][e]) == 0.0]
    if not keep:
        raise ValueError("no demo episode succeeds at its last step")
    import torch

    rows = torch.cat([torch.arange(s, e + 1) for s, e in keep])
    return DemoSet(td[rows], len(keep), demos.attempts, demos.student_steps)


if __name__ == "__main__":
    main()
