"""DTW realignment of a whole twin dataset in latent space: encode both robots' episodes, align every pair.

Uses the 5 000-episode Fetch -> YuMi dataset and model of ``benchmarks/zero_shot.py`` (run it first).
Times encoding (the latent cost matrices are built inside the DTW) and the exact DTW over all pairs.

Usage: python benchmarks/dtw_realign.py [--model runs/zero_shot/fetch_to_yumiconstrained/ae_c1_e40_lr0.001_s0.pt]
Writes ``benchmarks/results/dtw.json`` (bar, issue #8: <= 2 s for 5 000 pairs).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from _common import write_result

import tbc

ROOT = Path(__file__).resolve().parent.parent / "runs"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--twins", type=Path, default=ROOT / "twins" / "fetch_to_yumiconstrained")
    parser.add_argument("--model", type=Path,
                        default=ROOT / "zero_shot" / "fetch_to_yumiconstrained" / "ae_c1_e40_lr0.001_s0.pt")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    tbc.limit_threads(1)
    import torch

    from tbc.alignment import dtw_batch
    from tbc.data import TwinDataset
    from tbc.models import PairedAutoencoder

    ds = TwinDataset.load(args.twins)
    model = PairedAutoencoder.load(args.model)
    fa, fb = ds.features("teacher"), ds.features("student")
    dtw_batch([np.zeros((3, 2))], [np.zeros((4, 2))])  # compile outside the timing
    enc, align = [], []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        with torch.no_grad():
            za = model.encode_a(torch.as_tensor(np.concatenate(fa))).numpy()
            zb = model.encode_b(torch.as_tensor(np.concatenate(fb))).numpy()
        la, lb = np.cumsum([len(x) for x in fa])[:-1], np.cumsum([len(x) for x in fb])[:-1]
        za_list, zb_list = np.split(za, la), np.split(zb, lb)
        t1 = time.perf_counter()
        dtw_batch(za_list, zb_list)
        t2 = time.perf_counter()
        enc.append(t1 - t0)
        align.append(t2 - t1)
    metrics = {"pairs": len(fa), "seconds_encode": round(min(enc), 3), "seconds_dtw": round(min(align), 3),
               "seconds_total": round(min(e + a for e, a in zip(enc, align, strict=True)), 3)}
    print(metrics)
    write_result("dtw", seeds=[0], metrics=metrics, extra={"repeats": args.repeats, "bar_seconds": 2.0})


if __name__ == "__main__":
    main()
