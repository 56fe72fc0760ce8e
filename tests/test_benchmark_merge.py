"""The from-scratch benchmark's result merge keeps the results of runs that are no longer on disk."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))
    import _common
    import scratch as module

    monkeypatch.setattr(_common, "RESULTS", tmp_path / "results")
    monkeypatch.setattr(module, "RESULTS", tmp_path / "results")
    monkeypatch.setattr(module, "RUNS", tmp_path / "runs" / "scratch")
    monkeypatch.setattr(module, "_plot", lambda curves, path: None)
    yield module
    sys.modules.pop("scratch", None)


def _run(root: Path, curve: list, finished: bool = True) -> None:
    root.mkdir(parents=True)
    data = {"curve": curve, "finished": finished, "frames": 200, "timings": {"collect": 6.0, "update": 6.0}}
    (root / "curve.json").write_text(json.dumps(data))


def test_merge_keeps_curves_of_runs_gone_from_disk_and_recomputes_medians(scratch, tmp_path):
    results = tmp_path / "results"
    results.mkdir()
    old = {
        "curves": {"scratch_a/tbc/X-v0/seed0": [[0, 0.1], [100, 0.95]],
                   "scratch_b/tbc/X-v0/seed0": [[0, 0.1], [100, 0.2]]},
        "metrics": {"minutes_per_100k/scratch_a/tbc/X-v0/seed0": 9.0,
                    "final_success/scratch_a/tbc/X-v0/median": 0.95},
        "seeds": [0], "unfinished": ["scratch_b/tbc/X-v0/seed0"],
    }
    (results / "scratch.json").write_text(json.dumps(old))
    # on disk (a fresh checkout): only variant b's seed 0, now finished, and a new seed 1
    _run(tmp_path / "runs" / "scratch_b" / "tbc_X-v0" / "seed0", [[0, 0.1], [100, 0.5], [200, 0.92]])
    _run(tmp_path / "runs" / "scratch_b" / "tbc_X-v0" / "seed1", [[0, 0.1], [100, 0.9]], finished=False)
    scratch.merge(["tbc/X-v0"])
    new = json.loads((results / "scratch.json").read_text())
    assert new["curves"]["scratch_a/tbc/X-v0/seed0"] == old["curves"]["scratch_a/tbc/X-v0/seed0"]
    assert new["curves"]["scratch_b/tbc/X-v0/seed0"][-1] == [200, 0.92]
    m = new["metrics"]
    assert m["minutes_per_100k/scratch_a/tbc/X-v0/seed0"] == 9.0
    assert m["final_success/scratch_a/tbc/X-v0/median"] == 0.95
    assert m["steps_to_0.9/scratch_a/tbc/X-v0/median"] == 100
    assert m["final_success/scratch_b/tbc/X-v0/median"] == pytest.approx((0.92 + 0.9) / 2)
    assert m["steps_to_0.9/scratch_b/tbc/X-v0/median"] == 150  # seeds reach 0.9 at 200 and 100
    assert m["minutes_per_100k/scratch_b/tbc/X-v0/seed0"] == 100.0  # 12 s per 200 steps
    assert new["unfinished"] == ["scratch_b/tbc/X-v0/seed1"]
    assert new["seeds"] == [0, 1]


def test_bc_online_drift_merge_keeps_old_curves_and_flags_unfinished(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))
    import _common
    import bc_online_drift as module

    results = tmp_path / "results"
    results.mkdir()
    monkeypatch.setattr(_common, "RESULTS", results)
    monkeypatch.setattr(module, "RESULTS", results)
    monkeypatch.setattr(module, "RUNS", tmp_path / "runs")
    (results / "bc_online_drift.json").write_text(json.dumps(
        {"curves": {"none/seed0": [[10, 0.9], [20, 0.5]]}, "metrics": {"none/seed0/success_at_0k": 0.9},
         "seeds": [0]}))
    _run(tmp_path / "runs" / "both_20k" / "seed1", [[10_000, 0.93], [20_000, 0.91]], finished=False)
    module.merge(["none", "both_20k"])
    new = json.loads((results / "bc_online_drift.json").read_text())
    assert new["curves"]["none/seed0"] == [[10, 0.9], [20, 0.5]]  # gone from disk, kept
    assert new["curves"]["both_20k/seed1"] == [[10_000, 0.93], [20_000, 0.91]]
    assert new["metrics"]["both_20k/seed1/success_at_20k"] == 0.91
    assert new["unfinished"] == ["both_20k/seed1"] and new["seeds"] == [0, 1]
    assert new["variants"]["both_20k"] == {"actor_frozen_frames": 20_000, "normalizer_frozen_frames": 100_000,
                                           "online_frames": 50_000}
    assert (results / "bc_online_drift.png").stat().st_size > 1000
    sys.modules.pop("bc_online_drift", None)


def test_tbc_lowest_success_after_first_reaching_the_level(monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))
    import tbc_vs_scratch as module

    assert module._lowest_after([[0, 0.2], [10, 0.93], [20, 0.5], [30, 0.95]], 0.9) == 0.5
    assert module._lowest_after([[0, 0.2], [10, 0.93]], 0.9) is None  # nothing after the crossing
    assert module._lowest_after([[0, 0.2], [10, 0.8]], 0.9) is None  # never reached
    sys.modules.pop("tbc_vs_scratch", None)


def test_bc_pretraining_keeps_the_successful_demo_episodes(monkeypatch):
    import torch
    from tensordict import TensorDict

    from tbc.pipeline import DemoSet

    monkeypatch.syspath_prepend(str(BENCH))
    import bc_pretraining

    T = 3
    done = torch.tensor([False, False, True] * 3).unsqueeze(-1)
    reward = torch.tensor([-1.0, -1.0, 0.0, -1.0, 0.0, -1.0, -1.0, -1.0, 0.0]).unsqueeze(-1)  # 1st, 3rd end solved
    td = TensorDict({"action": torch.arange(3 * T, dtype=torch.float32).unsqueeze(-1),
                     "next": {"done": done, "reward": reward}}, [3 * T])
    kept = bc_pretraining.successful_episodes(DemoSet(td, 3, 5, 250))
    assert (kept.episodes, kept.attempts, kept.student_steps) == (2, 5, 250)  # the costs stay those of all attempts
    assert kept.transitions["action"].reshape(-1).tolist() == [0, 1, 2, 6, 7, 8]
    with pytest.raises(ValueError, match="no demo episode succeeds"):
        bc_pretraining.successful_episodes(DemoSet(td[3:6], 1, 1, 50))
    sys.modules.pop("bc_pretraining", None)


def test_tbc_vs_scratch_refuses_a_seed_with_another_recipe_under_the_same_variant(tmp_path, monkeypatch):
    import dataclasses

    monkeypatch.syspath_prepend(str(BENCH))
    import tbc_vs_scratch

    from tbc.training import DDPGConfig

    variant = tmp_path / "tbc_x"
    (variant / "seed0").mkdir(parents=True)
    first = DDPGConfig("tbc/FetchPush-v0", seed=0, total_frames=100_000, bc_steps=16_000, bc_schedule="linear")
    old = first.to_dict()
    del old["anchor_coef"]  # a field an older run's config.json does not have counts as its default
    (variant / "seed0" / "config.json").write_text(json.dumps(old))
    same = dataclasses.replace(first, seed=3, total_frames=60_000)  # another seed and budget: the same recipe
    tbc_vs_scratch.check_same_recipe(variant / "seed3", same)
    tbc_vs_scratch.check_same_recipe(variant / "seed0", dataclasses.replace(first, bc_steps=8_000))  # itself: skipped
    with pytest.raises(ValueError, match=r"seed0 of the same variant .*bc_steps=16000 there, 8000 here"):
        tbc_vs_scratch.check_same_recipe(variant / "seed3", dataclasses.replace(same, bc_steps=8_000))
    sys.modules.pop("tbc_vs_scratch", None)


def test_tbc_merge_medians_cover_kept_curves_and_ratios_compare_common_seeds(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))
    import _common
    import tbc_vs_scratch as module

    results, runs = tmp_path / "results", tmp_path / "runs"
    results.mkdir()
    for mod in (_common, module):
        monkeypatch.setattr(mod, "RESULTS", results)
    monkeypatch.setattr(module, "RUNS", runs)
    monkeypatch.setattr(module, "_plot", lambda curves, dist, path: None)
    env = "tbc/YumiConstrainedPush-v0"
    old = {"curves": {f"scratch_p/{env}/seed0": [[0, 0.1], [100, 0.95]],  # runs no longer on disk
                      f"scratch_p/{env}/seed1": [[0, 0.1], [200, 0.95]]},
           "metrics": {f"steps_to_0.9/scratch_p/{env}/median": 400.0, f"ratio_steps_to_0.9/tbc_x_p/{env}": 9.0},
           "seeds": [0, 1]}
    (results / "tbc.json").write_text(json.dumps(old))
    root = runs / "fetch_to_yumiconstrained" / "Push"
    _run(root / "scratch_p" / "seed2", [[0, 0.1], [400, 0.95]])
    for seed in (0, 1):
        _run(root / "tbc_x_p" / f"seed{seed}", [[50, 0.95]])
    metrics = module.merge("Fetch", "YumiConstrained", ["Push"])
    assert metrics[f"steps_to_0.9/scratch_p/{env}/median"] == 200.0  # seeds 0, 1 (kept) and 2 (on disk)
    assert metrics[f"ratio_steps_to_0.9/tbc_x_p/{env}"] == round(50 / 150, 3)  # against scratch seeds 0 and 1 only
    assert metrics[f"ratio_seeds/tbc_x_p/{env}"] == 2
    sys.modules.pop("tbc_vs_scratch", None)


def test_ensemble_members_ranked_from_restart_results(tmp_path, monkeypatch):
    """benchmarks/shared_space_ensemble.py --from-results: every restart of the runs, best on validation first."""
    monkeypatch.syspath_prepend(str(BENCH))
    import _common
    from shared_space_ensemble import rank_restarts

    monkeypatch.setattr(_common, "RESULTS", tmp_path)
    key = "cycle{}/hand_to_yumiconstrained/push/val_success_last"
    for name, vals in (("a", [0.2, 0.5]), ("b", [0.4, 0.1, 0.45])):
        model = tmp_path / f"{name}.pt"
        for c in range(len(vals)):
            model.with_name(f"{name}_cycle{c}.pt").write_bytes(b"")
        metrics = {key.format(c): v for c, v in enumerate(vals)} | {"best_cycle": 0}
        (tmp_path / f"{name}.json").write_text(json.dumps({"model": str(model), "metrics": metrics}))
    ranked = rank_restarts(["a", "b"], ["Push"])
    assert [(v, Path(p).name) for v, p in ranked] == [
        (0.5, "a_cycle1.pt"), (0.45, "b_cycle2.pt"), (0.4, "b_cycle0.pt"), (0.2, "a_cycle0.pt"), (0.1, "b_cycle1.pt")]
    (tmp_path / "b_cycle1.pt").unlink()
    with pytest.raises(FileNotFoundError, match=r"restart 1's model .*b_cycle1\.pt is missing"):
        rank_restarts(["b"], ["Push"])
    with pytest.raises(FileNotFoundError, match="no result file"):
        rank_restarts(["c"], ["Push"])


def test_tbc_vs_scratch_translates_with_an_ensemble_of_models(tmp_path, monkeypatch):
    import torch

    from tbc.models import PairedAutoencoder, PairedAutoencoderEnsemble

    monkeypatch.syspath_prepend(str(BENCH))
    import tbc_vs_scratch

    torch.manual_seed(0)
    ae = PairedAutoencoder(28, 28, hidden=(8,), layout={"robot_a": "Fetch", "robot_b": "Fetch"})
    ae.fit_scalers(torch.randn(64, 28), torch.randn(64, 28))
    path = ae.save(tmp_path / "m.pt")
    one = tbc_vs_scratch._translator("Fetch", "Fetch", "Push", str(path), {"anchor": False, "hold": False})
    two = tbc_vs_scratch._translator("Fetch", "Fetch", "Push", [str(path), str(path)], {"anchor": False, "hold": False})
    assert isinstance(two.cross_decode.model, PairedAutoencoderEnsemble)
    a, b = one.run(5), two.run(5)  # two copies of one model translate as that model
    assert torch.allclose(a.transitions["action"], b.transitions["action"], atol=1e-5)
    with pytest.raises(ValueError, match="m.pt"):  # a model of another robot pair is refused by name
        tbc_vs_scratch._translator("Fetch", "YumiConstrained", "Push", [str(path)], {"anchor": False, "hold": False})
    sys.modules.pop("tbc_vs_scratch", None)
