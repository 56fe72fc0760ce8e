"""The results page is generated from the result files: it must be current and short."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _report():
    spec = importlib.util.spec_from_file_location("report", ROOT / "benchmarks" / "report.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_benchmarks_md_is_what_the_result_files_say():
    report = _report()
    text = report.render()
    assert (ROOT / "BENCHMARKS.md").read_text() == text, "run python benchmarks/report.py"
    assert text.count("\n") <= report.MAX_LINES
    # every recipe has its row, with the figure its evidence records
    from tbc.recipes import RECIPES

    for name, r in RECIPES.items():
        row = next(line for line in text.splitlines() if line.startswith(f"| `{name}` |"))
        assert f"{r.evidence.figures['zero_shot_success_last']:.3f}" in row, name
