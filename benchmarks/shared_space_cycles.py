"""Shared-space training cycle by cycle: AE losses, DTW realignment and zero-shot success per cycle.

Cycle 0 trains on the twins' linear time alignment (no DTW); every later cycle retrains on the pairs
realigned by exact DTW in the previous cycle's latent space. After each cycle the model is scored by
zero-shot transfer on *validation* seeds (8 000 000 + k, disjoint from the 9 000 000 + k test seeds of
``benchmarks/zero_shot.py``); the best cycle by mean validation success is kept and then tested on
``--episodes`` held-out seeds.

With ``--no-realign`` every cycle trains on the linear alignment from a fresh initialisation: the cycles
are independent restarts, selected by validation zero-shot success. ``--test-all`` also tests every
cycle's model on the held-out seeds, which shows whether the validation choice carries over (it costs
``cycles x episodes`` translated episodes per task). ``--recipe`` / ``--translation`` choose the translation as in
``benchmarks/zero_shot.py``. Every cycle's model is saved beside the selected one (``<out>_cycle<k>.pt``), so
``benchmarks/shared_space_ensemble.py --models`` can average them without training them again.

Usage: python benchmarks/shared_space_cycles.py --twins runs/twins/fetch_to_yumiconstrained_start0-0.2 \
           --cycles 3 --epochs 40
Writes ``benchmarks/results/<name>.json`` and ``<name>.png`` (``--name``, default ``shared_space_cycles``:
loss curves, zero-shot success per cycle, decoded vs real student trajectories of validation twins).
"""

from __future__ import annotations

import argparse
import copy
import json
from pathlib import Path

import numpy as np
from _common import RESULTS, add_translation_arguments, translation_from_args, write_result

import tbc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--twins", type=Path, required=True)
    parser.add_argument("--teacher", default="Fetch")
    parser.add_argument("--student", default="YumiConstrained")
    parser.add_argument("--tasks", nargs="+", default=["Push", "PickAndPlace"])
    parser.add_argument("--cycles", type=int, default=3)
    parser.add_argument("--epochs", type=int, default=40)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--val-episodes", type=int, default=50)
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--val-seed", type=int, default=8_000_000, help="first validation episode seed")
    parser.add_argument("--no-realign", action="store_true",
                        help="no DTW realignment: every cycle is a restart on the linear alignment")
    add_translation_arguments(parser)
    parser.add_argument("--lambda-cross", type=float, default=0.0,
                        help="weight of the cross-reconstruction loss (SharedSpaceConfig.lambda_cross; 0: the thesis)")
    parser.add_argument("--offset-weight", type=float, default=1.0,
                        help="weight of the object-offset features in training (SharedSpaceConfig.offset_weight; 1: the thesis)")
    parser.add_argument("--test-all", action="store_true",
                        help="test every cycle's model on the held-out seeds, not only the selected one")
    parser.add_argument("--name", default="shared_space_cycles", help="results/<name>.json and .png")
    parser.add_argument("--out", type=Path, default=None, help="model path (default: beside the twins)")
    args = parser.parse_args()
    translation = translation_from_args(parser, args)
    if args.val_seed >= 9_000_000 or args.val_seed + args.val_episodes > 9_000_000:
        parser.error(f"--val-seed {args.val_seed}: validation seeds must stay below the held-out 9 000 000+")
    tbc.limit_threads(1)
    import torch

    from tbc.data import TwinDataset
    from tbc.models import SharedSpaceConfig
    from tbc.pipeline import build_translator, fit_shared_space

    ds = TwinDataset.load(args.twins)
    kind = "restarts" if args.no_realign else "cycles"
    cross = f"_x{args.lambda_cross:g}" if args.lambda_cross else ""
    cross += f"_ow{args.offset_weight:g}" if args.offset_weight != 1.0 else ""
    out = args.out or args.twins.parent.parent / "zero_shot" / f"{args.twins.name}_{kind}{args.cycles}_e{args.epochs}{cross}.pt"
    out.parent.mkdir(parents=True, exist_ok=True)
    per_cycle: list[dict[str, float]] = []
    states: list[dict] = []

    def cycle_path(c: int) -> Path:
        return out.with_name(f"{out.stem}_cycle{c}.pt")

    def translator(task: str, model):
        return build_translator(*translation.ids(args.teacher, args.student, task), model, **translation.options())

    def score(model) -> float:
        res = {task: translator(task, model).zero_shot(range(args.val_seed, args.val_seed + args.val_episodes))
               for task in args.tasks}
        per_cycle.append({t: r["success"] for t, r in res.items()})
        states.append(copy.deepcopy(model.state_dict()))
        model.save(cycle_path(len(states) - 1))  # every cycle's model, e.g. for shared_space_ensemble.py --models
        print(f"cycle {len(per_cycle) - 1}: validation zero-shot {per_cycle[-1]}", flush=True)
        return float(np.mean([r["success"] for r in res.values()]))

    cfg = SharedSpaceConfig(cycles=args.cycles, epochs_per_cycle=args.epochs, lr=args.lr, seed=args.seed,
                            realign=not args.no_realign, lambda_cross=args.lambda_cross,
                            offset_weight=args.offset_weight)
    res = fit_shared_space(ds, cfg, out_path=out, select_fn=score)
    pair = f"{args.teacher.lower()}_to_{args.student.lower()}"
    metrics: dict[str, float] = {"best_cycle": res.best_cycle}
    cycles = res.history
    for c, (h, zs) in enumerate(zip(cycles, per_cycle, strict=True)):
        for key in ("train_loss", "train_recon_a", "train_recon_b", "train_sim", "train_cross", "val_recon_a", "val_recon_b",
                    "val_cross_linear", "val_cross_dtw", "train_seconds"):
            if key in h:  # train_cross only with --lambda-cross
                metrics[f"cycle{c}/{key}"] = float(h[key])
        if "realign_seconds" in h:
            metrics[f"cycle{c}/realign_seconds"] = float(h["realign_seconds"])
        for task, s in zs.items():
            metrics[f"cycle{c}/{pair}/{task.lower()}/val_success_last"] = s
    best = res.model
    held_out = range(9_000_000, 9_000_000 + args.episodes)
    for task in args.tasks:
        zs = translator(task, best).zero_shot(held_out)
        metrics[f"{pair}/{task.lower()}/success_last"] = zs["success"]
        metrics[f"{pair}/{task.lower()}/success_any"] = zs["success_any"]
        print(task, zs, flush=True)
    if args.test_all:
        model = copy.deepcopy(best)
        for c, state in enumerate(states):
            model.load_state_dict(state)
            for task in args.tasks:
                zs = translator(task, model).zero_shot(held_out)
                metrics[f"cycle{c}/{pair}/{task.lower()}/test_success_last"] = zs["success"]
                print(f"cycle {c} held-out {task}: {zs['success']}", flush=True)
    write_result(args.name, seeds=[args.seed], metrics=metrics,
                 extra={"twins": str(args.twins), "model": str(out), "episodes": args.episodes,
                        "val_episodes": args.val_episodes, "val_seed": args.val_seed, **translation.to_dict(),
                        "realign": not args.no_realign,
                        "teacher_kwargs": ds.meta["config"].get("teacher_kwargs", {}),
                        "shared_space": json.loads(json.dumps(cfg.__dict__, default=str))})
    _plot(cycles, per_cycle, ds, best, torch, RESULTS / f"{args.name}.png", [int(i) for i in res.val_episodes[:3]],
          realign=not args.no_realign)


