"""Wall time of ``make demo``: the ``--quick`` Fetch -> YuMi pipeline of ``examples/fetch_to_yumi.py``.

Runs the recipe's ``main(["--quick", ...])`` from an empty run folder (nothing reused) and records the total
wall time and that of each stage (twins, shared space, zero-shot, demos, TBC, scratch) plus the success
figures the recipe prints. Bar (issue #9): the whole pipeline in <= 15 minutes on this machine.

Usage::

    python benchmarks/quick_pipeline.py [--seed 0] [--out runs/quick_pipeline]

Writes ``benchmarks/results/quick_pipeline.json``.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import re
import shutil
import sys
import time
from pathlib import Path

from _common import write_result

_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
sys.path.insert(0, str(_HERE.parent / "examples"))


class _StageClock(io.TextIOBase):
    """A stdout tee that timestamps the recipe's ``[k/6]`` stage lines."""

    def __init__(self, out) -> None:
        self.out, self.marks, self.t0 = out, [], time.perf_counter()

    def write(self, s: str) -> int:
        for m in re.finditer(r"\[(\d)/6\]", s):
            self.marks.append((int(m.group(1)), time.perf_counter() - self.t0))
        return self.out.write(s)

    def flush(self) -> None:
        self.out.flush()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=_HERE.parent / "runs" / "quick_pipeline")
    args = parser.parse_args()
    import fetch_to_yumi

    if args.out.exists():
        shutil.rmtree(args.out)  # time the whole pipeline, nothing resumed
    clock = _StageClock(sys.stdout)
    with contextlib.redirect_stdout(clock):
        summary = fetch_to_yumi.main(["--quick", "--out", str(args.out), "--seed", str(args.seed)])
    total = time.perf_counter() - clock.t0
    names = {1: "twins", 2: "shared_space", 3: "zero_shot", 4: "demos", 5: "tbc", 6: "scratch"}
    ends = [t for _, t in clock.marks[1:]] + [total]
    metrics = {"total_minutes": round(total / 60, 2), "under_15_minutes": total <= 15 * 60,
               **{f"stage_seconds/{names[k]}": round(end - t, 1) for (k, t), end in zip(clock.marks, ends, strict=True)},
               "zero_shot_success": summary["zero_shot"]["success"],
               "tbc_final_success": summary["tbc_curve"][-1][1], "scratch_final_success": summary["scratch_curve"][-1][1]}
    curves = {f"tbc/{summary['ids']['target_student']}/seed{args.seed}": summary["tbc_curve"],
              f"scratch/{summary['ids']['target_student']}/seed{args.seed}": summary["scratch_curve"]}
    print(write_result("quick_pipeline", seeds=[args.seed], metrics=metrics, curves=curves))


if __name__ == "__main__":
    main()
