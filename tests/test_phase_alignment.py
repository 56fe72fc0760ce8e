"""Phase-anchored alignment of twin episodes, and its use as the first cycle's pairs."""

from __future__ import annotations

import numpy as np
import pytest

from tbc.alignment import linear_path, phase_breakpoints, phase_path
from tbc.models import SharedSpaceConfig, train_shared_space

NAMES_A = ("start", "via_above", "via_lower", "rise", "hover", "carry", "hold")
NAMES_B = ("start", "approach", "squeeze", "carry", "hold", "via_above", "via_lower")


def _episode(durations: list[tuple[str, int]], names: tuple[str, ...]) -> np.ndarray:
    return np.concatenate([np.full(n, names.index(p)) for p, n in durations])


def _is_path(p: np.ndarray, n: int, m: int) -> bool:
    steps = np.diff(p, axis=0)
    return (p[0].tolist() == [0, 0] and p[-1].tolist() == [n - 1, m - 1] and (steps >= 0).all()
            and (steps <= 1).all() and (steps.sum(axis=1) > 0).all())


def test_phase_path_pins_shared_phase_entries_and_the_end_of_a_visit():
    a = _episode([("start", 1), ("via_above", 4), ("via_lower", 3), ("rise", 5), ("hover", 7), ("carry", 12),
                  ("hold", 19)], NAMES_A)
    b = _episode([("start", 1), ("via_above", 7), ("via_lower", 6), ("approach", 9), ("squeeze", 4), ("carry", 8),
                  ("hold", 16)], NAMES_B)
    assert len(a) == len(b) == 51
    points = phase_breakpoints(a, NAMES_A, b, NAMES_B)
    # via_above, via_lower, the end of the visit, carry, hold (rise / approach are not shared)
    assert points == [(1, 1), (5, 8), (8, 14), (20, 27), (32, 35)]
    path = phase_path(a, NAMES_A, b, NAMES_B)
    assert _is_path(path, 51, 51)
    pairs = {tuple(r) for r in path.tolist()}
    assert all(p in pairs for p in points)
    assert not np.array_equal(path, linear_path(51, 51))


def test_phase_path_is_linear_without_shared_events_and_diagonal_for_identical_phases():
    a = _episode([("start", 3), ("rise", 10)], NAMES_A)
    b = _episode([("start", 8), ("approach", 9)], NAMES_B)
    np.testing.assert_array_equal(phase_path(a, NAMES_A, b, NAMES_B), linear_path(13, 17))
    same = _episode([("start", 2), ("carry", 5), ("hold", 6)], NAMES_A)
    np.testing.assert_array_equal(phase_path(same, NAMES_A, same, NAMES_A), np.stack([np.arange(13)] * 2, 1))


def test_phase_breakpoints_stay_monotone_and_reject_bad_ids():
    a = _episode([("start", 2), ("carry", 3), ("hold", 3)], NAMES_A)
    b = _episode([("start", 2), ("hold", 2), ("carry", 4)], NAMES_B)  # b enters them in the other order
    assert phase_breakpoints(a, NAMES_A, b, NAMES_B) == [(2, 4)]  # carry kept; hold would go back in b
    with pytest.raises(ValueError, match="outside"):
        phase_breakpoints(np.array([0, 9]), NAMES_A, b, NAMES_B)


def test_train_shared_space_takes_initial_paths_only_with_phase_alignment():
    rng = np.random.default_rng(0)
    eps = [rng.normal(size=(6, 3)) for _ in range(4)]
    paths = [linear_path(6, 6) for _ in eps]
    cfg = SharedSpaceConfig(cycles=1, epochs_per_cycle=1, initial_alignment="phases")
    with pytest.raises(ValueError, match="initial_paths must be given"):
        train_shared_space(eps, eps, cfg, progress=False)
    with pytest.raises(ValueError, match="initial_paths must be given"):
        train_shared_space(eps, eps, SharedSpaceConfig(cycles=1, epochs_per_cycle=1), progress=False,
                           initial_paths=paths)
    bad = [*paths[:3], np.array([[0, 0], [2, 2], [5, 5]])]
    with pytest.raises(ValueError, match=r"initial_paths\[3\] is not a warping path"):
        train_shared_space(eps, eps, cfg, progress=False, initial_paths=bad)
    with pytest.raises(ValueError, match="one path per episode pair"):
        train_shared_space(eps, eps, cfg, progress=False, initial_paths=paths[:2])
    with pytest.raises(ValueError, match="initial_alignment"):
        SharedSpaceConfig(initial_alignment="dtw")
    # the same pairs as the linear alignment give the same model
    lin = train_shared_space(eps, eps, SharedSpaceConfig(cycles=1, epochs_per_cycle=1), progress=False)
    ph = train_shared_space(eps, eps, cfg, progress=False, initial_paths=paths)
    for (k, v), (_, w) in zip(lin.model.state_dict().items(), ph.model.state_dict().items(), strict=True):
        assert np.allclose(v.numpy(), w.numpy()), k
