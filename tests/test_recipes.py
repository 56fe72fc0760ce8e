"""The transfer recipes: validated, named as their env ids, each with evidence; resumable evaluation stages."""

from __future__ import annotations

import json

import pytest
import torch

from tbc.recipes import (
    RECIPES,
    SharedSpaceStage,
    TrainingStage,
    TranslationStage,
    TwinsStage,
    get_recipe,
)
from tbc.recipes.recipe import Recipe

RESULTS = __import__("pathlib").Path(__file__).resolve().parent.parent / "benchmarks" / "results"


def test_every_recipe_is_named_as_its_env_ids_and_cites_existing_result_files():
    assert {"fetch_to_yumiconstrained/push", "fetch_to_yumiconstrained/pushsphere",
            "fetch_to_yumiconstrained/pickandplace", "fetch_to_yumiconstrained/pickandplacebutton",
            "handtips_to_yumiconstrained/push"} <= set(RECIPES)
    for name, r in RECIPES.items():
        assert name == f"{r.teacher.lower()}_to_{r.student.lower()}/{r.task.lower()}"
        assert r.evidence.figures and r.evidence.seeds and r.evidence.results, name
        for f in r.evidence.results:
            assert (RESULTS / f).exists(), (name, f)
        assert 0 < r.evidence.figures["zero_shot_success_last"] <= 1, name


def test_recorded_figures_match_their_result_files():
    # the headline's zero-shot figure is the one in its result file, not a number typed twice
    push = get_recipe("fetch_to_yumiconstrained/push")
    doc = json.loads((RESULTS / push.evidence.results[0]).read_text())
    assert round(doc["metrics"]["fetch_to_yumiconstrained/push/success_last"], 3) == \
        push.evidence.figures["zero_shot_success_last"]
    tbc = json.loads((RESULTS / "tbc.json").read_text())["metrics"]
    key = "tbc_ow5s1r0s32_retry_sync_dher0_frozen_anchor1_bcf3_pol80/tbc/YumiConstrainedPush-v0"
    assert tbc[f"ratio_steps_to_0.9/{key}"] == push.evidence.figures["ratio_steps_to_0.9"]


def test_protocols_are_named_and_the_coupled_recipes_report_both():
    push = get_recipe("fetch_to_yumiconstrained/push")
    assert set(push.protocols()) == {"coupled", "open-loop"}
    assert not push.protocols()["open-loop"].retry and not push.protocols()["open-loop"].sync_object
    assert list(get_recipe("fetch_to_yumiconstrained/pickandplace").protocols()) == ["open-loop"]
    # the Push demos push with a closed gripper: the one option that differs from the zero-shot translation
    diff = {k for k, v in push.translation.to_dict().items() if push.demo_translation.to_dict()[k] != v}
    assert diff == {"pusher_gap"}


def test_bad_recipes_and_stages_fail_with_the_value_named():
    with pytest.raises(ValueError, match="does not match its robots and task"):
        Recipe("fetch_to_yumiconstrained/push", "Fetch", "YumiConstrained", "PushSphere")
    with pytest.raises(ValueError, match="must look like"):
        Recipe("Fetch->YuMi", "Fetch", "YumiConstrained", "Push")
    with pytest.raises(ValueError, match="env ids that do not exist"):
        Recipe("fetch_to_yumiconstrained/juggle", "Fetch", "YumiConstrained", "Juggle")
    with pytest.raises(ValueError, match="via_prob must be a share"):
        TwinsStage(via_prob=1.5)
    with pytest.raises(ValueError, match="ensemble \\(3\\) must be <= restarts \\(2\\)"):
        SharedSpaceStage(restarts=2, ensemble=3)
    with pytest.raises(ValueError, match="unknown SharedSpaceConfig fields"):
        SharedSpaceStage({"epoch": 3})
    with pytest.raises(ValueError, match="unknown translation options \\['gian'\\]"):
        TranslationStage().updated({"gian": 1})
    with pytest.raises(TypeError, match="anchor must be a bool"):
        TranslationStage(anchor=1)
    with pytest.raises(ValueError, match="must not set \\['seed'\\]"):
        TrainingStage(tbc={"seed": 3})
    with pytest.raises(ValueError, match="unknown DDPGConfig fields"):
        TrainingStage(scratch={"polyakk": 0.8})
    with pytest.raises(ValueError, match="scale must be in"):
        get_recipe("fetch_to_yumiconstrained/push").at_scale(0)
    with pytest.raises(ValueError, match="unknown recipe 'fetch_to_yumi/push'"):
        get_recipe("fetch_to_yumi/push")


