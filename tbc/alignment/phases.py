"""Phase-anchored time alignment of twin episodes: piecewise-linear between shared teacher phases.

Twin episodes are made by two scripted teachers whose phase machines share names for what both robots do
(``via_above``, ``via_lower``, ``carry``, ``hold``, ...), but each robot takes its own time in every phase:
a linear time alignment pairs step ``t`` of one with step ``t`` of the other, so once one robot finishes a
via-point visit or a grasp a few steps sooner, every later pair mixes two different moments of the task.
:func:`phase_path` pins the alignment at the steps where both episodes enter the same phase (and where
both leave their via-point visit) and aligns linearly in between, without any learned latent (the
realignment by DTW needs a trained model; this is the alignment it starts from).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tbc.alignment.dtw import linear_path

__all__ = ["phase_breakpoints", "phase_path"]

#: phases whose *end* is an event too: the visit before the task proper
_VISIT_PHASES = ("via_above", "via_lower")


def _events(phases: np.ndarray, names: Sequence[str], shared: set[str]) -> dict[str, int]:
    """Step of the first entry into each shared phase (not the initial one), and of the end of a visit."""
    out: dict[str, int] = {}
    for t in range(1, len(phases)):
        name = names[int(phases[t])]
        if name in shared and phases[t] != phases[t - 1] and name not in out:
            out[name] = t
        prev = names[int(phases[t - 1])]
        if prev in _VISIT_PHASES and name not in _VISIT_PHASES and "visit_end" not in out:
            out["visit_end"] = t
    return out


def phase_breakpoints(phases_a: np.ndarray, names_a: Sequence[str], phases_b: np.ndarray,
                      names_b: Sequence[str]) -> list[tuple[int, int]]:
    """Matched steps ``(t_a, t_b)`` where both episodes enter the same phase (or end a via-point visit).

    Only phases of both teachers count; an event missing from either episode is skipped, and events are
    kept in the order of episode a only while they also advance in episode b (strictly in both), so the
    result always defines a monotone alignment.

    Args:
        phases_a: Phase ids of episode a, one per step (indices into ``names_a``).
        names_a: Phase names of teacher a (its ``phases`` tuple).
        phases_b: Phase ids of episode b.
        names_b: Phase names of teacher b.

    Returns:
        Breakpoints sorted by ``t_a``, excluding the episode starts and ends.

    Raises:
        ValueError: If a phase id is not an index of its names.

    Example:
        >>> from tbc.alignment import phase_breakpoints
        >>> a = [0, 0, 1, 1, 1, 2, 2]     # start, start, carry, carry, carry, hold, hold
        >>> b = [0, 1, 1, 2, 2, 2, 2, 2]  # start, carry, carry, hold, ...
        >>> phase_breakpoints(a, ("start", "carry", "hold"), b, ("start", "carry", "hold"))
        [(2, 1), (5, 3)]
    """
    pa, pb = np.asarray(phases_a, dtype=np.int64), np.asarray(phases_b, dtype=np.int64)
    for name, p, names in (("phases_a", pa, names_a), ("phases_b", pb, names_b)):
        if p.ndim != 1 or len(p) == 0:
            raise ValueError(f"{name} must be a non-empty 1-D array of phase ids, got shape {p.shape}")
        if p.min() < 0 or p.max() >= len(names):
            raise ValueError(f"{name} holds ids outside 0..{len(names) - 1} (its phase names {tuple(names)})")
    shared = set(names_a) & set(names_b)
    ev_a, ev_b = _events(pa, names_a, shared), _events(pb, names_b, shared)
    points: list[tuple[int, int]] = []
    last = (0, 0)
    for key, ta in sorted(ev_a.items(), key=lambda kv: kv[1]):
        tb = ev_b.get(key)
        if tb is None or ta >= len(pa) - 1 or tb >= len(pb) - 1:
            continue
        if ta > last[0] and tb > last[1]:
            points.append((ta, tb))
            last = (ta, tb)
    return points


def phase_path(phases_a: np.ndarray, names_a: Sequence[str], phases_b: np.ndarray,
               names_b: Sequence[str]) -> np.ndarray:
    """Phase-anchored warping path of two episodes: linear between the :func:`phase_breakpoints`.

    With no shared event it is :func:`~tbc.alignment.linear_path`. Every step of both episodes is on
    the path, which starts at ``(0, 0)``, ends at ``(n - 1, m - 1)`` and advances by at most one step in
    each episode per pair, so :func:`~tbc.alignment.aligned_pairs` takes it like a DTW path.

    Returns:
        ``int64 [k, 2]`` path.

    Example:
        >>> from tbc.alignment import phase_path
        >>> names = ("start", "carry")
        >>> phase_path([0, 0, 0, 1, 1], names, [0, 1, 1, 1, 1], names).tolist()
        [[0, 0], [1, 0], [2, 1], [3, 1], [3, 2], [4, 3], [4, 4]]
    """
    n, m = len(phases_a), len(phases_b)
    anchors = [(0, 0), *phase_breakpoints(phases_a, names_a, phases_b, names_b), (n - 1, m - 1)]
    rows = [np.zeros((1, 2), dtype=np.int64)]
    for (a0, b0), (a1, b1) in zip(anchors[:-1], anchors[1:], strict=True):
        seg = linear_path(a1 - a0 + 1, b1 - b0 + 1) + np.array([a0, b0])
        rows.append(seg[1:])  # the first pair is the previous segment's last
    return np.concatenate(rows)
