"""Tests for tbc.models.PairedAutoencoderEnsemble: mean translation, member checks, use in CrossDecode."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from tbc.models import PairedAutoencoder, PairedAutoencoderEnsemble
from tbc.transforms import CrossDecode

torch.set_num_threads(1)

LAYOUT = {
    "robot_a": "Fetch",
    "features_a": [("observation", 5), ("desired_goal", 3)],
    "robot_b": "YuMi",
    "features_b": [("observation", 7), ("desired_goal", 3)],
}


def _member(seed: int, layout=LAYOUT, n_b: int = 10) -> PairedAutoencoder:
    torch.manual_seed(seed)
    m = PairedAutoencoder(8, n_b, layout=layout, latent_dim=4)
    g = torch.Generator().manual_seed(seed)
    m.fit_scalers(torch.randn(64, 8, generator=g) * 3 + 1, torch.randn(64, n_b, generator=g) - 2)
    return m


def test_translations_are_the_members_mean_both_ways():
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


def test_members_are_checked():
    with pytest.raises(ValueError, match="at least one member"):
        PairedAutoencoderEnsemble([])
    with pytest.raises(TypeError, match=r"members\[1\] must be a PairedAutoencoder, got Linear"):
        PairedAutoencoderEnsemble([_member(0), torch.nn.Linear(2, 2)])
    with pytest.raises(ValueError, match=r"members\[1\] translates 8 -> 9 features"):
        PairedAutoencoderEnsemble([_member(0), _member(1, layout=None, n_b=9)])
    other = {**LAYOUT, "robot_b": "Hand"}
    with pytest.raises(ValueError, match=r"members\[1\] has another observation layout"):
        PairedAutoencoderEnsemble([_member(0), _member(1, layout=other)])


def test_load_from_saved_members(tmp_path):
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