def test_scaling_keeps_a_figure_worth_its_name():
    small = get_recipe("handtips_to_yumiconstrained/push").at_scale(0.1)
    assert small.twins.episodes == 500 and small.zero_shot.episodes == 100  # never fewer than 100 held out
    assert small.shared_space.ensemble <= small.shared_space.restarts
    assert get_recipe("fetch_to_yumiconstrained/push").at_scale(1) is get_recipe("fetch_to_yumiconstrained/push")
    cfg = small.training.tbc_config(small.target_id, seed=2)
    assert cfg.seed == 2 and cfg.bc_final == 3.0 and cfg.polyak == 0.8 and cfg.total_frames == 10_000


def _translator():
    from tbc.models import PairedAutoencoder
    from tbc.pipeline import build_translator

    ae = PairedAutoencoder(28, 28)
    torch.manual_seed(0)
    _ = ae.fit_scalers(torch.randn(50, 28), torch.randn(50, 28))
    return build_translator("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0", ae)


class _Killed(Exception):
    pass


def _dies_after(tr, n):
    """Make ``tr.run`` raise after ``n`` episodes, as a kill would stop it."""
    real, calls = tr.run, {"n": 0}

    def run(seed, *a, **k):
        if calls["n"] == n:
            raise _Killed
        calls["n"] += 1
        return real(seed, *a, **k)

    tr.run = run
    return real


def test_zero_shot_evaluation_resumes_to_the_uninterrupted_result(tmp_path):
    from tbc.pipeline.resumable import evaluate_translation

    tr = _translator()
    whole = evaluate_translation(tr, range(5), tmp_path / "whole.json", progress=False)
    real = _dies_after(tr, 3)
    with pytest.raises(_Killed):
        evaluate_translation(tr, range(5), tmp_path / "cut.json", flush_every=2, progress=False)
    saved = json.loads((tmp_path / "cut.json").read_text())
    assert len(saved["rows"]) == 2 and not saved["complete"]  # the last complete write survived
    tr.run = real
    assert evaluate_translation(tr, range(5), tmp_path / "cut.json", progress=False) == whole
    with pytest.raises(ValueError, match="other seeds or another translation"):
        evaluate_translation(tr, range(6), tmp_path / "cut.json", progress=False)


class _FakeTranslator:
    """Deterministic in the seed: even seeds succeed; the action records the seed."""

    def run(self, seed):
        from tensordict import TensorDict

        from tbc.pipeline.transfer import TranslatedEpisode

        td = TensorDict({"action": torch.full((3, 4), float(seed))}, [3])
        return TranslatedEpisode(success=seed % 2 == 0, steps=3, transitions=td, min_grip_object_distance=0.0)


def test_demo_collection_resumes_to_the_uninterrupted_demos(tmp_path):
    from tbc.pipeline.resumable import collect_demos_resumable

    tr = _FakeTranslator()
    whole = collect_demos_resumable(tr, 7, tmp_path / "whole", seed=10, chunk=2, progress=False)
    assert (whole.episodes, whole.attempts, whole.student_steps) == (4, 7, 21)
    real = _dies_after(tr, 5)
    with pytest.raises(_Killed):
        collect_demos_resumable(tr, 7, tmp_path / "cut", seed=10, chunk=2, progress=False)
    assert json.loads((tmp_path / "cut" / "progress.json").read_text())["rows"][-1]["attempts"] == 2  # 2 chunks done
    tr.run = real
    cut = collect_demos_resumable(tr, 7, tmp_path / "cut", seed=10, chunk=2, progress=False)
    assert (cut.episodes, cut.attempts, cut.student_steps) == (whole.episodes, whole.attempts, whole.student_steps)
    assert torch.equal(cut.transitions["action"], whole.transitions["action"])
    assert cut.transitions["action"][:, 0].unique().tolist() == [10.0, 12.0, 14.0, 16.0]
    with pytest.raises(ValueError, match="other seeds or another translation"):
        collect_demos_resumable(tr, 7, tmp_path / "cut", seed=11, chunk=2, progress=False)
    with pytest.raises(RuntimeError, match="0 of 1 translated episodes succeeded"):
        collect_demos_resumable(tr, 1, tmp_path / "none", seed=1, progress=False)
