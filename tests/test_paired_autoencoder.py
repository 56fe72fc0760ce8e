"""Tests for tbc.models: paired autoencoders, ensembles, persistence, and the cyclic shared-space training."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from tbc.alignment import dtw_batch, linear_path
from tbc.models import (
    PairedAutoencoder,
    PairedAutoencoderEnsemble,
    SharedSpaceConfig,
    Standardizer,
    make_features,
    normalize_layout,
    train_shared_space,
)
from tbc.transforms import CrossDecode

torch.set_num_threads(1)

LAYOUT = {
    "robot_a": "Fetch",
    "features_a": [("observation", 5), ("desired_goal", 3)],
    "robot_b": "YuMi",
    "features_b": [("observation", 7), ("desired_goal", 3)],
}


def _fitted_model(seed: int = 0, **kw) -> PairedAutoencoder:
    torch.manual_seed(seed)
    m = PairedAutoencoder(8, 10, layout=LAYOUT, **kw)
    g = torch.Generator().manual_seed(seed)
    m.fit_scalers(torch.randn(64, 8, generator=g) * 3 + 1, torch.randn(64, 10, generator=g) * 0.5 - 2)
    return m


# ----------------------------------------------------------------------------------------------------
# synthetic twin data: both robots are fixed nonlinear maps of a shared 3-D phase signal, each with its
# own random time warp per episode (log-uniform exponent in [1/2, 2]) and its own episode length.
# ----------------------------------------------------------------------------------------------------
_R = np.random.default_rng(123)
_WA1, _WA2 = _R.normal(size=(3, 16)), _R.normal(size=(16, 8)) / 4
_WB1, _WB2 = _R.normal(size=(3, 10)), _R.normal(size=(3, 10))


def _shared(phi: np.ndarray, g: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(np.pi * phi), np.sin(np.pi * phi) * (1 + 0.5 * g[0]), phi * g[1]], -1)


def _f_a(u: np.ndarray) -> np.ndarray:
    return np.tanh(u @ _WA1) @ _WA2


def _f_b(u: np.ndarray) -> np.ndarray:
    return np.sin(u @ _WB1) + 0.3 * (u @ _WB2) ** 2


def _twin_data(n_eps: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    eps_a, eps_b, ph_a, ph_b, goals = [], [], [], [], []
    for _ in range(n_eps):
        g = rng.uniform(-1, 1, size=2)
        t_a, t_b = rng.integers(35, 50), rng.integers(40, 60)
        w_a, w_b = np.exp(rng.uniform(-np.log(2), np.log(2), size=2))
        p_a, p_b = np.linspace(0, 1, t_a) ** w_a, np.linspace(0, 1, t_b) ** w_b
        eps_a.append(_f_a(_shared(p_a, g)) + 0.01 * rng.normal(size=(t_a, 8)))
        eps_b.append(_f_b(_shared(p_b, g)) + 0.01 * rng.normal(size=(t_b, 10)))
        ph_a.append(p_a)
        ph_b.append(p_b)
        goals.append(g)
    return eps_a, eps_b, ph_a, ph_b, goals


# ----------------------------------------------------------------------------------------------------
# Standardizer
# ----------------------------------------------------------------------------------------------------


def test_standardizer_fit_inverse_floor_and_buffers():
    x = torch.tensor([[1.0, 3.0, 7.0], [3.0, 3.0, 9.0], [5.0, 3.0, 8.0]])
    s = Standardizer(3, std_floor=0.1).fit(x)
    assert s.is_fitted
    torch.testing.assert_close(s.mean, x.mean(0))
    torch.testing.assert_close(
        s.std, torch.tensor([x[:, 0].std(unbiased=False), 0.1, x[:, 2].std(unbiased=False)])
    )
    torch.testing.assert_close(s.inverse(s(x)), x)
    assert (s(x)[:, 1] == 0).all()  # constant feature -> 0, not NaN
    assert {"mean", "std", "fitted"} <= set(s.state_dict())
    with pytest.raises(ValueError, match="3 features"):
        s.fit(torch.zeros(4, 2))
    with pytest.raises(ValueError, match="finite"):
        s.fit(torch.tensor([[float("nan"), 0.0, 0.0]]))
    with pytest.raises(ValueError, match="std_floor"):
        Standardizer(2, std_floor=0.0)


# ----------------------------------------------------------------------------------------------------
# architecture and loss
# ----------------------------------------------------------------------------------------------------


def test_default_architecture_and_linear_output():
    m = PairedAutoencoder(28, 36)
    widths = [(lyr.in_features, lyr.out_features) for lyr in m.encoder_a if isinstance(lyr, torch.nn.Linear)]
    assert widths == [(28, 60), (60, 60), (60, 15)]
    widths = [(lyr.in_features, lyr.out_features) for lyr in m.decoder_b if isinstance(lyr, torch.nn.Linear)]
    assert widths == [(15, 60), (60, 60), (60, 36)]
    for net in (m.encoder_a, m.encoder_b, m.decoder_a, m.decoder_b):
        assert isinstance(list(net)[-1], torch.nn.Linear)  # no squashing of code or output
        assert not any(isinstance(x, torch.nn.Tanh) for x in net.modules())
    deep = PairedAutoencoder(4, 4, hidden=(32, 16, 8), latent_dim=3, activation="tanh")
    assert sum(isinstance(x, torch.nn.Linear) for x in deep.decoder_a) == 4
    with pytest.raises(ValueError, match="activation"):
        PairedAutoencoder(4, 4, activation="gelu6")
    with pytest.raises(ValueError, match="hidden"):
        PairedAutoencoder(4, 4, hidden=(0,))


def test_loss_terms_match_definition_and_raw_maps_use_standardisation():
    m = _fitted_model()
    g = torch.Generator().manual_seed(1)
    x_a, x_b = torch.randn(16, 8, generator=g), torch.randn(16, 10, generator=g)
    terms = m.loss(x_a, x_b, lambda_sim=2.0)
    s_a, s_b = (x_a - m.scaler_a.mean) / m.scaler_a.std, (x_b - m.scaler_b.mean) / m.scaler_b.std
    z_a, z_b = m.encoder_a(s_a), m.encoder_b(s_b)
    rec_a = ((m.decoder_a(z_a) - s_a) ** 2).sum(1).mean()
    rec_b = ((m.decoder_b(z_b) - s_b) ** 2).sum(1).mean()
    sim = ((z_a - z_b) ** 2).sum(1).mean()
    torch.testing.assert_close(terms.recon_a, rec_a)
    torch.testing.assert_close(terms.recon_b, rec_b)
    torch.testing.assert_close(terms.sim, sim)
    torch.testing.assert_close(terms.total, rec_a / 8 + rec_b / 10 + 2.0 * sim)
    cross = (((m.decoder_b(z_a) - s_b) ** 2).sum(1).mean() / 10 + ((m.decoder_a(z_b) - s_a) ** 2).sum(1).mean() / 8) / 2
    assert terms.cross is None  # not computed without its weight
    with_cross = m.loss(x_a, x_b, lambda_sim=2.0, lambda_cross=3.0)
    torch.testing.assert_close(with_cross.cross, cross)
    torch.testing.assert_close(with_cross.total, rec_a / 8 + rec_b / 10 + 2.0 * sim + 3.0 * cross)
    torch.testing.assert_close(m.encode_a(x_a), z_a)
    torch.testing.assert_close(m.cross_a_to_b(x_a), m.decoder_b(z_a) * m.scaler_b.std + m.scaler_b.mean)
    torch.testing.assert_close(m.cross_b_to_a(x_b), m.decode_a(m.encode_b(x_b)))
    assert m.encode_a(x_a.double().numpy()).dtype == torch.float32  # numpy / float64 accepted
    with pytest.raises(ValueError, match="8 features"):
        m.encode_a(torch.zeros(3, 9))
    with pytest.raises(ValueError, match="same number of pairs"):
        m.loss(x_a, x_b[:5])


def test_layout_validation():
    assert normalize_layout(LAYOUT, 8, 10)["features_b"] == [["observation", 7], ["desired_goal", 3]]
    with pytest.raises(ValueError, match="sum to 9"):
        PairedAutoencoder(8, 10, layout={**LAYOUT, "features_b": [("observation", 6), ("desired_goal", 3)]})
    with pytest.raises(ValueError, match="unknown keys"):
        normalize_layout({"robot_c": "Hand"})
    with pytest.raises(TypeError, match="robot_a"):
        normalize_layout({"robot_a": 3})


# ----------------------------------------------------------------------------------------------------
# save / load
# ----------------------------------------------------------------------------------------------------


def test_save_load_round_trip_identical_outputs(tmp_path):
    m = _fitted_model(hidden=(12, 9), latent_dim=4, activation="elu")
    path = m.save(tmp_path / "sub" / "ae.pt")
    assert sorted(os.listdir(path.parent)) == ["ae.pt"]  # no temp file left behind
    m2 = PairedAutoencoder.load(path, expected_layout=LAYOUT)
    assert m2.config == m.config and m2.layout == normalize_layout(LAYOUT)
    x_a, x_b = torch.randn(20, 8), torch.randn(20, 10)
    for fn in ("encode_a", "cross_a_to_b"):
        assert torch.equal(getattr(m2, fn)(x_a), getattr(m, fn)(x_a))
    for fn in ("encode_b", "cross_b_to_a"):
        assert torch.equal(getattr(m2, fn)(x_b), getattr(m, fn)(x_b))
    assert torch.equal(m2.scaler_b.std, m.scaler_b.std) and m2.scaler_a.is_fitted
    payload = torch.load(path, weights_only=True)
    assert payload["tbc_version"] and payload["format_version"] == 1
    # overwrite in place works (os.replace onto an existing file)
    _fitted_model(seed=5).save(path)
    assert not torch.equal(PairedAutoencoder.load(path).encode_a(x_a), m.encode_a(x_a))


def test_load_layout_mismatch_errors_name_file_and_field(tmp_path):
    path = _fitted_model().save(tmp_path / "ae.pt")
    with pytest.raises(
        ValueError, match=r"ae\.pt: layout mismatch: robot_b is 'YuMi' in the file, expected 'Hand'"
    ):
        PairedAutoencoder.load(path, expected_layout={"robot_a": "Fetch", "robot_b": "Hand"})
    with pytest.raises(ValueError, match=r"ae\.pt: layout mismatch: robot pair is swapped"):
        PairedAutoencoder.load(path, expected_layout={"robot_a": "YuMi", "robot_b": "Fetch"})
    bad = {**LAYOUT, "features_a": [("observation", 4), ("desired_goal", 4)]}
    with pytest.raises(ValueError, match=r"ae\.pt: layout mismatch: features_a differs \(entry 0"):
        PairedAutoencoder.load(path, expected_layout=bad)
    no_layout = PairedAutoencoder(8, 10).save(tmp_path / "plain.pt")
    with pytest.raises(ValueError, match=r"plain\.pt: layout mismatch: robot_a is not recorded"):
        PairedAutoencoder.load(no_layout, expected_layout={"robot_a": "Fetch"})


def test_load_corrupt_truncated_foreign_missing_files(tmp_path):
    path = _fitted_model().save(tmp_path / "ae.pt")
    data = path.read_bytes()
    trunc = tmp_path / "trunc.pt"
    trunc.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"trunc\.pt: cannot read .*truncated or corrupt"):
        PairedAutoencoder.load(trunc)
    junk = tmp_path / "junk.pt"
    junk.write_bytes(np.random.default_rng(0).bytes(2000))
    with pytest.raises(ValueError, match=r"junk\.pt: cannot read"):
        PairedAutoencoder.load(junk)
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    with pytest.raises(ValueError, match=r"foreign\.pt: not a tbc paired-autoencoder file"):
        PairedAutoencoder.load(foreign)
    payload = torch.load(path, weights_only=True)
    payload["state_dict"].pop("encoder_a.0.weight")
    broken = tmp_path / "broken.pt"
    torch.save(payload, broken)
    with pytest.raises(ValueError, match=r"broken\.pt: inconsistent"):
        PairedAutoencoder.load(broken)
    with pytest.raises(FileNotFoundError, match=r"missing\.pt"):
        PairedAutoencoder.load(tmp_path / "missing.pt")


def test_failed_save_keeps_previous_file(tmp_path, monkeypatch):
    path = _fitted_model().save(tmp_path / "ae.pt")
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(torch, "save", boom)
    with pytest.raises(OSError, match="disk full"):
        _fitted_model(seed=3).save(path)
    assert path.read_bytes() == before and sorted(os.listdir(tmp_path)) == ["ae.pt"]


# ----------------------------------------------------------------------------------------------------
# training loop
# ----------------------------------------------------------------------------------------------------


def test_training_recovers_cross_map_and_dtw_recovers_warp(tmp_path):
    eps_a, eps_b, ph_a, ph_b, goals = _twin_data(100, seed=0)
    cfg = SharedSpaceConfig(cycles=2, epochs_per_cycle=15, lr=3e-3, seed=0)
    hist_path = tmp_path / "history.json"
    res = train_shared_space(eps_a, eps_b, cfg, history_path=hist_path, progress=False)
    m, val = res.model, res.val_episodes
    assert len(val) == 20 and len(res.train_episodes) == 80 and not set(val) & set(res.train_episodes)

    # cross decoding against the ground truth (b's features at a's phase), in b's standardised units
    def cross_err(model: PairedAutoencoder) -> float:
        errs = []
        with torch.no_grad():
            for e in val:
                target = _f_b(_shared(ph_a[e], goals[e]))
                pred = model.cross_a_to_b(eps_a[e]).double().numpy()
                errs.append((((pred - target) / model.scaler_b.std.double().numpy()) ** 2).mean())
        return float(np.mean(errs))

    untrained = PairedAutoencoder(8, 10)
    untrained.load_state_dict(
        {**untrained.state_dict(), **{k: v for k, v in m.state_dict().items() if "scaler" in k}}
    )
    err_trained, err_untrained = cross_err(m), cross_err(untrained)
    print(f"cross a->b error: trained {err_trained:.4f}, untrained {err_untrained:.4f}")
    assert err_trained < 0.15 and err_trained < 0.15 * err_untrained

    # realignment in the learned latent recovers the per-episode warp much better than linear alignment
    def phase_err(paths) -> float:
        return float(
            np.mean(
                [np.abs(ph_a[e][p[:, 0]] - ph_b[e][p[:, 1]]).mean() for e, p in zip(val, paths, strict=True)]
            )
        )

    with torch.no_grad():
        za = [m.encode_a(eps_a[e]).double().numpy() for e in val]
        zb = [m.encode_b(eps_b[e]).double().numpy() for e in val]
    err_lin = phase_err([linear_path(len(eps_a[e]), len(eps_b[e])) for e in val])
    err_dtw = phase_err(dtw_batch(za, zb))
    print(f"phase error of the alignment: linear {err_lin:.4f}, DTW in latent {err_dtw:.4f}")
    assert err_dtw < 0.4 * err_lin

    # training on the realigned pairs (cycle 1) beats the linear-alignment cycle on validation
    h = res.history
    assert h[1]["val_cross"] < h[0]["val_cross"] and res.best_cycle == 1
    assert h[0]["train_loss_curve"][-1] < 0.5 * h[0]["train_loss_curve"][0]
    saved = json.loads(hist_path.read_text())
    assert saved["best_cycle"] == 1 and len(saved["cycles"]) == 2 and saved["val_episodes"] == val.tolist()
    assert saved["cycles"][0]["realign_pairs"] == sum(len(p) for p in res.train_paths)


def _tiny_data(n_eps: int = 6):
    rng = np.random.default_rng(7)
    eps_a = [rng.normal(size=(rng.integers(8, 12), 3)) + 10 * e for e in range(n_eps)]  # episode offsets
    eps_b = [rng.normal(size=(rng.integers(8, 12), 4)) - 5 * e for e in range(n_eps)]
    return eps_a, eps_b


_TIMING = ("train_seconds", "train_pairs_per_second", "realign_seconds", "cycle_seconds")


def test_standardiser_fitted_on_train_split_only_and_determinism():
    eps_a, eps_b = _tiny_data()
    cfg = SharedSpaceConfig(cycles=2, epochs_per_cycle=2, hidden=(8,), latent_dim=2, seed=3)
    r1 = train_shared_space(eps_a, eps_b, cfg, progress=False)
    tr = r1.train_episodes
    train_a = np.concatenate([eps_a[i] for i in tr])
    all_a = np.concatenate(eps_a)
    torch.testing.assert_close(r1.model.scaler_a.mean, torch.tensor(train_a.mean(0), dtype=torch.float32))
    torch.testing.assert_close(r1.model.scaler_a.std, torch.tensor(train_a.std(0), dtype=torch.float32))
    assert not np.allclose(train_a.mean(0), all_a.mean(0), atol=0.5)  # the split matters here
    r2 = train_shared_space(eps_a, eps_b, cfg, progress=False)
    strip = [{k: v for k, v in h.items() if k not in _TIMING} for h in r1.history]
    assert strip == [{k: v for k, v in h.items() if k not in _TIMING} for h in r2.history]
    for k, v in r1.model.state_dict().items():
        assert torch.equal(v, r2.model.state_dict()[k])
    r3 = train_shared_space(eps_a, eps_b, SharedSpaceConfig(**{**cfg.__dict__, "seed": 4}), progress=False)
    assert r3.history[0]["train_loss"] != r1.history[0]["train_loss"]


def test_select_fn_picks_cycle_and_restores_its_weights():
    eps_a, eps_b = _tiny_data()
    scores, seen = [0.1, 0.9, 0.5], []

    def select(model: PairedAutoencoder) -> float:
        seen.append({k: v.clone() for k, v in model.state_dict().items()})
        return scores[len(seen) - 1]

    cfg = SharedSpaceConfig(cycles=3, epochs_per_cycle=1, hidden=(8,), latent_dim=2)
    res = train_shared_space(eps_a, eps_b, cfg, select_fn=select, progress=False)
    assert res.best_cycle == 1 and res.best_score == 0.9
    assert [h["score"] for h in res.history] == scores
    for k, v in res.model.state_dict().items():
        assert torch.equal(v, seen[1][k])
    with pytest.raises(ValueError, match="finite number"):
        train_shared_space(eps_a, eps_b, cfg, select_fn=lambda m: float("nan"), progress=False)
    with pytest.raises(TypeError, match="callable"):
        train_shared_space(eps_a, eps_b, cfg, select_fn=3, progress=False)


def test_reinit_each_cycle_switch():
    eps_a, eps_b = _tiny_data()
    base = {"cycles": 2, "epochs_per_cycle": 5, "hidden": (8,), "latent_dim": 2, "lr": 3e-3}
    fresh = train_shared_space(
        eps_a, eps_b, SharedSpaceConfig(**base, reinit_each_cycle=True), progress=False
    )
    cont = train_shared_space(
        eps_a, eps_b, SharedSpaceConfig(**base, reinit_each_cycle=False), progress=False
    )
    assert cont.history[0]["train_loss"] == fresh.history[0]["train_loss"]  # cycle 0 is the same
    # continuing starts cycle 1 from trained weights: its first epoch is far below a fresh start's
    assert cont.history[1]["train_loss_curve"][0] < 0.7 * fresh.history[1]["train_loss_curve"][0]


def test_realign_off_makes_cycles_restarts_on_the_linear_alignment():
    eps_a, eps_b = _tiny_data()
    base = {"cycles": 3, "epochs_per_cycle": 2, "hidden": (8,), "latent_dim": 2, "lr": 3e-3}
    restarts = train_shared_space(eps_a, eps_b, SharedSpaceConfig(**base, realign=False), progress=False)
    one = train_shared_space(eps_a, eps_b, SharedSpaceConfig(**{**base, "cycles": 1}), progress=False)
    realigned = train_shared_space(eps_a, eps_b, SharedSpaceConfig(**base), progress=False)
    assert all("realign_seconds" not in h for h in restarts.history)
    assert all("realign_seconds" in h for h in realigned.history[:-1])
    # the same linear pairs every cycle (DTW changes the pair count), a fresh initialisation each time
    assert len({h["n_train_pairs"] for h in restarts.history}) == 1
    assert restarts.history[0]["n_train_pairs"] == one.history[0]["n_train_pairs"]
    assert restarts.history[0]["train_loss"] == one.history[0]["train_loss"]  # cycle 0 = a 1-cycle run
    assert len({h["train_loss"] for h in restarts.history}) == 3
    with pytest.raises(ValueError, match=r"SharedSpaceConfig\.realign must be a bool"):
        SharedSpaceConfig(realign="no")


def test_input_checks_and_make_features():
    eps_a, eps_b = _tiny_data(3)
    with pytest.raises(ValueError, match="same number of episodes"):
        train_shared_space(eps_a, eps_b[:2], progress=False)
    with pytest.raises(ValueError, match="at least 2"):
        train_shared_space(eps_a[:1], eps_b[:1], progress=False)
    with pytest.raises(ValueError, match="same number of features"):
        train_shared_space([eps_a[0], eps_a[1][:, :2]], eps_b[:2], progress=False)
    with pytest.raises(ValueError, match=r"episodes_b\[0\] contains NaN"):
        train_shared_space(eps_a[:2], [np.full((3, 4), np.nan), eps_b[1]], progress=False)
    with pytest.raises(ValueError, match="val_fraction"):
        SharedSpaceConfig(val_fraction=1.0)
    with pytest.raises(ValueError, match="cycles"):
        SharedSpaceConfig(cycles=0)
    assert make_features(np.zeros((4, 5)), np.ones((4, 3))).shape == (4, 8)
    with pytest.raises(ValueError, match="leading"):
        make_features(np.zeros((4, 5)), np.ones((3, 3)))


# ---------------------------------------------------------------------------------------------------- ensembles
def _member(seed: int, layout=LAYOUT, n_b: int = 10) -> PairedAutoencoder:
    if (layout, n_b) == (LAYOUT, 10):
        return _fitted_model(seed, latent_dim=4)
    m = PairedAutoencoder(8, n_b, layout=layout, latent_dim=4)
    m.fit_scalers(torch.randn(64, 8), torch.randn(64, n_b))
    return m


def test_ensemble_translations_are_the_members_mean_both_ways():
    members = [_member(s) for s in range(3)]
    ens = PairedAutoencoderEnsemble(members)
    x_a, x_b = torch.randn(6, 8), torch.randn(6, 10)
    want_b = sum(m.cross_a_to_b(x_a) for m in members) / 3
    want_a = sum(m.cross_b_to_a(x_b) for m in members) / 3
    torch.testing.assert_close(ens.cross_a_to_b(x_a), want_b)
    torch.testing.assert_close(ens.cross_b_to_a(x_b), want_a)
    # a one-member ensemble is that member; members really differ (else the mean would prove nothing)
    torch.testing.assert_close(PairedAutoencoderEnsemble(members[:1]).cross_a_to_b(x_a), members[0].cross_a_to_b(x_a))
    assert not torch.allclose(members[0].cross_a_to_b(x_a), members[1].cross_a_to_b(x_a))
    assert len(ens) == 3 and (ens.n_a, ens.n_b) == (8, 10) and ens.layout == members[0].layout


def test_ensemble_members_are_checked():
    with pytest.raises(ValueError, match="at least one member"):
        PairedAutoencoderEnsemble([])
    with pytest.raises(TypeError, match=r"members\[1\] must be a PairedAutoencoder, got Linear"):
        PairedAutoencoderEnsemble([_member(0), torch.nn.Linear(2, 2)])
    with pytest.raises(ValueError, match=r"members\[1\] translates 8 -> 9 features"):
        PairedAutoencoderEnsemble([_member(0), _member(1, layout=None, n_b=9)])
    other = {**LAYOUT, "robot_b": "Hand"}
    with pytest.raises(ValueError, match=r"members\[1\] has another observation layout"):
        PairedAutoencoderEnsemble([_member(0), _member(1, layout=other)])


def test_ensemble_load_from_saved_members(tmp_path):
    members = [_member(s) for s in range(2)]
    paths = [m.save(tmp_path / f"m{i}.pt") for i, m in enumerate(members)]
    ens = PairedAutoencoderEnsemble.load(paths)
    x = torch.randn(4, 8)
    torch.testing.assert_close(ens.cross_a_to_b(x), PairedAutoencoderEnsemble(members).cross_a_to_b(x))
    with pytest.raises(TypeError, match="single path"):
        PairedAutoencoderEnsemble.load(paths[0])


def test_cross_decode_accepts_an_ensemble():
    members = [_member(s) for s in range(2)]
    ens = PairedAutoencoderEnsemble(members)
    t = CrossDecode(ens, parts={"target_grasp_centre": (0, 3)})
    td = TensorDict({"observation": torch.randn(4, 5), "desired_goal": torch.randn(4, 3)}, [4])
    out = t(td)
    feats = torch.cat([td["observation"], td["desired_goal"]], -1)
    torch.testing.assert_close(out["student_target"], ens.cross_a_to_b(feats))
    torch.testing.assert_close(out["target_grasp_centre"], ens.cross_a_to_b(feats)[:, :3])


def test_cross_term_takes_part_in_the_gradient_only_when_weighted():
    m = _fitted_model()
    g = torch.Generator().manual_seed(2)
    x_a, x_b = torch.randn(16, 8, generator=g), torch.randn(16, 10, generator=g)
    grads = {}
    for lam in (0.0, 1.0):
        m.zero_grad()
        m.loss(x_a, x_b, lambda_cross=lam).total.backward()
        grads[lam] = torch.cat([p.grad.flatten() for p in m.decoder_b.parameters()])
    assert not torch.allclose(grads[0.0], grads[1.0])
    m.zero_grad()
    terms = m.loss(x_a, x_b)
    (terms.recon_a / 8 + terms.recon_b / 10 + 2.0 * terms.sim).backward()  # the thesis' loss, by hand
    torch.testing.assert_close(torch.cat([p.grad.flatten() for p in m.decoder_b.parameters()]), grads[0.0])


def test_cross_loss_lowers_the_validation_translation_error():
    eps_a, eps_b, *_ = _twin_data(60, seed=1)
    base = {"cycles": 1, "epochs_per_cycle": 10, "lr": 3e-3, "seed": 0}
    plain = train_shared_space(eps_a, eps_b, SharedSpaceConfig(**base), progress=False).history[0]
    crossed = train_shared_space(eps_a, eps_b, SharedSpaceConfig(**base, lambda_cross=1.0), progress=False).history[0]
    print(f"val cross (linear pairs): thesis loss {plain['val_cross_linear']:.4f}, "
          f"with cross term {crossed['val_cross_linear']:.4f}")
    assert crossed["val_cross_linear"] < plain["val_cross_linear"]
    assert "train_cross" in crossed and "train_cross" not in plain  # logged only where it is trained


def test_feature_weights_scale_each_features_error_in_its_robots_terms():
    m = _fitted_model()
    g = torch.Generator().manual_seed(3)
    s_a, s_b = torch.randn(16, 8, generator=g), torch.randn(16, 10, generator=g)
    plain = m.loss_standardized(s_a, s_b, lambda_cross=1.0)
    ones = m.loss_standardized(s_a, s_b, lambda_cross=1.0, weights_a=torch.ones(8), weights_b=torch.ones(10))
    for a, b in zip(plain, ones, strict=True):
        torch.testing.assert_close(a, b)
    w_b = torch.ones(10)
    w_b[4:7] = 5.0
    weighted = m.loss_standardized(s_a, s_b, lambda_cross=1.0, weights_b=w_b)
    with torch.no_grad():
        err = (m.decoder_b(m.encoder_b(s_b)) - s_b).pow(2)
        expected = (err.sum(-1) + 4.0 * err[:, 4:7].sum(-1)).mean()
    torch.testing.assert_close(weighted.recon_b, expected)
    torch.testing.assert_close(weighted.recon_a, plain.recon_a)  # robot a's terms are untouched
    assert weighted.cross > plain.cross


def test_offset_weight_needs_the_slices_and_checks_them():
    eps_a, eps_b, *_ = _twin_data(6, seed=2)
    n_a, n_b = eps_a[0].shape[1], eps_b[0].shape[1]
    cfg = SharedSpaceConfig(cycles=1, epochs_per_cycle=1, offset_weight=5.0)
    with pytest.raises(ValueError, match="offset_weight=5.0 needs offset_slices"):
        train_shared_space(eps_a, eps_b, cfg, progress=False)
    with pytest.raises(ValueError, match=rf"robot b must satisfy 0 <= start < stop <= {n_b}"):
        train_shared_space(eps_a, eps_b, cfg, progress=False, offset_slices=((0, 1), (0, n_b + 1)))
    base = SharedSpaceConfig(cycles=1, epochs_per_cycle=2, seed=0)
    plain = train_shared_space(eps_a, eps_b, base, progress=False)
    same = train_shared_space(eps_a, eps_b, base, progress=False, offset_slices=((0, 1), (0, 1)))  # weight 1: ignored
    torch.testing.assert_close(plain.model.state_dict(), same.model.state_dict())
    weighted = train_shared_space(eps_a, eps_b, SharedSpaceConfig(cycles=1, epochs_per_cycle=2, seed=0, offset_weight=5.0),
                                  progress=False, offset_slices=((0, min(2, n_a)), (0, min(2, n_b))))
    assert weighted.history[0]["train_loss"] > plain.history[0]["train_loss"]  # the weighted terms count more
