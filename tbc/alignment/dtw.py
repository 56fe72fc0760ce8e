"""Exact dynamic time warping (DTW) with a warping path, compiled with numba.

The shared-feature-space training (Gupta et al. 2017, thesis §4.2.2) realigns twin episodes of two
robots after every training cycle: the two episodes are encoded into the shared latent space and DTW
finds the monotone, continuous warping path that minimises the summed per-step cost. The per-step
cost used here is the *mean* squared difference between two latent vectors,
``cost[i, j] = mean_k (za[i, k] - zb[j, k]) ** 2``, and the total cost of a path is the *sum* of the
costs of its cells (no normalisation by the path length).

Conventions:
    * A path is an ``int64`` array of shape ``[k, 2]`` of ``(i, j)`` index pairs, starting at ``(0, 0)``
      and ending at ``(n - 1, m - 1)``; every step is ``(+1, +1)``, ``(+1, 0)`` or ``(0, +1)``.
    * Ties are broken in the order diagonal, vertical (advance ``i``), horizontal (advance ``j``).
    * Sakoe-Chiba band ``band=w``: cell ``(i, j)`` is allowed when its distance to the diagonal
      scaled to the two lengths, ``|j - i * (m - 1) / (n - 1)|``, measured in steps of the *longer*
      sequence, is at most ``w``. Where a narrow band on an unequal-length pair would leave no
      connected path (or a row with no integer cell), the band is widened by the minimum needed so a
      path always exists. ``band=None`` (default) is unconstrained, exact DTW; ``band >= max(n, m)``
      is the same as unconstrained.

Kernels are compiled with ``cache=True``: the first call in a fresh checkout compiles (seconds), later
processes load the machine code from ``__pycache__``.

Example:
    >>> import numpy as np
    >>> from tbc.alignment.dtw import dtw_path
    >>> cost = np.array([[0.0, 1.0, 4.0], [1.0, 0.0, 1.0], [4.0, 1.0, 0.0]])
    >>> total, path = dtw_path(cost)
    >>> float(total), path.tolist()
    (0.0, [[0, 0], [1, 1], [2, 2]])
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np
from numba import njit, prange

__all__ = ["dtw_path", "dtw_batch", "aligned_pairs", "linear_path"]


# ----------------------------------------------------------------------------------------------------
# numba kernels
# ----------------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def _band_limits(n, m, band):  # pragma: no cover - compiled
    """Per-row allowed column interval ``[lo[i], hi[i]]``; ``band < 0`` means unconstrained."""
    lo = np.zeros(n, np.int64)
    hi = np.full(n, m - 1, np.int64)
    if band < 0 or n == 1 or m == 1:
        return lo, hi
    s = (m - 1) / (n - 1)
    w = band * min(s, 1.0)  # band is given in steps of the longer sequence; here in column units
    for i in range(n):
        c = i * s
        lo_i = int(np.ceil(c - w - 1e-9))
        hi_i = int(np.floor(c + w + 1e-9))
        if hi_i < lo_i:  # no integer column inside the band: take the two neighbours of the diagonal
            lo_i = int(np.floor(c))
            hi_i = int(np.ceil(c))
        lo[i] = max(lo_i, 0)
        hi[i] = min(hi_i, m - 1)
    lo[0] = 0
    hi[n - 1] = m - 1
    for i in range(n - 2, -1, -1):  # connectivity: row i must reach the first allowed cell of row i+1
        if hi[i] < lo[i + 1] - 1:
            hi[i] = lo[i + 1] - 1
    return lo, hi


@njit(cache=True, nogil=True)
def _accumulate_full(cost, acc):  # pragma: no cover - compiled
    """Unconstrained ``acc[i, j] = cost[i, j] + min(acc[i-1, j-1], acc[i-1, j], acc[i, j-1])``.

    Two rows are advanced together (row ``i+1`` one column behind row ``i``) so the two dependency
    chains of the running minimum overlap; only the minimum is kept (no branches), the path is read
    back from ``acc`` by :func:`_backtrack`.
    """
    n, m = cost.shape
    run = 0.0
    for j in range(m):
        run += cost[0, j]
        acc[0, j] = run
    i = 1
    while i + 1 < n and m >= 2:
        prev = acc[i - 1]
        r1 = acc[i]
        r2 = acc[i + 1]
        c1 = cost[i]
        c2 = cost[i + 1]
        left1 = prev[0] + c1[0]
        r1[0] = left1
        left1 = min(min(prev[0], prev[1]), left1) + c1[1]
        r1[1] = left1
        left2 = r1[0] + c2[0]
        r2[0] = left2
        for j in range(2, m):
            left1 = min(min(prev[j - 1], prev[j]), left1) + c1[j]
            r1[j] = left1
            left2 = min(min(r1[j - 2], r1[j - 1]), left2) + c2[j - 1]
            r2[j - 1] = left2
        left2 = min(min(r1[m - 2], r1[m - 1]), left2) + c2[m - 1]
        r2[m - 1] = left2
        i += 2
    while i < n:
        prev = acc[i - 1]
        cur = acc[i]
        c = cost[i]
        left = prev[0] + c[0]
        cur[0] = left
        for j in range(1, m):
            left = min(min(prev[j - 1], prev[j]), left) + c[j]
            cur[j] = left
        i += 1


@njit(cache=True, nogil=True)
def _accumulate_band(cost, lo, hi, acc):  # pragma: no cover - compiled
    """Same recursion restricted to the band ``[lo[i], hi[i]]``; cells outside hold ``+inf``.

    Rows are handled through zero-based views so numba can drop its negative-index checks.
    """
    n, m = cost.shape
    acc[:, :] = np.inf
    run = 0.0
    for j in range(hi[0] + 1):
        run += cost[0, j]
        acc[0, j] = run
    for i in range(1, n):
        lo_i = lo[i]
        hi_i = hi[i]
        w = hi_i - lo_i + 1
        c = cost[i, lo_i : hi_i + 1]
        up = acc[i - 1, lo_i : hi_i + 1]
        cur = acc[i, lo_i : hi_i + 1]
        best = up[0]
        if lo_i > 0:
            best = min(best, acc[i - 1, lo_i - 1])
        left = best + c[0]
        cur[0] = left
        for j in range(1, w):
            left = min(min(up[j - 1], up[j]), left) + c[j]
            cur[j] = left


@njit(cache=True, nogil=True)
def _backtrack(acc, n, m, path):  # pragma: no cover - compiled
    """Write the optimal path (start to end) into ``path[:k]`` and return ``k``.

    Ties are broken diagonal, then vertical, then horizontal (cells outside the band hold ``+inf``).
    """
    i = n - 1
    j = m - 1
    k = 0
    while True:
        path[k, 0] = i
        path[k, 1] = j
        k += 1
        if i == 0 and j == 0:
            break
        if i == 0:
            j -= 1
        elif j == 0:
            i -= 1
        else:
            diag = acc[i - 1, j - 1]
            up = acc[i - 1, j]
            left = acc[i, j - 1]
            if diag <= up and diag <= left:
                i -= 1
                j -= 1
            elif up <= left:
                i -= 1
            else:
                j -= 1
    for a in range(k // 2):  # reverse in place
        b = k - 1 - a
        t0 = path[a, 0]
        t1 = path[a, 1]
        path[a, 0] = path[b, 0]
        path[a, 1] = path[b, 1]
        path[b, 0] = t0
        path[b, 1] = t1
    return k


@njit(cache=True, nogil=True)
def _dtw_cost_kernel(cost, band, path):  # pragma: no cover - compiled
    n, m = cost.shape
    acc = np.empty((n, m), np.float64)
    if band < 0:
        _accumulate_full(cost, acc)
    else:
        lo, hi = _band_limits(n, m, band)
        _accumulate_band(cost, lo, hi, acc)
    k = _backtrack(acc, n, m, path)
    return acc[n - 1, m - 1], k


@njit(cache=True, nogil=True, fastmath={"contract"})
def _latent_cost(za, zb, lo, hi, cost):  # pragma: no cover - compiled
    """``cost[i, j] = mean_q (za[i, q] - zb[j, q]) ** 2`` for the band cells of each row.

    ``zb`` is copied transposed so the inner loop runs over contiguous columns (SIMD, fused
    multiply-add allowed) while the latent dimensions are summed in order ``0 .. d-1``.
    """
    n = za.shape[0]
    m = zb.shape[0]
    dim = za.shape[1]
    inv = 1.0 / dim
    zbt = np.empty((dim, m), np.float64)
    for j in range(m):
        for q in range(dim):
            zbt[q, j] = zb[j, q]
    for i in range(n):
        lo_i = lo[i]
        hi_i = hi[i]
        w = hi_i - lo_i + 1
        crow = cost[i, lo_i : hi_i + 1]
        crow[:] = 0.0
        for q in range(dim):
            a = za[i, q]
            zq = zbt[q, lo_i : hi_i + 1]
            for j in range(w):
                diff = a - zq[j]
                crow[j] += diff * diff
        for j in range(w):
            crow[j] *= inv


@njit(cache=True, nogil=True)
def _dtw_latent_pair(za, zb, band, path):  # pragma: no cover - compiled
    """DTW of ``za [n, d]`` and ``zb [m, d]`` with cell cost = mean squared difference."""
    n = za.shape[0]
    m = zb.shape[0]
    lo, hi = _band_limits(n, m, band)
    cost = np.empty((n, m), np.float64)
    acc = np.empty((n, m), np.float64)
    _latent_cost(za, zb, lo, hi, cost)
    if band < 0:
        _accumulate_full(cost, acc)
    else:
        _accumulate_band(cost, lo, hi, acc)
    k = _backtrack(acc, n, m, path)
    return acc[n - 1, m - 1], k


@njit(cache=True, nogil=True)
def _dtw_batch_serial(za_all, a_off, zb_all, b_off, band, p_off, paths, lengths, totals):  # pragma: no cover
    for p in range(a_off.shape[0] - 1):
        za = za_all[a_off[p] : a_off[p + 1]]
        zb = zb_all[b_off[p] : b_off[p + 1]]
        total, k = _dtw_latent_pair(za, zb, band, paths[p_off[p] : p_off[p + 1]])
        lengths[p] = k
        totals[p] = total


@njit(cache=True, nogil=True, parallel=True)
def _dtw_batch_parallel(
    za_all, a_off, zb_all, b_off, band, p_off, paths, lengths, totals
):  # pragma: no cover
    for p in prange(a_off.shape[0] - 1):
        za = za_all[a_off[p] : a_off[p + 1]]
        zb = zb_all[b_off[p] : b_off[p + 1]]
        total, k = _dtw_latent_pair(za, zb, band, paths[p_off[p] : p_off[p + 1]])
        lengths[p] = k
        totals[p] = total


# ----------------------------------------------------------------------------------------------------
# public API
# ----------------------------------------------------------------------------------------------------
def _check_band(band: int | None) -> int:
    if band is None:
        return -1
    if isinstance(band, bool) or not isinstance(band, (int, np.integer)) or band < 0:
        raise ValueError(f"band must be None or a non-negative int (steps), got {band!r}")
    return int(band)


def dtw_path(cost: np.ndarray, *, band: int | None = None) -> tuple[float, np.ndarray]:
    """Exact DTW on a precomputed cost matrix, with the optimal warping path.

    Args:
        cost: ``[n, m]`` non-negative cell costs (``+inf`` forbids a cell; NaN is rejected).
        band: Optional Sakoe-Chiba half-width in steps of the longer sequence (see module docs).

    Returns:
        ``(total_cost, path)``: the summed cost along the optimal path and the ``int64 [k, 2]`` path
        from ``(0, 0)`` to ``(n - 1, m - 1)``.

    Raises:
        ValueError: If ``cost`` is not a non-empty 2-D real array, contains NaN, ``band`` is invalid,
            or no path of finite cost exists.

    Example:
        >>> import numpy as np
        >>> from tbc.alignment import dtw_path
        >>> total, path = dtw_path(np.array([[1.0, 5.0], [5.0, 1.0], [5.0, 1.0]]))
        >>> float(total), path.tolist()
        (3.0, [[0, 0], [1, 1], [2, 1]])
    """
    arr = np.asarray(cost)
    if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"cost must be a non-empty 2-D array [n, m], got shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
        raise ValueError(f"cost must be a real numeric array, got dtype {arr.dtype}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if np.isnan(arr).any():
        raise ValueError("cost contains NaN")
    w = _check_band(band)
    n, m = arr.shape
    path = np.empty((n + m - 1, 2), np.int64)
    total, k = _dtw_cost_kernel(arr, w, path)
    if not np.isfinite(total):
        raise ValueError(f"no warping path of finite cost exists (total={total})")
    return float(total), path[:k].copy()


def _stack_latents(seqs: Sequence[np.ndarray], name: str) -> tuple[np.ndarray, np.ndarray]:
    arrays = []
    for e, s in enumerate(seqs):
        a = np.asarray(s.detach().cpu().numpy() if hasattr(s, "detach") else s)
        if a.ndim != 2 or a.shape[0] == 0 or a.shape[1] == 0:
            raise ValueError(f"{name}[{e}] must be a non-empty 2-D array [T, latent], got shape {a.shape}")
        arrays.append(a)
    dims = {a.shape[1] for a in arrays}
    if len(dims) != 1:
        raise ValueError(f"all sequences in {name} must have the same latent size, got sizes {sorted(dims)}")
    lengths = np.array([a.shape[0] for a in arrays], np.int64)
    offsets = np.zeros(len(arrays) + 1, np.int64)
    np.cumsum(lengths, out=offsets[1:])
    stacked = np.concatenate(arrays, axis=0, dtype=np.float64)
    if not np.isfinite(stacked).all():
        bad = int(np.searchsorted(offsets, np.argwhere(~np.isfinite(stacked))[0, 0], side="right") - 1)
        raise ValueError(f"{name}[{bad}] contains NaN or inf")
    return stacked, offsets


def dtw_batch(
    za_list: Sequence[np.ndarray],
    zb_list: Sequence[np.ndarray],
    *,
    band: int | None = None,
    parallel: bool = False,
    return_costs: bool = False,
) -> list[np.ndarray] | tuple[list[np.ndarray], np.ndarray]:
    """DTW for many episode pairs of (possibly different) lengths, cost = mean squared latent difference.

    Args:
        za_list: Sequences of robot a, each ``[T_a, d]`` (numpy or torch; converted to float64).
        zb_list: Sequences of robot b, each ``[T_b, d]``, same count and same ``d`` as ``za_list``.
        band: Optional Sakoe-Chiba half-width in steps of the longer sequence of each pair.
        parallel: Spread the pairs over numba's threads (``numba.set_num_threads``); off by default
            because the machines tbc targets are small and shared. numba's OpenMP threading layer
            resets the process's OpenMP thread count when it starts, which silently undoes
            ``torch.set_num_threads(1)`` (measured: a small training loop became ~12x slower); if
            torch is loaded, its thread count is restored after the call.
        return_costs: Also return the total path costs.

    Returns:
        A list of ``int64 [k_e, 2]`` paths, one per pair, or ``(paths, costs)`` with ``costs`` a
        float64 array of the total costs when ``return_costs`` is true.

    Raises:
        ValueError: If the lists differ in length, are empty, or hold a sequence that is not a
            non-empty 2-D finite array of the common latent size.

    Example:
        >>> import numpy as np
        >>> from tbc.alignment import dtw_batch
        >>> za = [np.array([[0.0], [1.0], [2.0]])]
        >>> zb = [np.array([[0.0], [2.0]])]
        >>> [p.tolist() for p in dtw_batch(za, zb)]
        [[[0, 0], [1, 0], [2, 1]]]
    """
    if len(za_list) != len(zb_list):
        raise ValueError(
            f"za_list and zb_list must have the same length, got {len(za_list)} and {len(zb_list)}"
        )
    if len(za_list) == 0:
        raise ValueError("za_list and zb_list must not be empty")
    w = _check_band(band)
    za_all, a_off = _stack_latents(za_list, "za_list")
    zb_all, b_off = _stack_latents(zb_list, "zb_list")
    if za_all.shape[1] != zb_all.shape[1]:
        raise ValueError(f"latent sizes differ: za_list has {za_all.shape[1]}, zb_list has {zb_all.shape[1]}")
    max_len = np.diff(a_off) + np.diff(b_off) - 1
    p_off = np.zeros(len(max_len) + 1, np.int64)
    np.cumsum(max_len, out=p_off[1:])
    buf = np.empty((int(p_off[-1]), 2), np.int64)
    lengths = np.empty(len(max_len), np.int64)
    totals = np.empty(len(max_len), np.float64)
    if parallel:
        torch = sys.modules.get("torch")  # never imported here; only protected if already in use
        torch_threads = torch.get_num_threads() if torch is not None else None
        try:
            _dtw_batch_parallel(za_all, a_off, zb_all, b_off, w, p_off, buf, lengths, totals)
        finally:
            if torch is not None and torch.get_num_threads() != torch_threads:
                torch.set_num_threads(torch_threads)
    else:
        _dtw_batch_serial(za_all, a_off, zb_all, b_off, w, p_off, buf, lengths, totals)
    paths = [buf[p_off[p] : p_off[p] + lengths[p]] for p in range(len(lengths))]
    if return_costs:
        return paths, totals
    return paths


def linear_path(n: int, m: int) -> np.ndarray:
    """Linear time alignment of an ``n``-step and an ``m``-step episode as a warping path.

    Every index of the longer episode is paired with the index of the shorter one at the same relative
    time, ``round(t * (short - 1) / (long - 1))`` (halves rounded up), so the path has ``max(n, m)``
    pairs and is a valid DTW path (usable with :func:`aligned_pairs`).

    Args:
        n: Length of episode a (>= 1).
        m: Length of episode b (>= 1).

    Returns:
        ``int64 [max(n, m), 2]`` path.

    Raises:
        ValueError: If ``n`` or ``m`` is not a positive int.

    Example:
        >>> from tbc.alignment import linear_path
        >>> linear_path(3, 5).tolist()
        [[0, 0], [1, 1], [1, 2], [2, 3], [2, 4]]
    """
    for name, v in (("n", n), ("m", m)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{name} must be a positive int, got {v!r}")
    long_, short = max(n, m), min(n, m)
    t = np.arange(long_, dtype=np.int64)
    if long_ == 1:
        s = np.zeros(1, np.int64)
    else:
        s = np.floor(t * (short - 1) / (long_ - 1) + 0.5).astype(np.int64)
    return np.stack([t, s], axis=1) if n >= m else np.stack([s, t], axis=1)


def aligned_pairs(paths: Sequence[np.ndarray], *, global_index: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Turn warping paths into index pairs: every ``(a_t, b_t')`` on a path becomes one training sample.

    Args:
        paths: One path per episode pair (from :func:`dtw_batch`, :func:`dtw_path` or
            :func:`linear_path`), in episode order.
        global_index: If true, indices point into the concatenation of the episodes (in the same
            order), i.e. episode ``e``'s indices are offset by the total length of episodes ``< e``;
            episode lengths are read from the path ends ``(n - 1, m - 1)``. If false, indices are
            per-episode step indices.

    Returns:
        ``(idx_a, idx_b)``: two ``int64`` arrays with one entry per aligned pair.

    Raises:
        ValueError: If ``paths`` is empty or a path is not a ``[k, 2]`` array starting at ``(0, 0)``.

    Example:
        >>> import numpy as np
        >>> from tbc.alignment import aligned_pairs, linear_path
        >>> ia, ib = aligned_pairs([linear_path(2, 2), linear_path(1, 2)])
        >>> ia.tolist(), ib.tolist()
        ([0, 1, 2, 2], [0, 1, 2, 3])
    """
    if len(paths) == 0:
        raise ValueError("paths must not be empty")
    ia, ib = [], []
    off_a = off_b = 0
    for e, p in enumerate(paths):
        p = np.asarray(p)
        if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] == 0 or p[0, 0] != 0 or p[0, 1] != 0:
            raise ValueError(
                f"paths[{e}] must be a [k, 2] warping path starting at (0, 0), got shape {p.shape}"
            )
        ia.append(p[:, 0].astype(np.int64) + off_a)
        ib.append(p[:, 1].astype(np.int64) + off_b)
        if global_index:
            off_a += int(p[-1, 0]) + 1
            off_b += int(p[-1, 1]) + 1
    return np.concatenate(ia), np.concatenate(ib)
