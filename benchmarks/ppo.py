"""The thesis' second baseline: PPO with the shaped ("stepped") reward on Fetch Pick & Place.

PPO (:func:`tbc.training.ppo.train_ppo`, TorchRL's ``ClipPPOLoss`` + ``GAE``, 8 envs) is trained with the
stepped reward of the facts sheet and evaluated like every other run: 100 fixed episodes, success (sparse
goal test) at the last step, every ``--eval-every`` steps. The 2019 PPO reached about 0.3 after 10 M+
steps with this reward (pushing, never lifting).

Usage::

    python benchmarks/ppo.py --frames 1000000 [--seeds 0] [--set lr=1e-4]

Writes ``benchmarks/results/ppo.json`` (curves ``ppo/<env id>/seed<k>``, metrics ``final_success``,
``best_success``, ``minutes_per_100k`` and the shares of collection and updates) and ``ppo.png``;
run folders under ``runs/ppo/<env>/seed<k>`` (resumable).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from _common import RESULTS, write_result

_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
import tbc  # noqa: E402
from tbc.cli import parse_overrides  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="tbc/FetchPickAndPlace-v0")
    parser.add_argument("--frames", type=int, default=1_000_000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--eval-every", type=int, default=50_000)
    parser.add_argument("--eval-episodes", type=int, default=100)
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="other PPOConfig fields (JSON values)")
    parser.add_argument("--report-only", action="store_true",
                        help="write the result file from the run folders as they are (unfinished runs marked)")
    args = parser.parse_args()
    tbc.limit_threads(1)
    from tbc.training.ppo import PPOConfig, train_ppo

    overrides = parse_overrides(args.set)
    curves, metrics, unfinished = {}, {}, []
    for seed in args.seeds:
        cfg = PPOConfig.from_dict({"env_id": args.env, "seed": seed, "total_frames": args.frames,
                                   "eval_every": args.eval_every, "eval_episodes": args.eval_episodes,
                                   "checkpoint_every": 100_000, **overrides})
        out = _HERE.parent / "runs" / "ppo" / args.env.replace("/", "_") / f"seed{seed}"
        label = f"ppo/{args.env}/seed{seed}"
        if args.report_only:
            if not (out / "curve.json").exists():
                continue
            data = json.loads((out / "curve.json").read_text())
            curve, t, frames = data["curve"], data["timings"], data["frames"]
            if not data.get("finished"):
                unfinished.append(label)
        else:
            result = train_ppo(cfg, out)
            curve, t, frames = result.curve, result.timings, result.frames
        curves[label] = curve
        total = sum(t.values())
        metrics[f"{label}/final_success"] = curve[-1][1]
        metrics[f"{label}/best_success"] = max(y for _, y in curve)
        metrics[f"{label}/frames"] = frames
        if frames:
            metrics[f"{label}/minutes_per_100k"] = round(total / frames * 1e5 / 60, 2)
            metrics[f"{label}/share_collect"] = round(t["collect"] / total, 3)
            metrics[f"{label}/share_update"] = round(t["update"] / total, 3)
    path = write_result("ppo", seeds=args.seeds, metrics=metrics, curves=curves,
                        extra={"config": {k: v for k, v in cfg.to_dict().items() if k != "seed"},
                               "unfinished": unfinished})
    _plot(curves, RESULTS / "ppo.png")
    print(json.dumps(metrics, indent=2))
    print(f"wrote {path}")


def _plot(curves: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    for label, curve in curves.items():
        x, y = zip(*curve, strict=True)
        ax.plot(x, y, marker=".", label=label)
    ax.set_xlabel("env steps")
    ax.set_ylabel("success (last step, 100 episodes)")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