def _plot(cycles, per_cycle, ds, model, torch, path: Path, idx: list[int], realign: bool = True) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(18, 3.6))
    for c, h in enumerate(cycles):
        tag = " (DTW)" if realign and c > 0 else (" (no DTW)" if realign else " (restart)")
        axes[0].plot(h["train_loss_curve"], label=f"cycle {c}{tag}")
    axes[0].set(xlabel="epoch", ylabel="train loss", yscale="log", title="AE training loss")
    axes[0].legend(fontsize=7)
    for task in per_cycle[0]:
        axes[1].plot(range(len(per_cycle)), [p[task] for p in per_cycle], marker="o", label=task)
    axes[1].set(xlabel="cycle (0 = linear alignment)" if realign else "restart (linear alignment)", ylabel="validation zero-shot success", ylim=(-0.02, 1.02),
                title="zero-shot per cycle")
    axes[1].legend(fontsize=7)
    ta, sb = ds.features("teacher"), ds.features("student")
    with torch.no_grad():
        for k, i in enumerate(idx):
            dec = model.cross_a_to_b(torch.as_tensor(ta[i], dtype=torch.float32)).numpy()
            for ax, sl, name in ((axes[2], slice(0, 3), "grasp centre"), (axes[3], slice(18, 21), "object")):
                for d, colour in zip(range(3), ("tab:red", "tab:green", "tab:blue"), strict=True):
                    ax.plot(sb[i][:, sl][:, d], color=colour, alpha=0.8, lw=1, label=f"real {'xyz'[d]}" if k == 0 else None)
                    ax.plot(dec[:, sl][:, d], color=colour, alpha=0.8, lw=1, ls="--",
                            label=f"decoded {'xyz'[d]}" if k == 0 else None)
                ax.set(xlabel="step", ylabel=f"student {name} [m]", title=f"decoded vs real student {name}")
    axes[2].legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
