"""Tests for tbc.alignment.dtw: optimality against brute force and a numpy DP, band, batching."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tbc.alignment import aligned_pairs, dtw_batch, dtw_path, linear_path

# ----------------------------------------------------------------------------------------------------
# references
# ----------------------------------------------------------------------------------------------------


def _np_dtw(cost: np.ndarray, allowed: np.ndarray | None = None) -> float:
    """Plain full-matrix DP in numpy (reference)."""
    n, m = cost.shape
    c = cost if allowed is None else np.where(allowed, cost, np.inf)
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            acc[i, j] = c[i - 1, j - 1] + min(acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1])
    return float(acc[n, m])


def _all_paths(n: int, m: int):
    """Every warping path from (0, 0) to (n-1, m-1) (Delannoy many)."""

    def rec(i, j):
        if (i, j) == (n - 1, m - 1):
            yield [(i, j)]
            return
        for di, dj in ((1, 1), (1, 0), (0, 1)):
            a, b = i + di, j + dj
            if a < n and b < m:
                for rest in rec(a, b):
                    yield [(i, j), *rest]

    yield from rec(0, 0)


def _check_path(path: np.ndarray, n: int, m: int) -> None:
    assert path.dtype == np.int64 and path.ndim == 2 and path.shape[1] == 2
    assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (n - 1, m - 1)
    steps = np.diff(path, axis=0)
    assert set(map(tuple, steps)) <= {(1, 1), (1, 0), (0, 1)}


def _sq_cost(za: np.ndarray, zb: np.ndarray) -> np.ndarray:
    return ((za[:, None, :] - zb[None, :, :]) ** 2).mean(-1)


# ----------------------------------------------------------------------------------------------------
# optimality
# ----------------------------------------------------------------------------------------------------


def test_dtw_path_matches_brute_force_on_tiny_cases():
    rng = np.random.default_rng(0)
    for n, m in itertools.product(range(1, 5), repeat=2):
        for _ in range(3):
            cost = rng.random((n, m))
            total, path = dtw_path(cost)
            _check_path(path, n, m)
            best = min(sum(cost[i, j] for i, j in p) for p in _all_paths(n, m))
            assert total == pytest.approx(best, abs=1e-12)
            assert cost[path[:, 0], path[:, 1]].sum() == pytest.approx(total, abs=1e-12)


def test_dtw_path_matches_numpy_dp_and_is_transpose_symmetric():
    rng = np.random.default_rng(1)
    for _ in range(40):
        n, m = rng.integers(1, 25, size=2)
        cost = rng.random((n, m)) * rng.choice([1e-3, 1.0, 1e3])
        total, path = dtw_path(cost)
        _check_path(path, n, m)
        assert total == pytest.approx(_np_dtw(cost), rel=1e-12)
        total_t, path_t = dtw_path(cost.T)
        assert total_t == pytest.approx(total, rel=1e-12)
        np.testing.assert_array_equal(path_t, path[:, ::-1])  # continuous costs: no ties


def test_dtw_path_known_answer_and_ties_prefer_diagonal():
    total, path = dtw_path(np.zeros((3, 3)))
    assert total == 0.0 and path.tolist() == [[0, 0], [1, 1], [2, 2]]
    # a cheap off-diagonal corridor is followed
    cost = np.ones((4, 4))
    cost[:, 0] = 0.0
    cost[3, :] = 0.0
    total, path = dtw_path(cost)
    # (2, 0) -> (3, 1) is a zero-cost diagonal step, preferred over (3, 0) on the tie
    assert total == 0.0 and path.tolist() == [[0, 0], [1, 0], [2, 0], [3, 1], [3, 2], [3, 3]]


def test_dtw_path_input_errors():
    with pytest.raises(ValueError, match="non-empty 2-D"):
        dtw_path(np.zeros(3))
    with pytest.raises(ValueError, match="non-empty 2-D"):
        dtw_path(np.zeros((0, 3)))
    with pytest.raises(ValueError, match="NaN"):
        dtw_path(np.array([[0.0, np.nan]]))
    with pytest.raises(ValueError, match="band"):
        dtw_path(np.zeros((2, 2)), band=-1)
    with pytest.raises(ValueError, match="finite"):
        dtw_path(np.array([[0.0, np.inf], [np.inf, np.inf]]))


# ----------------------------------------------------------------------------------------------------
# band
# ----------------------------------------------------------------------------------------------------


def test_band_equal_lengths_is_exact_sakoe_chiba():
    rng = np.random.default_rng(2)
    n = 7
    idx = np.arange(n)
    for w in range(0, 4):
        allowed = np.abs(idx[:, None] - idx[None, :]) <= w
        for _ in range(5):
            cost = rng.random((n, n))
            total, path = dtw_path(cost, band=w)
            _check_path(path, n, n)
            assert np.all(np.abs(path[:, 0] - path[:, 1]) <= w)
            assert total == pytest.approx(_np_dtw(cost, allowed), rel=1e-12)
            assert total >= dtw_path(cost)[0] - 1e-12
    _, path = dtw_path(rng.random((n, n)), band=0)
    assert path.tolist() == [[i, i] for i in range(n)]


def test_wide_band_equals_unconstrained_and_narrow_band_always_has_a_path():
    rng = np.random.default_rng(3)
    for _ in range(30):
        n, m = rng.integers(1, 30, size=2)
        cost = rng.random((n, m))
        total, path = dtw_path(cost)
        total_w, path_w = dtw_path(cost, band=int(max(n, m)))
        assert total_w == total
        np.testing.assert_array_equal(path_w, path)
        for w in (0, 1, 2):  # unequal lengths with a tiny band: widened minimally, still valid
            total_b, path_b = dtw_path(cost, band=w)
            _check_path(path_b, n, m)
            assert total_b >= total - 1e-12
            if n > 1 and m > 1:  # stays near the scaled diagonal
                s = (m - 1) / (n - 1)
                dev = np.abs(path_b[:, 1] - path_b[:, 0] * s)
                assert dev.max() <= w * min(s, 1.0) + max(s, 1.0)


def test_band_reduces_distance_to_diagonal():
    rng = np.random.default_rng(4)
    za = rng.normal(size=(40, 3))
    zb = rng.normal(size=(55, 3))
    s = 54 / 39
    devs = []
    for w in (None, 10, 3):
        (p,) = dtw_batch([za], [zb], band=w)
        devs.append(np.abs(p[:, 1] - p[:, 0] * s).max())
    assert devs[0] >= devs[1] >= devs[2] and devs[2] <= 3 + 1


# ----------------------------------------------------------------------------------------------------
# batch
# ----------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("band", [None, 2])
def test_batch_equals_single_on_ragged_episodes(band):
    rng = np.random.default_rng(5)
    za = [rng.normal(size=(rng.integers(1, 30), 4)) for _ in range(25)]
    zb = [rng.normal(size=(rng.integers(1, 30), 4)).astype(np.float32) for _ in range(25)]
    paths, costs = dtw_batch(za, zb, band=band, return_costs=True)
    paths_par = dtw_batch(za, zb, band=band, parallel=True)
    assert len(paths) == 25
    for a, b, p, pp, c in zip(za, zb, paths, paths_par, costs, strict=True):
        total, ref = dtw_path(_sq_cost(a, b.astype(np.float64)), band=band)
        np.testing.assert_array_equal(p, ref)
        np.testing.assert_array_equal(pp, ref)
        assert c == pytest.approx(total, rel=1e-12)
        if band is None:
            assert c == pytest.approx(_np_dtw(_sq_cost(a, b.astype(np.float64))), rel=1e-12)


def test_batch_accepts_torch_and_checks_inputs():
    torch = pytest.importorskip("torch")
    za = [torch.zeros(3, 2), torch.ones(4, 2)]
    zb = [torch.zeros(2, 2), torch.ones(5, 2)]
    paths = dtw_batch(za, zb)
    assert [tuple(p[-1]) for p in paths] == [(2, 1), (3, 4)]
    with pytest.raises(ValueError, match="same length"):
        dtw_batch(za, zb[:1])
    with pytest.raises(ValueError, match="empty"):
        dtw_batch([], [])
    with pytest.raises(ValueError, match="latent sizes differ"):
        dtw_batch([np.zeros((2, 2))], [np.zeros((2, 3))])
    with pytest.raises(ValueError, match=r"zb_list\[1\] contains NaN"):
        dtw_batch([np.zeros((2, 2))] * 2, [np.zeros((2, 2)), np.full((2, 2), np.nan)])
    with pytest.raises(ValueError, match=r"za_list\[0\] must be a non-empty 2-D"):
        dtw_batch([np.zeros(2)], [np.zeros((2, 2))])


def test_parallel_batch_keeps_torch_thread_count():
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        dtw_batch([np.zeros((3, 2))] * 4, [np.ones((5, 2))] * 4, parallel=True)
        assert torch.get_num_threads() == 1  # numba's OpenMP layer would reset it to the core count
    finally:
        torch.set_num_threads(before)


def test_batch_of_5000_pairs():
    """The issue's batch size runs through (its speed is measured in benchmarks/dtw_realign.py, not here)."""
    rng = np.random.default_rng(6)
    za = [rng.normal(size=(50, 15)) for _ in range(5000)]
    zb = [rng.normal(size=(50, 15)) for _ in range(5000)]
    paths = dtw_batch(za, zb)
    assert len(paths) == 5000
    for k in (0, 2499, 4999):
        _check_path(paths[k], 50, 50)


