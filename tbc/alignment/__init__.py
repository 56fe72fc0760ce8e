"""Temporal alignment of twin episodes: exact DTW (numba), linear and phase-anchored time alignment.

Example:
    >>> from tbc.alignment import aligned_pairs, dtw_batch, dtw_path, linear_path
    >>> linear_path(2, 3).tolist()
    [[0, 0], [1, 1], [1, 2]]
"""

from __future__ import annotations

from tbc.alignment.dtw import aligned_pairs, dtw_batch, dtw_path, linear_path
from tbc.alignment.phases import phase_breakpoints, phase_path

__all__ = ["aligned_pairs", "dtw_batch", "dtw_path", "linear_path", "phase_breakpoints", "phase_path"]
