"""End-to-end smoke runs of every example with small settings."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_quickstart(tmp_path):
    summary = _load("quickstart").main(["--out", str(tmp_path), "--episodes", "2"])
    assert (tmp_path / "teacher_start.png").stat().st_size > 1000
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved == json.loads(json.dumps(summary))
    assert all(t["goal_mismatch_m"] < 1e-3 and t["start_mismatch_xy_m"] < 1e-3 for t in saved["twins"])
    assert saved["random_rollout"]["steps"] == 50


def test_collect_twins(tmp_path):
    summary = _load("collect_twins").main(["--episodes", "2", "--chunk-size", "2", "--out", str(tmp_path / "tw")])
    assert summary["episodes"] == 2 and summary["kept"] >= 2
    assert (tmp_path / "tw" / "meta.json").exists()


def test_collect_twins_help(capsys):
    import pytest

    with pytest.raises(SystemExit) as exc:
        _load("collect_twins").main(["--help"])
    assert exc.value.code == 0
    assert "--teacher" in capsys.readouterr().out


def test_train_from_scratch_smoke(tmp_path):
    res = _load("train_from_scratch").main(
        ["--frames", "200", "--out", str(tmp_path / "s"), "--eval-every", "100", "--eval-episodes", "2",
         "--recipe", "fetch_push",
         "--set", "batch_size=16", "updates_per_cycle=2", "hidden=[16]", "episodes_per_cycle=1"])
    assert res.frames == 200 and len(res.curve) == 3
    saved = json.loads((tmp_path / "s" / "config.json").read_text())
    # the recipe's settings are applied, and --set wins over them
    assert saved["replay_priority"] == "goal_motion" and saved["fused_adam"] is True and saved["hidden"] == [16]
    assert (tmp_path / "s" / "curve.png").exists()
    # the saved policy, reloaded, is the one training evaluated: same seeds give the curve's last point
    ev = _load("evaluate_policy").main(["--run", str(tmp_path / "s"), "--episodes", "2", "--seed", "1000000",
                                        "--out", str(tmp_path / "ev.json"), "--filmstrip", str(tmp_path / "ep.png")])
    assert ev["success"] == res.curve[-1][1] and ev["trained_frames"] == 200
    assert json.loads((tmp_path / "ev.json").read_text()) == ev
    from PIL import Image

    width, height = Image.open(tmp_path / "ep.png").size
    assert (width, height) == (8 * 480, 480)  # 8 frames of the default 480 x 480 render side by side


def test_evaluate_policy_missing_run(tmp_path, capsys):
    import pytest

    with pytest.raises(SystemExit):
        _load("evaluate_policy").main(["--run", str(tmp_path / "nothing")])
    assert "no tbc DDPG checkpoint" in capsys.readouterr().err


def test_train_from_scratch_bad_config(capsys):
    import pytest

    with pytest.raises(SystemExit):
        _load("train_from_scratch").main(["--set", "batchsize=3"])
    assert "unknown DDPGConfig fields" in capsys.readouterr().err


def test_transfer_list_and_a_small_recipe_run_that_resumes(tmp_path, capsys):
    import dataclasses

    from tbc.recipes import TrainingStage, ZeroShotStage, get_recipe

    mod = _load("transfer")
    assert mod.main(["--list"]) == {}
    assert "fetch_to_yumiconstrained/push" in capsys.readouterr().out
    # the command at a small scale, through the zero-shot stage (what `make demo` runs, smaller)
    out = tmp_path / "pnp"
    summary = mod.main(["--recipe", "fetch_to_yumiconstrained/pickandplace", "--scale", "0.004", "--until",
                        "shared_space", "--out", str(out)])
    assert summary["twins"]["episodes"] == 20 and (out / "shared_space" / "restart0.pt").exists()
    import pytest

    with pytest.raises(SystemExit):  # the folder holds a run at another scale
        mod.main(["--recipe", "fetch_to_yumiconstrained/pickandplace", "--scale", "0.01", "--out", str(out)])
    assert "another recipe or scale" in capsys.readouterr().err
    # every stage, on a recipe made tiny (the library call the command makes)
    from tbc.recipes import run_recipe

    small = dataclasses.replace(
        get_recipe("fetch_to_yumiconstrained/pickandplace").at_scale(0.004), zero_shot=ZeroShotStage(episodes=3),
        training=TrainingStage(frames=200, eval_every=100, eval_episodes=2, seeds=(0,),
                               tbc={"pretrain_updates": 3, "batch_size": 16, "updates_per_cycle": 2, "hidden": [16],
                                    "episodes_per_cycle": 1, "demo_batch_size": 8},
                               scratch={"batch_size": 16, "updates_per_cycle": 2, "hidden": [16],
                                        "episodes_per_cycle": 1}))
    res = run_recipe(small, tmp_path / "all", progress=False)
    assert res["zero_shot"]["open-loop"]["episodes"] == 3 and res["demos"]["attempts"] == 5
    assert set(res["training"]["curves"]) == {"tbc/seed0", "scratch/seed0"}
    assert res["training"]["curves"]["tbc/seed0"][0][0] == res["demos"]["student_steps"]
    for name in ("summary.json", "comparison.png", "translated_episode.png", "demos.pt"):
        assert (tmp_path / "all" / name).stat().st_size > 100, name
    again = run_recipe(small, tmp_path / "all", progress=False)  # every stage resumes from disk
    assert again == json.loads(json.dumps(res))


def test_shared_space_and_zero_shot_quick(tmp_path):
    res = _load("train_shared_space").main(["--quick", "--out", str(tmp_path / "ae.pt")])
    assert (tmp_path / "ae.pt").exists() and res.model.layout["robot_b"] == "YumiConstrained"
    out = _load("zero_shot").main(["--quick", "--model", str(tmp_path / "ae.pt"), "--out", str(tmp_path / "zs.json")])
    assert out["episodes"] == 5 and 0.0 <= out["success"] <= out["success_any"] <= 1.0
    assert out["protocol"] == "open-loop"
    assert json.loads((tmp_path / "zs.json").read_text()) == out
    # several models are translated as their ensemble: two copies of one model translate as that model
    twice = _load("zero_shot").main(["--quick", "--model", str(tmp_path / "ae.pt"), str(tmp_path / "ae.pt")])
    assert twice == out
    fed = _load("zero_shot").main(["--quick", "--model", str(tmp_path / "ae.pt"), "--translation", "feedforward=1",
                                   'feedforward_source="teacher"',
                                   "gain=0.3"])
    assert fed["episodes"] == 5 and 0.0 <= fed["success"] <= fed["success_any"] <= 1.0
    pushed = _load("zero_shot").main(["--quick", "--model", str(tmp_path / "ae.pt"), "--recipe",
                                      "fetch_to_yumiconstrained/push"])
    assert pushed["task"] == "Push" and pushed["protocol"] == "coupled"
    assert 0.0 <= pushed["success"] <= pushed["success_any"] <= 1.0
    apart = _load("zero_shot").main(["--quick", "--model", str(tmp_path / "ae.pt"), "--recipe",
                                     "fetch_to_yumiconstrained/push", "--protocol", "open-loop"])
    assert apart["protocol"] == "open-loop"


def test_train_tbc_smoke_and_bad_args(tmp_path, capsys):
    import pytest

    model = tmp_path / "ae.pt"
    _load("train_shared_space").main(["--quick", "--out", str(model)])
    mod = _load("train_tbc")
    args = ["--model", str(model), "--recipe", "fetch_to_yumiconstrained/pickandplace", "--demo-attempts", "40",
            "--frames", "200", "--out",
            str(tmp_path / "t"), "--eval-every", "100", "--eval-episodes", "2", "--set", "batch_size=16",
            "updates_per_cycle=2", "hidden=[16]", "episodes_per_cycle=1", "pretrain_updates=3", "demo_batch_size=8"]
    res = mod.main(args)
    assert res.frames == 200 and len(res.curve) == 3
    from tbc.pipeline import DemoSet

    saved = DemoSet.load(tmp_path / "t" / "demos.pt")
    assert saved.attempts == 40 and saved.episodes >= 1 and saved.student_steps == 2000 and res.curve[0][0] == saved.student_steps
    with pytest.raises(SystemExit):
        mod.main(["--model", str(tmp_path / "missing.pt")])
    assert "does not exist" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        mod.main([*args[:2], "--set", "demo_batch_size=-1"])
    assert "demo_batch_size" in capsys.readouterr().err


def test_train_ppo_quick_and_bad_config(tmp_path, capsys):
    import pytest

    res = _load("train_ppo").main(["--quick", "--out", str(tmp_path / "p")])
    assert res.frames == 4000 and [x for x, _ in res.curve] == [0, 2000, 4000]
    assert (tmp_path / "p" / "curve.png").exists() and (tmp_path / "p" / "checkpoint.pt").exists()
    with pytest.raises(SystemExit):
        _load("train_ppo").main(["--set", "epoch=3"])
    assert "unknown PPOConfig fields" in capsys.readouterr().err
