"""Tests of tbc.modules.normalizer.RunningNormalizer."""

from __future__ import annotations

import io

import numpy as np
import pytest
import torch

from tbc.modules.normalizer import RunningNormalizer

torch.set_num_threads(1)


def test_streamed_batches_match_numpy():
    rng = np.random.default_rng(0)
    scale = np.array([1.0, 100.0, 1e-3, 5.0])
    chunks = [rng.normal(loc=[3.0, -50.0, 0.01, 1e4], scale=scale, size=(n, 4)) for n in (1, 7, 300, 2, 1000)]
    norm = RunningNormalizer(4, clip=None, eps=1e-12)
    for chunk in chunks:
        norm.update(torch.as_tensor(chunk, dtype=torch.float32))
    data = np.concatenate(chunks).astype(np.float32).astype(np.float64)
    assert float(norm.count) == len(data)
    np.testing.assert_allclose(norm.mean.numpy(), data.mean(0), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(norm.std.numpy(), data.std(0), rtol=1e-9)
    x = torch.as_tensor(data[:5], dtype=torch.float64)
    np.testing.assert_allclose(norm(x).numpy(), (data[:5] - data.mean(0)) / data.std(0), rtol=1e-8, atol=1e-8)


def test_leading_dims_are_samples_and_output_dtype():
    norm = RunningNormalizer(3)
    x = torch.randn(4, 5, 3, generator=torch.Generator().manual_seed(1))
    norm.update(x)
    ref = RunningNormalizer(3)
    ref.update(x.reshape(-1, 3))
    assert torch.equal(norm.mean, ref.mean) and torch.equal(norm.m2, ref.m2)
    out = norm(x)
    assert out.shape == x.shape and out.dtype == torch.float32


def test_identity_before_update_clip_and_eps():
    norm = RunningNormalizer(2, clip=5.0, eps=0.01)
    x = torch.tensor([[1.0, -20.0]])
    assert torch.equal(norm(x), torch.tensor([[1.0, -5.0]]))
    norm.update(torch.tensor([[2.0, 0.0], [2.0, 1.0]]))  # feature 0 is constant
    out = norm(torch.tensor([[2.001, 0.5], [3.0, 100.0]]))
    assert out[0, 0].item() == pytest.approx(0.1, rel=1e-4)  # std floored at eps = 0.01
    assert out[0, 1].item() == pytest.approx(0.0, abs=1e-6)
    assert out[1, 0].item() == 5.0 and out[1, 1].item() == 5.0


def test_not_trained_by_gradient_but_passes_gradient_to_input():
    norm = RunningNormalizer(2)
    norm.update(torch.randn(10, 2))
    assert list(norm.parameters()) == []
    x = torch.randn(3, 2, requires_grad=True)
    norm(x).sum().backward()
    assert x.grad is not None and torch.all(x.grad > 0)


def test_state_dict_round_trip():
    norm = RunningNormalizer(3, clip=4.0)
    norm.update(torch.randn(50, 3) * 3 + 1)
    buf = io.BytesIO()
    torch.save(norm.state_dict(), buf)
    buf.seek(0)
    other = RunningNormalizer(3, clip=4.0)
    other.load_state_dict(torch.load(buf))
    for name in ("count", "mean", "m2"):
        assert torch.equal(getattr(norm, name), getattr(other, name))
        assert getattr(other, name).dtype == torch.float64
    x = torch.randn(8, 3)
    assert torch.equal(norm(x), other(x))
    # updating continues from the loaded moments
    extra = torch.randn(20, 3)
    norm.update(extra)
    other.update(extra)
    assert torch.allclose(norm.mean, other.mean)


def test_update_is_in_place():
    norm = RunningNormalizer(2)
    ptrs = [norm.mean.data_ptr(), norm.m2.data_ptr(), norm.count.data_ptr()]
    norm.update(torch.randn(5, 2))
    assert ptrs == [norm.mean.data_ptr(), norm.m2.data_ptr(), norm.count.data_ptr()]


@pytest.mark.parametrize(
    "kwargs", [{"num_features": 0}, {"num_features": 2.0}, {"num_features": 2, "clip": 0.0}, {"num_features": 2, "eps": 0}]
)
def test_bad_constructor_args(kwargs):
    with pytest.raises(ValueError):
        RunningNormalizer(**kwargs)


def test_bad_update_args():
    norm = RunningNormalizer(2)
    with pytest.raises(ValueError, match=r"\[\.\.\., 2\]"):
        norm.update(torch.zeros(4, 3))
    with pytest.raises(TypeError):
        norm.update(torch.zeros(4, 2, dtype=torch.long))
    with pytest.raises(ValueError, match="non-finite"):
        norm.update(torch.tensor([[float("nan"), 0.0]]))
    norm.update(torch.zeros(0, 2))
    assert float(norm.count) == 0
