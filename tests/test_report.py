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


def test_recipe_runs_are_collected_under_the_issue_metric_names(tmp_path):
    import json
    import sys

    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        spec = importlib.util.spec_from_file_location("bench_recipes", ROOT / "benchmarks" / "recipes.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
    from tbc.recipes import get_recipe

    run = tmp_path / "run"
    run.mkdir()
    recipe = get_recipe("fetch_to_yumiconstrained/push")
    (run / "recipe.json").write_text(json.dumps({"recipe": recipe.describe(), "scale": 1.0}))
    (run / "timings.json").write_text(json.dumps({"twins": 60.0, "training": 540.0}))
    steps = {f"{k}/steps_to_{lvl}/median": v for k in ("tbc", "scratch") for lvl, v in
             ((0.5, 10_000.0), (0.8, 30_000.0), (0.9, 50_000.0 if k == "tbc" else 120_000.0))}
    (run / "summary.json").write_text(json.dumps({
        "recipe": recipe.name, "scale": 1.0, "seeds": [0, 1, 2],
        "zero_shot": {"coupled": {"episodes": 300, "success": 0.97, "success_any": 0.98},
                      "open-loop": {"episodes": 300, "success": 0.89, "success_any": 0.91}},
        "demos": {"episodes": 146, "attempts": 200, "student_steps": 10_000},
        "training": {"curves": {"tbc/seed0": [[10_000, 0.7], [50_000, 0.9]]},
                     "steps": {**steps, "ratio_steps_to_0.9": 50 / 120}}}))
    name, m, curves, seeds = mod.collect(run)
    assert name == "fetch_to_yumiconstrained/push" and seeds == [0, 1, 2]
    assert m[f"{name}/zero_shot_success_last"] == 0.97  # the recipe's own protocol (coupled)
    assert m[f"{name}/zero_shot/open-loop/success_last"] == 0.89
    assert m[f"{name}/steps_to_0.9/tbc/median"] == 50_000 and m[f"{name}/steps_to_0.9/scratch/median"] == 120_000
    assert m[f"{name}/ratio_steps_to_0.9"] == 50 / 120 and m[f"{name}/minutes"] == 10.0
    assert curves == {f"{name}/tbc/seed0": [[10_000, 0.7], [50_000, 0.9]]}
