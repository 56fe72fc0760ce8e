"""Wall time and result of ``make demo``: the Fetch -> YuMi Pick & Place recipe at 1/10 scale, through zero-shot.

Runs ``examples/transfer.py`` with ``make demo``'s arguments from an empty run folder (nothing reused) and
records the total wall time, each stage's, and the zero-shot success over the held-out episodes. Bar (issue
#46): at most 10 minutes after the install on the 2-core machine, zero-shot success >= 0.8 at the last step
over >= 100 held-out episodes.

Usage::

    python benchmarks/quick_pipeline.py [--out runs/quick_pipeline]

Writes ``benchmarks/results/quick_pipeline.json``.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

from _common import write_result

_HERE = Path(__file__).resolve().parent
sys.path.append(str(_HERE.parent / "examples"))  # (kept in sys.path: spawned twin workers import _common too)

RECIPE = "fetch_to_yumiconstrained/pickandplace"
DEMO_ARGS = ["--recipe", RECIPE, "--scale", "0.1", "--until", "zero_shot", "--workers", "2"]  # as the Makefile


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=_HERE.parent / "runs" / "quick_pipeline")
    args = parser.parse_args()
    makefile = (_HERE.parent / "Makefile").read_text()
    if " ".join(DEMO_ARGS[:-2]) not in makefile.replace("\\\n\t  ", ""):
        raise SystemExit("the Makefile's demo target no longer runs these arguments; update DEMO_ARGS")
    import transfer

    if args.out.exists():
        shutil.rmtree(args.out)  # time the whole pipeline, nothing resumed
    t0 = time.perf_counter()
    summary = transfer.main([*DEMO_ARGS, "--out", str(args.out)])
    minutes = (time.perf_counter() - t0) / 60
    zs = summary["zero_shot"]["open-loop"]
    metrics = {"minutes": round(minutes, 2), "zero_shot_success_last": zs["success"],
               "zero_shot_success_any": zs["success_any"], "zero_shot_episodes": zs["episodes"],
               "twins": summary["twins"]["episodes"], "under_10_minutes": minutes <= 10,
               "zero_shot_at_least_0.8": zs["success"] >= 0.8}
    print(write_result("quick_pipeline", seeds=[0], metrics=metrics,
                       extra={"recipe": RECIPE, "args": DEMO_ARGS, "protocol": "open-loop",
                              "held_out_seeds": "9 000 000+"}))


if __name__ == "__main__":
    main()
