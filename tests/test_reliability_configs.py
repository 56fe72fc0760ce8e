"""Bad configs: every recipe validates its config up front, with a message naming the field.

Two levels: the config classes (``TwinConfig``, ``SharedSpaceConfig``, ``DDPGConfig`` and TBC's
``tbc_config``) reject unknown keys, wrong types and impossible values when they are built; and every
example script (the recipes) turns such input into a usage error (exit code 2, field named on stderr)
before it runs a single episode or epoch.

"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
import torch

import tbc.envs  # noqa: F401
from tbc.data import TwinConfig
from tbc.models import PairedAutoencoder, SharedSpaceConfig
from tbc.training import DDPGConfig

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
PAIR = ("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0")


def _named(cases: list) -> list:
    """Give every row the id ``field=value`` of the change it makes."""
    out = []
    for case in cases:
        values, marks = (case.values, case.marks) if hasattr(case, "values") else (case, ())
        out.append(pytest.param(*values, marks=marks, id=",".join(f"{k}={v!r}" for k, v in values[0].items())))
    return out


# --------------------------------------------------------------------------------- config classes
TWIN_CASES = [
    ({"n_episode": 5}, ValueError, r"unknown TwinConfig fields \['n_episode'\]"),
    ({"n_episodes": "5"}, ValueError, r"TwinConfig\.n_episodes must be a positive int"),
    ({"n_episodes": 0}, ValueError, r"TwinConfig\.n_episodes"),
    ({"chunk_size": 0}, ValueError, r"TwinConfig\.chunk_size"),
    ({"workers": True}, ValueError, r"TwinConfig\.workers"),
    ({"spec_from": "both"}, ValueError, r"TwinConfig\.spec_from"),
    ({"teacher_noise": -0.1}, ValueError, r"TwinConfig\.teacher_noise"),
    pytest.param({"teacher_noise": "0.1"}, (TypeError, ValueError), r"TwinConfig\.teacher_noise"),
    pytest.param({"seed": "3"}, (TypeError, ValueError), r"TwinConfig\.seed"),
    pytest.param({"max_attempts": 2}, ValueError, r"TwinConfig\.max_attempts"),
    pytest.param({"max_attempts": -3}, ValueError, r"TwinConfig\.max_attempts"),
    pytest.param({"teacher_id": "tbc/NoSuchRobotPush-v0"}, ValueError, r"TwinConfig\.teacher_id"),
]


@pytest.mark.parametrize(("change", "exc", "pattern"), _named(TWIN_CASES))
def test_twin_config_rejects(change, exc, pattern):
    with pytest.raises(exc, match=pattern):
        TwinConfig.from_dict({"teacher_id": PAIR[0], "student_id": PAIR[1], "n_episodes": 5, **change})


SHARED_CASES = [
    ({"cycle": 3}, ValueError, r"unknown SharedSpaceConfig fields \['cycle'\]"),
    ({"cycles": 0}, ValueError, r"SharedSpaceConfig\.cycles must be a positive int"),
    ({"cycles": 2.0}, ValueError, r"SharedSpaceConfig\.cycles"),
    ({"batch_size": -1}, ValueError, r"SharedSpaceConfig\.batch_size"),
    ({"lr": float("nan")}, ValueError, r"SharedSpaceConfig\.lr must be a positive finite number"),
    ({"lambda_sim": -1.0}, ValueError, r"SharedSpaceConfig\.lambda_sim"),
    ({"lambda_cross": float("inf")}, ValueError, r"SharedSpaceConfig\.lambda_cross must be a non-negative"),
    ({"offset_weight": 0.0}, ValueError, r"SharedSpaceConfig\.offset_weight must be a positive finite number"),
    ({"offset_weight": True}, ValueError, r"SharedSpaceConfig\.offset_weight"),
    ({"val_fraction": 1.0}, ValueError, r"SharedSpaceConfig\.val_fraction"),
    ({"hidden": [60, 0]}, ValueError, r"SharedSpaceConfig\.hidden must be a sequence of positive ints"),
    ({"hidden": "60"}, ValueError, r"SharedSpaceConfig\.hidden"),
    ({"reinit_each_cycle": "no"}, ValueError, r"SharedSpaceConfig\.reinit_each_cycle must be a bool"),
    ({"dtw_band": -2}, ValueError, r"SharedSpaceConfig\.dtw_band"),
    ({"activation": "gelu"}, ValueError, r"SharedSpaceConfig\.activation must be one of"),
    ({"seed": -1}, ValueError, r"SharedSpaceConfig\.seed"),
]


@pytest.mark.parametrize(("change", "exc", "pattern"), _named(SHARED_CASES))
def test_shared_space_config_rejects(change, exc, pattern):
    with pytest.raises(exc, match=pattern):
        SharedSpaceConfig.from_dict(change)


def test_shared_space_config_round_trips_through_a_dict():
    from dataclasses import asdict

    cfg = SharedSpaceConfig(cycles=3, hidden=[32, 16], dtw_band=4)
    assert SharedSpaceConfig.from_dict(asdict(cfg)) == cfg and cfg.hidden == (32, 16)


DDPG_CASES = [
    ({"batchsize": 3}, ValueError, r"unknown DDPGConfig fields \['batchsize'\]"),
    ({"total_frames": 1.5}, TypeError, r"DDPGConfig\.total_frames must be an int"),
    ({"batch_size": 512, "buffer_size": 100}, ValueError, r"DDPGConfig\.batch_size \(512\) must not exceed buffer_size"),
    ({"gamma": 1.0}, ValueError, r"DDPGConfig\.gamma"),
    ({"her_ratio": 1.5}, ValueError, r"DDPGConfig\.her_ratio"),
    ({"polyak": float("nan")}, ValueError, r"DDPGConfig\.polyak"),
    ({"eval_episodes": 0}, ValueError, r"DDPGConfig\.eval_episodes"),
    ({"hidden": [64, 0]}, ValueError, r"DDPGConfig\.hidden"),
    ({"bc_schedule": "cosine"}, ValueError, r"DDPGConfig\.bc_schedule"),
    ({"env_id": "tbc/NoSuchRobotPush-v0"}, ValueError, r"unknown env id 'tbc/NoSuchRobotPush-v0'"),
    pytest.param({"actor_lr": -1.0}, ValueError, r"DDPGConfig\.actor_lr"),
    pytest.param({"noise_sigma": -0.1}, ValueError, r"DDPGConfig\.noise_sigma"),
    pytest.param({"random_eps": 1.5}, ValueError, r"DDPGConfig\.random_eps"),
    pytest.param({"q_filter": "yes"}, TypeError, r"DDPGConfig\.q_filter"),
    pytest.param({"make_kwargs": "dense"}, TypeError, r"DDPGConfig\.make_kwargs"),
    pytest.param({"seed": -1}, ValueError, r"DDPGConfig\.seed"),
    pytest.param({"bc_coef": float("nan")}, ValueError, r"DDPGConfig\.bc_coef"),
]


@pytest.mark.parametrize(("change", "exc", "pattern"), _named(DDPG_CASES))
def test_ddpg_config_rejects(change, exc, pattern):
    with pytest.raises(exc, match=pattern):
        DDPGConfig.from_dict({"env_id": "tbc/FetchPush-v0", **change})


def test_tbc_config_rejects():
    from tbc.pipeline.tbc_training import tbc_config

    with pytest.raises(ValueError, match="anneal_fraction"):
        tbc_config("tbc/FetchPush-v0", total_frames=1000, anneal_fraction=0.0)
    with pytest.raises(ValueError, match=r"unknown DDPGConfig fields \['demo_batchsize'\]"):
        tbc_config("tbc/FetchPush-v0", total_frames=1000, demo_batchsize=3)
    with pytest.raises(ValueError, match=r"DDPGConfig\.batch_size .* must not exceed buffer_size"):
        tbc_config("tbc/FetchPush-v0", total_frames=1000, batch_size=64, buffer_size=10)


# ------------------------------------------------------------------------------------ the recipes
def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _usage_error(capsys, name: str, argv: list[str], pattern: str) -> None:
    import re

    with pytest.raises(SystemExit) as exc:
        _load(name).main(argv)
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    assert re.search(pattern, err), err


@pytest.fixture
def model_files(tmp_path) -> dict[str, Path]:
    torch.manual_seed(0)
    fetch_fetch = PairedAutoencoder(28, 28, layout={"robot_a": "Fetch", "robot_b": "Fetch"})
    plain = PairedAutoencoder(28, 28)
    files = {"fetch_fetch": fetch_fetch.save(tmp_path / "fetch_fetch.pt"), "plain": plain.save(tmp_path / "plain.pt")}
    trunc = tmp_path / "trunc.pt"
    trunc.write_bytes(files["plain"].read_bytes()[:500])
    files["trunc"] = trunc
    return files


def test_quickstart_and_collect_twins_usage_errors(capsys, tmp_path):
    out = tmp_path / "out"
    _usage_error(capsys, "quickstart", ["--out", str(out), "--episodes", "0"], r"--episodes must be >= 1")
    _usage_error(capsys, "quickstart", ["--out", str(out), "--teacher", "tbc/Nope-v0"], r"--teacher: unknown env id")
    _usage_error(capsys, "quickstart", ["--out", str(out), "--seed", "-4"], r"--seed must be >= 0")
    _usage_error(capsys, "collect_twins", ["--out", str(out), "--episodes", "0"], r"TwinConfig\.n_episodes")
    _usage_error(capsys, "collect_twins", ["--out", str(out), "--student", "tbc/Nope-v0"], r"--student: unknown env id")
    _usage_error(capsys, "collect_twins", ["--out", str(out), "--noise", "-1"], r"TwinConfig\.teacher_noise")
    _usage_error(capsys, "collect_twins", ["--out", str(out), "--workers", "0"], r"TwinConfig\.workers")
    _usage_error(capsys, "collect_twins", ["--out", str(out), "--episodes", "many"], r"--episodes: invalid int")
    assert not out.exists()  # nothing started


def test_train_shared_space_usage_errors(capsys, tmp_path):
    out = tmp_path / "m" / "ae.pt"
    _usage_error(capsys, "train_shared_space", ["--quick", "--out", str(out), "--set", "hidden=[0]"],
                 r"SharedSpaceConfig\.hidden")
    assert not (tmp_path / "m").exists()  # checked before the quick twins were generated
    _usage_error(capsys, "train_shared_space", ["--quick", "--out", str(out), "--set", "cycle=3"],
                 r"unknown SharedSpaceConfig fields \['cycle'\]")
    _usage_error(capsys, "train_shared_space", ["--quick", "--out", str(out), "--set", "latent_dim=big"],
                 r"--set latent_dim: value must be JSON")
    _usage_error(capsys, "train_shared_space", ["--twins", str(tmp_path), "--epochs", "0", "--out", str(out)],
                 r"SharedSpaceConfig\.epochs_per_cycle")
    _usage_error(capsys, "train_shared_space", ["--twins", str(tmp_path / "none"), "--out", str(out)],
                 r"--twins: .*none: no twin dataset")
    _usage_error(capsys, "train_shared_space", ["--out", str(out)], r"--twins is required")


def test_zero_shot_usage_errors(capsys, model_files, tmp_path):
    fetch = str(model_files["fetch_fetch"])
    _usage_error(capsys, "zero_shot", ["--model", fetch, "--episodes", "0"], r"--episodes must be >= 1")
    _usage_error(capsys, "zero_shot", ["--model", fetch, "--translation", "gain=-1"],
                 r"--translation: TranslationStage\.gain must be None or a positive number")
    _usage_error(capsys, "zero_shot", ["--model", fetch, "--translation", "gian=1"],
                 r"--translation: unknown translation options \['gian'\]")
    _usage_error(capsys, "zero_shot", ["--model", fetch, "--task", "Juggle"], r"unknown env id 'tbc/FetchJuggle-v0'")
    _usage_error(capsys, "zero_shot", ["--model", fetch, "--recipe", "fetch_to_nobody/push"], r"invalid choice")
    _usage_error(capsys, "zero_shot", ["--model", str(tmp_path / "missing.pt")],
                 r"--model: .*missing\.pt: no such paired-autoencoder file")
    _usage_error(capsys, "zero_shot", ["--model", str(model_files["trunc"])], r"--model: .*trunc\.pt: cannot read")
    # a model of another robot pair: named by its layout, or (without one) by its feature sizes
    _usage_error(capsys, "zero_shot", ["--model", fetch],
                 r"fetch_fetch\.pt: layout mismatch: robot_b is 'Fetch' in the file, expected 'YumiConstrained'")
    _usage_error(capsys, "zero_shot", ["--model", str(model_files["plain"])],
                 r"plain\.pt maps 28 -> 28 features, the envs need 28 -> \d+")
    # an ensemble is checked member by member
    _usage_error(capsys, "zero_shot", ["--model", str(model_files["plain"]), fetch],
                 r"fetch_fetch\.pt: layout mismatch: robot_b is 'Fetch' in the file, expected 'YumiConstrained'")


def test_training_recipes_usage_errors(capsys, model_files, tmp_path):
    out = tmp_path / "run"
    _usage_error(capsys, "train_from_scratch", ["--out", str(out), "--set", "batch_size=512", "buffer_size=100"],
                 r"DDPGConfig\.batch_size \(512\) must not exceed buffer_size")
    _usage_error(capsys, "train_from_scratch", ["--out", str(out), "--set", "gamma=1.0"], r"DDPGConfig\.gamma")
    _usage_error(capsys, "train_from_scratch", ["--out", str(out), "--set", "hidden=wide"], r"--set hidden: value must be JSON")
    _usage_error(capsys, "train_from_scratch", ["--out", str(out), "--seed", "-1"], r"--seed must be >= 0")
    _usage_error(capsys, "train_from_scratch", ["--out", str(out), "--env", "tbc/Nope-v0"], r"unknown env id 'tbc/Nope-v0'")
    model = str(model_files["fetch_fetch"])
    _usage_error(capsys, "train_tbc", ["--model", str(tmp_path / "none.pt"), "--out", str(out)], r"none\.pt does not exist")
    _usage_error(capsys, "train_tbc", ["--model", model, "--out", str(out), "--set", "anneal_fraction=0"],
                 r"anneal_fraction")
    _usage_error(capsys, "train_tbc", ["--model", model, "--out", str(out), "--set", "demo_batchsize=3"],
                 r"unknown DDPGConfig fields \['demo_batchsize'\]")
    _usage_error(capsys, "transfer", ["--out", str(out), "--recipe", "nope/push"], r"invalid choice: 'nope/push'")
    _usage_error(capsys, "transfer", ["--out", str(out), "--recipe", "fetch_to_yumiconstrained/push", "--scale", "2"],
                 r"--scale must be in \(0, 1\]")
    _usage_error(capsys, "transfer", ["--out", str(out)], r"--recipe is required")
    _usage_error(capsys, "transfer", ["--out", str(out), "--recipe", "fetch_to_yumiconstrained/push", "--jobs", "0"],
                 r"--jobs must be >= 1")
    assert not out.exists()
