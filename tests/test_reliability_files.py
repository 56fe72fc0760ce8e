"""Bad files: truncated, corrupted, foreign-pair and foreign-version files fail on load, naming the file;
failed saves never overwrite what is on disk.

File kinds: paired-autoencoder model (``PairedAutoencoder.save``), shared-space training checkpoint,
translated demos (``DemoSet.save``), twin dataset (``generate_twins``) and DDPG/TBC checkpoint
(``train_ddpg``). Cases already proven elsewhere and not repeated here:
``tests/test_paired_autoencoder.py`` (truncated, random bytes, foreign file, missing weights, layout /
robot-pair mismatch, failed save keeps the old file) and ``tests/test_twins.py`` (corrupt metadata,
different config on resume).

"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from tensordict import TensorDict

import tbc.envs  # noqa: F401
from tbc.data import TwinConfig, TwinDataset, generate_twins
from tbc.models import PairedAutoencoder, SharedSpaceConfig, train_shared_space
from tbc.models.safe_io import atomic_save
from tbc.pipeline import DemoSet

PAIR = ("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0")


def _flip(path: Path, offset: int | None = None) -> None:
    """Flip one byte in the middle of ``path`` (or at ``offset``)."""
    data = bytearray(path.read_bytes())
    data[len(data) // 2 if offset is None else offset] ^= 0xFF
    path.write_bytes(bytes(data))


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _partial_torch_save(obj, f, *args, **kwargs):
    """Stands in for a ``torch.save`` that dies half-way (disk full): writes some bytes, then raises."""
    if hasattr(f, "write"):
        f.write(b"PK\x03\x04 half a file")
    else:
        Path(f).write_bytes(b"PK\x03\x04 half a file")
    raise OSError("No space left on device")


# ------------------------------------------------------------------------------ autoencoder model
@pytest.fixture
def ae_file(tmp_path) -> Path:
    torch.manual_seed(0)
    layout = {"robot_a": "Fetch", "features_a": [("observation", 25), ("desired_goal", 3)],
              "robot_b": "YumiConstrained", "features_b": [("observation", 33), ("desired_goal", 3)]}
    m = PairedAutoencoder(28, 36, layout=layout)
    m.fit_scalers(torch.randn(40, 28), torch.randn(40, 36))
    return m.save(tmp_path / "ae.pt")


def test_autoencoder_flipped_weight_byte_fails_checksum(ae_file):
    import zipfile

    with zipfile.ZipFile(ae_file) as z:  # a byte inside the largest tensor record
        info = max(z.infolist(), key=lambda i: i.file_size)
        offset = info.header_offset + len(info.FileHeader()) + info.file_size // 2
    _flip(ae_file, offset)
    with pytest.raises(ValueError, match=r"ae\.pt: checksum mismatch"):
        PairedAutoencoder.load(ae_file)


def test_autoencoder_newer_format_and_other_version(ae_file, tmp_path):
    payload = torch.load(ae_file, weights_only=True)
    newer = tmp_path / "newer.pt"
    torch.save({**payload, "format_version": 2, "tbc_version": "9.0.0"}, newer)
    with pytest.raises(ValueError, match=r"newer\.pt: file format version 2 is not supported .* written by tbc '9\.0\.0'"):
        PairedAutoencoder.load(newer)
    older = tmp_path / "older.pt"  # same format, another library version: loads (the format version governs)
    torch.save({**payload, "tbc_version": "0.0.1"}, older)
    assert PairedAutoencoder.load(older).n_b == 36


# ------------------------------------------------------------------------ shared-space checkpoint
def _ae_data(n: int = 6):
    rng = np.random.default_rng(0)
    eps_a = [rng.normal(size=(12, 4)) for _ in range(n)]
    return eps_a, [e[:, :3] * 2.0 for e in eps_a]


CFG = SharedSpaceConfig(cycles=2, epochs_per_cycle=1, hidden=(8,), latent_dim=2)


@pytest.fixture
def ae_ckpt(tmp_path) -> Path:
    ckpt = tmp_path / "ss.ckpt"
    train_shared_space(*_ae_data(), CFG, layout={"robot_a": "Fetch", "robot_b": "Hand"}, checkpoint_path=ckpt,
                       progress=False)
    return ckpt


def test_shared_space_checkpoint_bad_files(ae_ckpt, tmp_path):
    eps_a, eps_b = _ae_data()
    lay = {"robot_a": "Fetch", "robot_b": "Hand"}

    def resume(path, *, cfg=CFG, layout=lay, data=(eps_a, eps_b)):
        return train_shared_space(*data, cfg, layout=layout, checkpoint_path=path, progress=False)

    cases = {}
    for name in ("trunc", "flip", "junk"):
        cases[name] = tmp_path / f"{name}.ckpt"
        shutil.copy(ae_ckpt, cases[name])
    _truncate(cases["trunc"])
    cases["junk"].write_bytes(np.random.default_rng(1).bytes(3000))
    with pytest.raises(ValueError, match=r"trunc\.ckpt: cannot read the shared-space checkpoint \(truncated or corrupt"):
        resume(cases["trunc"])
    with pytest.raises(ValueError, match=r"junk\.ckpt: cannot read"):
        resume(cases["junk"])
    payload = torch.load(ae_ckpt, weights_only=True)
    payload["body"]["model"]["encoder_a.0.weight"][0, 0] += 1.0  # content changed after the checksum
    torch.save(payload, cases["flip"])
    with pytest.raises(ValueError, match=r"flip\.ckpt: checksum mismatch"):
        resume(cases["flip"])
    with pytest.raises(ValueError, match=r"ss\.ckpt: checkpoint of a different SharedSpaceConfig \(lr: 0\.001 in the file, 0\.5 now\)"):
        resume(ae_ckpt, cfg=SharedSpaceConfig(**{**CFG.__dict__, "lr": 0.5}))
    with pytest.raises(ValueError, match=r"ss\.ckpt: checkpoint of a different layout / robot pair"):
        resume(ae_ckpt, layout={"robot_a": "Fetch", "robot_b": "YumiConstrained"})
    with pytest.raises(ValueError, match=r"ss\.ckpt: checkpoint of different twin episodes"):
        resume(ae_ckpt, data=(eps_a, [e + 1e-9 for e in eps_b]))
    newer = tmp_path / "newer.ckpt"
    torch.save({**torch.load(ae_ckpt, weights_only=True), "format_version": 7}, newer)
    with pytest.raises(ValueError, match=r"newer\.ckpt: checkpoint format version 7 is not supported"):
        resume(newer)
    foreign = tmp_path / "foreign.ckpt"
    torch.save({"state_dict": {}}, foreign)
    with pytest.raises(ValueError, match=r"foreign\.ckpt: not a tbc shared-space checkpoint"):
        resume(foreign)
    assert resume(ae_ckpt).best_cycle in (0, 1)  # the good file still resumes


# ------------------------------------------------------------------------------------ demo files
@pytest.fixture
def demo_file(tmp_path) -> Path:
    g = torch.Generator().manual_seed(0)
    td = TensorDict({"observation": torch.randn(10, 25, generator=g), "action": torch.randn(10, 4, generator=g),
                     "next": {"done": torch.arange(10).eq(9).unsqueeze(-1)}}, [10])
    return DemoSet(td, 1, 3, 150).save(tmp_path / "demos.pt")


def test_demo_file_bad_files(demo_file, tmp_path):
    back = DemoSet.load(demo_file)
    assert (back.episodes, back.attempts, back.student_steps) == (1, 3, 150)
    trunc, junk, bad, newer, foreign = (tmp_path / f"{n}.pt" for n in ("trunc", "junk", "bad", "newer", "foreign"))
    shutil.copy(demo_file, trunc)
    _truncate(trunc)
    junk.write_bytes(np.random.default_rng(2).bytes(2000))
    payload = torch.load(demo_file, weights_only=True)
    payload["transitions"]["action"][3, 1] = 7.0
    torch.save(payload, bad)
    torch.save({**torch.load(demo_file, weights_only=True), "format_version": 3, "tbc_version": "2.0"}, newer)
    torch.save({"weights": torch.zeros(2)}, foreign)
    for path, pattern in ((trunc, r"trunc\.pt: cannot read the demo file \(truncated or corrupt"),
                          (junk, r"junk\.pt: cannot read"), (bad, r"bad\.pt: checksum mismatch"),
                          (newer, r"newer\.pt: demo file format version 3 is not supported .* tbc '2\.0'"),
                          (foreign, r"foreign\.pt: not a tbc demo file")):
        with pytest.raises(ValueError, match=pattern):
            DemoSet.load(path)
    with pytest.raises(FileNotFoundError, match=r"missing\.pt"):
        DemoSet.load(tmp_path / "missing.pt")


# ---------------------------------------------------------------------------------- twin datasets
@pytest.fixture(scope="module")
def twins_dir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("twins") / "d"
    generate_twins(TwinConfig(*PAIR, n_episodes=3, chunk_size=1, seed=4), root, progress=False)
    return root


@pytest.fixture
def twins_copy(twins_dir, tmp_path) -> Path:
    return Path(shutil.copytree(twins_dir, tmp_path / "copy"))


def test_twins_bad_metadata_version_and_robot_pair(twins_copy):
    meta = twins_copy / "meta.json"
    good = meta.read_text()
    meta.write_text(good[: len(good) // 2])
    with pytest.raises(ValueError, match=r"copy/meta\.json: corrupt metadata"):
        TwinDataset.load(twins_copy)
    newer = json.loads(good)
    newer.update(format="tbc-twins-2", tbc_version="9.9")
    meta.write_text(json.dumps(newer))
    with pytest.raises(ValueError, match=r"copy/meta\.json: format 'tbc-twins-2', expected 'tbc-twins-1'"):
        TwinDataset.load(twins_copy)
    meta.write_text(good)
    (twins_copy / "chunks" / "chunk_00001" / "data" / "meta.json").write_text("{")
    with pytest.raises(ValueError, match=r"chunk_00001/data/meta\.json: checksum mismatch"):
        TwinDataset.load(twins_copy)
    shutil.rmtree(twins_copy / "chunks" / "chunk_00001")
    with pytest.raises(ValueError, match=r"copy: 2 episodes on disk, metadata promises 3"):
        TwinDataset.load(twins_copy)


def test_twins_from_another_robot_pair_is_refused(twins_dir):
    with pytest.raises(ValueError, match=r"the dataset's student is Fetch \(obs 25\), the env given is YumiConstrained"):
        TwinDataset.load(twins_dir, student_env=gym.make("tbc/YumiConstrainedPickAndPlace-v0"))
    with pytest.raises(ValueError, match=r"the dataset's teacher is Fetch .* the env given is Hand"):
        TwinDataset.load(twins_dir, teacher_env=gym.make("tbc/HandPickAndPlace-v0"))
    with pytest.raises(ValueError, match="different config"):  # resuming into it with another pair
        generate_twins(TwinConfig("tbc/FetchPickAndPlace-v0", "tbc/YumiConstrainedPickAndPlace-v0", n_episodes=3,
                                  chunk_size=1, seed=4), twins_dir, progress=False)




@pytest.mark.parametrize("damage", [_truncate, _flip], ids=["truncated", "flipped"])
def test_twins_damaged_chunk_file_is_detected(twins_copy, damage):
    damage(twins_copy / "chunks" / "chunk_00001" / "data" / "student" / "observation.memmap")
    with pytest.raises(ValueError, match=r"chunk_00001.*observation"):
        TwinDataset.load(twins_copy)


def test_twins_metadata_missing_field_names_file_and_field(twins_copy):
    meta = json.loads((twins_copy / "meta.json").read_text())
    del meta["config"]
    (twins_copy / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"meta\.json.*config"):
        TwinDataset.load(twins_copy)


# --------------------------------------------------------------------------- DDPG / TBC checkpoints
TINY = {"env_id": "tbc/FetchPush-v0", "total_frames": 100, "episodes_per_cycle": 1, "updates_per_cycle": 2,
        "batch_size": 16, "hidden": [16], "eval_every": 100, "eval_episodes": 1, "checkpoint_every": 0}


@pytest.fixture(scope="module")
def ddpg_run(tmp_path_factory) -> Path:
    from tbc.training import train_ddpg

    out = tmp_path_factory.mktemp("ddpg") / "run"
    train_ddpg(TINY, out, progress=False)
    return out


def _resume(out: Path, cfg: dict | None = None):
    from tbc.training import train_ddpg

    return train_ddpg(cfg or TINY, out, progress=False)


@pytest.fixture
def run_copy(ddpg_run, tmp_path) -> Path:
    return Path(shutil.copytree(ddpg_run, tmp_path / "run"))


@pytest.mark.parametrize("damage", ["truncated", "junk"])
def test_ddpg_checkpoint_unreadable(run_copy, damage):
    ckpt = run_copy / "checkpoint.pt"
    if damage == "truncated":
        _truncate(ckpt)
    else:
        ckpt.write_bytes(np.random.default_rng(3).bytes(5000))
    with pytest.raises(ValueError, match=r"run/checkpoint\.pt: unreadable checkpoint"):
        _resume(run_copy)


def test_ddpg_checkpoint_of_another_robot_is_refused(run_copy):
    other = {**TINY, "env_id": "tbc/YumiConstrainedPush-v0"}
    (run_copy / "config.json").unlink()  # only the checkpoint is left to tell
    with pytest.raises(ValueError, match=r"run/checkpoint\.pt: checkpoint of a different config"):
        _resume(run_copy, other)
    with pytest.raises(ValueError, match=r"holds a run with a different config"):  # with config.json back
        _resume(run_copy, TINY)


def test_ddpg_checkpoint_of_a_newer_library_version_is_refused(run_copy):
    ckpt = run_copy / "checkpoint.pt"
    state = torch.load(ckpt, weights_only=False)
    state.update(tbc_version="9.0.0", format_version=99)
    torch.save(state, ckpt)
    with pytest.raises(ValueError, match=r"checkpoint\.pt.*version"):
        _resume(run_copy)


def test_ddpg_checkpoint_missing_entry_names_file_and_entry(run_copy):
    ckpt = run_copy / "checkpoint.pt"
    state = torch.load(ckpt, weights_only=False)
    del state["buffer"]
    torch.save(state, ckpt)
    with pytest.raises(ValueError, match=r"checkpoint\.pt.*buffer"):
        _resume(run_copy)


def test_ddpg_truncated_config_json_names_the_file(run_copy):
    _truncate(run_copy / "config.json")
    with pytest.raises(ValueError, match=r"config\.json"):
        _resume(run_copy)


# ------------------------------------------------------------------------------------ atomic writes
def _ddpg_atomic_save(obj, path):
    from tbc.training.ddpg import atomic_save  # what train_ddpg writes checkpoint.pt with

    atomic_save(obj, Path(path))


def _twins_atomic_write(obj, path):
    from tbc.data.twins import atomic_write_text  # what generate_twins writes meta.json and config.json with

    atomic_write_text(json.dumps({"x": 1}), Path(path))


SAVERS = {
    "safe_io.atomic_save": lambda obj, path: atomic_save(obj, path),
    "DemoSet.save": lambda obj, path: DemoSet(TensorDict({"a": torch.ones(2)}, [2]), 1, 1, 2).save(path),
    "PairedAutoencoder.save": lambda obj, path: PairedAutoencoder(2, 2).save(path),
    "shared-space checkpoint": lambda obj, path: __import__("tbc.models.shared_space", fromlist=["x"])._save_checkpoint(
        Path(path), {"x": torch.ones(1)}),
    "ddpg.atomic_save (checkpoint.pt)": _ddpg_atomic_save,
}


@pytest.mark.parametrize("name", sorted(SAVERS))
def test_failed_save_never_overwrites_and_leaves_no_temp(name, tmp_path, monkeypatch):
    path = tmp_path / "target.pt"
    path.write_bytes(b"the previous, good file")
    monkeypatch.setattr(torch, "save", _partial_torch_save)
    with pytest.raises(OSError, match="No space left"):
        SAVERS[name]({"x": torch.ones(3)}, path)
    assert path.read_bytes() == b"the previous, good file"
    leftovers = sorted(p.name for p in tmp_path.iterdir() if p.name != "target.pt")
    assert leftovers == []


def test_twins_failed_metadata_write_keeps_previous_file(tmp_path, monkeypatch):
    import tbc.data.twins as twins

    path = tmp_path / "meta.json"
    path.write_text('{"good": true}')
    real_fdopen = os.fdopen

    class DiesHalfway:
        def __init__(self, fd, *args, **kwargs):
            self.f = real_fdopen(fd, *args, **kwargs)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.f.close()

        def write(self, text):
            self.f.write(text[: len(text) // 2])
            raise OSError("No space left on device")

    monkeypatch.setattr(twins.os, "fdopen", DiesHalfway)
    with pytest.raises(OSError):
        _twins_atomic_write(None, path)
    monkeypatch.undo()
    assert json.loads(path.read_text()) == {"good": True}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["meta.json"]  # the temporary file is removed


def test_a_failed_write_on_a_nearly_full_disk_is_reported_as_one(tmp_path, monkeypatch):
    """torch.save on a full disk raises "unexpected pos ..." (seen in CI); the message names the full disk."""
    import errno
    from collections import namedtuple

    import tbc._io as io_mod

    def odd_failure(obj, f, *args, **kwargs):
        f.write(b"PK\x03\x04")
        raise RuntimeError("[enforce fail at inline_container.cc:672] . unexpected pos 100672 vs 100564")

    path = tmp_path / "checkpoint.pt"
    monkeypatch.setattr(torch, "save", odd_failure)
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(io_mod.shutil, "disk_usage", lambda folder: usage(10 * 2**30, 2**30, 9 * 2**30))
    with pytest.raises(RuntimeError, match="unexpected pos"):  # plenty of space: the error as it is
        _ddpg_atomic_save({"x": 1}, path)
    monkeypatch.setattr(io_mod.shutil, "disk_usage", lambda folder: usage(10 * 2**30, 10 * 2**30 - 2**20, 2**20))
    with pytest.raises(OSError, match=r"checkpoint.pt failed with 1 MiB free on its disk \(RuntimeError: "
                                      r"\[enforce fail.*unexpected pos") as info:
        _ddpg_atomic_save({"x": 1}, path)
    assert info.value.errno == errno.ENOSPC and isinstance(info.value.__cause__, RuntimeError)
    assert not path.exists() and list(tmp_path.iterdir()) == []
