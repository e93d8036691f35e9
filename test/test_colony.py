"""wmr_planner.colony: the kernels both colonies share (generator, roulette, loop removal)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from wmr_planner.colony import (
    remove_loops,
    remove_loops_sorted,
    roulette,
    seed_state,
    uniform,
)

pytestmark = pytest.mark.unit


def reference_loop_free(sequence: list[int]) -> list[int]:
    """Loop removal written from its definition: on revisiting a cell, drop what lies between."""
    path: list[int] = []
    for cell in sequence:
        if cell in path:
            del path[path.index(cell) + 1:]
        else:
            path.append(cell)
    return path


def test_both_loop_removals_cut_the_same_loops() -> None:
    rng = np.random.default_rng(5)
    for _ in range(300):
        n = int(rng.integers(1, 60))
        tour = rng.integers(0, int(rng.integers(2, 30)), size=n).astype(np.int64)
        expected = reference_loop_free(tour.tolist())
        with_scratch = tour.copy()
        m = remove_loops(with_scratch, n, np.full(int(tour.max()) + 1, -1, dtype=np.int64))
        assert with_scratch[:m].tolist() == expected
        sorted_copy = tour.copy()
        m = remove_loops_sorted(sorted_copy, n)
        assert sorted_copy[:m].tolist() == expected


def test_generator_is_seeded_and_uniform() -> None:
    first, again = seed_state(7), seed_state(7)
    draws = np.array([uniform(first) for _ in range(20000)])
    assert [uniform(again) for _ in range(5)] == draws[:5].tolist()
    assert 0.0 <= draws.min() and draws.max() < 1.0
    assert stats.kstest(draws, 'uniform').pvalue > 1e-3


def test_roulette_draws_in_proportion_to_the_weights() -> None:
    weights = np.array([0.0, 1.0, 3.0, 0.0, 6.0])
    state = seed_state(11)
    counts = np.bincount([roulette(weights, weights.sum(), state) for _ in range(20000)],
                         minlength=5)
    assert counts[0] == counts[3] == 0
    expected = 20000 * weights[[1, 2, 4]] / weights.sum()
    assert stats.chisquare(counts[[1, 2, 4]], expected).pvalue > 1e-3
