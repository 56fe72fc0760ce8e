"""benchmarks/plot_tbc.py: medians over seeds at shared steps, a PNG per comparison, clear errors."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"


@pytest.fixture
def plot_tbc(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))
    import plot_tbc as module

    monkeypatch.setattr(module, "RESULTS", tmp_path)
    yield module
    sys.modules.pop("plot_tbc", None)


def test_median_curve_uses_the_steps_all_seeds_have(plot_tbc):
    x, y = plot_tbc.median_curve([[[0, 0.1], [10, 0.5], [20, 0.9]], [[0, 0.3], [10, 0.7]], [[0, 0.2], [10, 0.6]]])
    assert x.tolist() == [0, 10] and y.tolist() == pytest.approx([0.2, 0.6])


def test_plot_writes_a_png_and_names_missing_kinds(plot_tbc, tmp_path, capsys):
    env = "tbc/YumiConstrainedPush-v0"
    doc = {"curves": {f"scratch/{env}/seed0": [[0, 0.1], [10, 0.4]], f"tbc/{env}/seed0": [[5, 0.3], [10, 0.9]]},
           "distance_curves": {f"tbc/{env}/seed0": [[5, 0.03], [10, 0.02]]}}
    (tmp_path / "tbc.json").write_text(json.dumps(doc))
    out = plot_tbc.main(["--env", env, "--kinds", "scratch", "tbc", "--out", "cmp", "--results", str(tmp_path / "tbc.json")])
    assert out == tmp_path / "cmp.png" and out.stat().st_size > 1000
    with pytest.raises(SystemExit):
        plot_tbc.main(["--env", env, "--kinds", "tbc_nope", "--out", "x", "--results", str(tmp_path / "tbc.json")])
    assert f"no curves tbc_nope/{env}/seed*" in capsys.readouterr().err
