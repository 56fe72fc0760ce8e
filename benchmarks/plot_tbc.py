"""Plot chosen kinds of ``results/tbc.json`` for one student env: success and closest approach vs student steps.

``results/tbc.png`` draws every kind ever run; this draws the few a comparison needs, one line per seed and
the median of the seeds in bold.

Usage: python benchmarks/plot_tbc.py --env tbc/YumiConstrainedPush-v0 --kinds scratch_pol80 tbc_via_anchor_hold_pol80 \
           --out push_comparison
Writes ``benchmarks/results/<out>.png``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"


def median_curve(curves: list[list[list[float]]]) -> tuple[np.ndarray, np.ndarray]:
    """Median over seeds at the steps every seed has (x, median y)."""
    common = sorted(set.intersection(*(set(x for x, _ in c) for c in curves)))
    ys = np.array([[dict(map(tuple, c))[x] for x in common] for c in curves])
    return np.array(common), np.median(ys, axis=0)


def main(argv: list[str] | None = None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", required=True, help="student env id, e.g. tbc/YumiConstrainedPush-v0")
    parser.add_argument("--kinds", nargs="+", required=True, help="labels' first part, e.g. scratch_pol80")
    parser.add_argument("--out", required=True, help="results/<out>.png")
    parser.add_argument("--results", type=Path, default=RESULTS / "tbc.json")
    args = parser.parse_args(argv)
    doc = json.loads(args.results.read_text())
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_s, ax_d) = plt.subplots(1, 2, figsize=(12, 4.2))
    for i, kind in enumerate(args.kinds):
        prefix = f"{kind}/{args.env}/seed"
        labels = sorted(k for k in doc["curves"] if k.startswith(prefix) and doc["curves"][k])
        if not labels:
            parser.error(f"no curves {prefix}* in {args.results}")
        colour = f"C{i}"
        for label in labels:
            x, y = np.array(doc["curves"][label]).T
            ax_s.plot(x, y, color=colour, alpha=0.35, lw=1)
            dist = doc.get("distance_curves", {}).get(label)
            if dist:
                dx, dy = np.array(dist).T
                ax_d.plot(dx, dy, color=colour, alpha=0.6, lw=1)
        mx, my = median_curve([doc["curves"][k] for k in labels])
        ax_s.plot(mx, my, color=colour, lw=2.5, label=f"{kind} ({len(labels)} seeds, median bold)")
    ax_s.axhline(0.9, color="grey", ls=":", lw=1)
    ax_s.set(title=args.env, xlabel="student env steps (TBC: demo steps included)",
             ylabel="success (100 fixed episodes)", ylim=(0, 1.02))
    ax_d.set(title="closest gripper-object approach", xlabel="student env steps", ylabel="distance [m]")
    ax_s.legend(fontsize=8)
    for ax in (ax_s, ax_d):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    out = RESULTS / f"{args.out}.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    print(out)
    return out


if __name__ == "__main__":
    main()