# ----------------------------------------------------------------------------------------------------
# linear alignment and index pairs
# ----------------------------------------------------------------------------------------------------


def test_linear_path_is_valid_and_scales_index():
    for n, m in [(1, 1), (1, 5), (5, 1), (3, 5), (50, 37), (10, 10)]:
        p = linear_path(n, m)
        _check_path(p, n, m)
        assert len(p) == max(n, m)
    p = linear_path(11, 21)
    np.testing.assert_array_equal(p[:, 0], np.floor(np.arange(21) / 2 + 0.5).astype(int))
    with pytest.raises(ValueError, match="positive int"):
        linear_path(0, 3)


def test_aligned_pairs_offsets_episodes():
    paths = [linear_path(2, 3), np.array([[0, 0], [1, 0], [1, 1]])]
    ia, ib = aligned_pairs(paths)
    assert ia.tolist() == [0, 1, 1, 2, 3, 3]
    assert ib.tolist() == [0, 1, 2, 3, 3, 4]
    ia, ib = aligned_pairs(paths, global_index=False)
    assert ia.tolist() == [0, 1, 1, 0, 1, 1]
    with pytest.raises(ValueError, match="starting at"):
        aligned_pairs([np.array([[1, 0]])])
    with pytest.raises(ValueError, match="empty"):
        aligned_pairs([])
