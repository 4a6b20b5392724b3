"""The compiled cell-list neighbour search against every pair, on random and tied formations."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from ppfc_mj.jitkit import register_laws
from ppfc_mj.sim.neighbours import (
    cutoff_for,
    initial_nearest,
    nearest_by_blocks,
    nearest_by_grid,
    table_size,
)

register_laws()


@njit
def _grid(pos, cutoff, cell, head, chain, near, partner):
    nearest_by_grid(pos, cutoff, cell, head, chain, near, partner)


def grid(pos: np.ndarray, cutoff: float) -> tuple[np.ndarray, np.ndarray]:
    n = pos.shape[0]
    near, partner = np.empty(n), np.empty(n, dtype=np.int64)
    _grid(pos, cutoff, np.empty((n, 3), dtype=np.int64), np.empty(table_size(n), dtype=np.int64),
          np.empty(n, dtype=np.int64), near, partner)  # fmt: skip
    return near, partner


def brute(pos: np.ndarray, cutoff: float) -> tuple[np.ndarray, np.ndarray]:
    """Every pair, plain Python loops (independent of both implementations)."""
    n = len(pos)
    near, partner = np.full(n, np.inf), np.full(n, -1)
    for i in range(n):
        for j in range(n):
            if i != j:
                d = float(np.sqrt(sum((pos[i, a] - pos[j, a]) ** 2 for a in range(3))))
                if d < cutoff and (d < near[i] or (d == near[i] and j < partner[i])):
                    near[i], partner[i] = d, j
    return near, partner


@pytest.mark.parametrize("seed", range(8))
def test_grid_finds_every_pair_within_the_cutoff(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 180))
    spread = rng.uniform(0.5, 20.0)
    pos = rng.uniform(-spread, spread, (n, 3)) + rng.normal(0, 1e3, 3)  # anywhere in space
    if seed % 2:  # clusters: many drones per cell
        pos[: n // 2] = pos[0] + rng.normal(0, 0.05, (n // 2, 3))
    cutoff = float(rng.uniform(0.1, 3.0))
    want = brute(pos, cutoff)
    for got in (grid(pos, cutoff), nearest_by_blocks(pos, cutoff)):
        np.testing.assert_array_equal(got[1], want[1])
        np.testing.assert_allclose(got[0], want[0], rtol=1e-15)
    assert np.isfinite(want[0]).any()


def test_exact_ties_go_to_the_lower_index() -> None:
    """A perfect grid: four neighbours at exactly 1 m from every inner drone."""
    xs, ys = np.meshgrid(np.arange(7.0), np.arange(7.0))
    pos = np.stack([xs.ravel(), ys.ravel(), np.full(49, 3.0)], axis=1)
    for got in (grid(pos, 1.05), nearest_by_blocks(pos, 1.05)):
        want = brute(pos, 1.05)
        np.testing.assert_array_equal(got[1], want[1])
        np.testing.assert_array_equal(got[0], 1.0)


def test_cutoff_holds_every_drones_first_neighbour() -> None:
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 5, (40, 3))
    c = cutoff_for(pos, 0.25)
    first = initial_nearest(pos, 1)[:, 0]
    assert np.all(np.linalg.norm(pos - pos[first], axis=1) < c)
    assert c <= max(4.0, 16 * 0.25)
    far = np.array([[0.0, 0, 0], [100.0, 0, 0]])
    assert cutoff_for(far, 0.25) == 4.0  # capped: a sparse formation does not fill one cell
