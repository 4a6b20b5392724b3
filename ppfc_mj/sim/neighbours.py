"""Which distances a run tracks, and each drone's nearest neighbour in time and memory that grow
with the drones.

Every physics step the simulator finds each drone's nearest neighbour (its distance and which
drone) and keeps each drone's minimum over the run; the smallest of those is the run's minimum
distance over *all* pairs. It also tracks the minimum of a few *watched* pairs
(:func:`watched_pairs`): every pair up to ``ALL_PAIRS_MAX_DRONES`` drones, else each drone's
``WATCHED_PER_DRONE`` nearest drones at ``t = 0``, so memory and work grow like ``n``, not ``n^2``.
Up to ``ALL_PAIRS_MAX_DRONES`` drones the nearest neighbours come from the pairs themselves (no
cutoff); above, from a cell list. Two algorithms, tested against each other
(``tests/test_neighbours.py``):

- :func:`nearest_by_grid`, for the compiled kernel: a cell list. Space is cut into cubes of side
  ``cutoff``; every drone is hashed by its cell into a table of buckets (linked lists), and each
  drone looks only into the 27 cells around its own. A pair closer than ``cutoff`` lies in
  neighbouring cells, so none is missed; the cost is about 27 n bucket visits per call.
- :func:`nearest_by_blocks`, for the numpy backend: every pair, a block of drones at a time
  (``O(n)`` memory, ``O(n^2)`` time).

Both report ``inf`` and partner ``-1`` for a drone with no other drone within ``cutoff``, both
compute a distance as ``sqrt(dx^2 + dy^2 + dz^2)`` in that order and both take the lower index
among equally near drones, so they agree exactly.

The cutoff (:func:`cutoff_for`) is each run's largest initial nearest-neighbour distance (a
little more), at least two safety distances: a drone's closest approach over the run is never
farther than its nearest neighbour at ``t = 0``, so every drone's minimum is found exactly. It is
capped at ``max(4 m, 16 d)`` so that a sparse formation does not put every drone into one cell;
a drone that never comes that close to another keeps ``inf``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ppfc_mj.lawkit import compiled_part

__all__ = [
    "Watch",
    "watch_for",
    "ALL_PAIRS_MAX_DRONES",
    "WATCHED_PER_DRONE",
    "uses_grid",
    "watched_pairs",
    "cutoff_for",
    "table_size",
    "nearest_by_grid",
    "nearest_by_blocks",
    "nearest_from_pairs",
    "initial_nearest",
]

ALL_PAIRS_MAX_DRONES = 16  # up to this many drones every pair is watched (120 pairs)
WATCHED_PER_DRONE = 4  # above: each drone's 4 nearest drones at t = 0
_BLOCK = 64  # drones per block of the numpy search


@dataclass(frozen=True)
class Watch:
    """What a run tracks: its watched ``pairs`` ``(P, 2)`` and the nearest-neighbour search's
    ``cutoff`` (m; ``inf`` when the watched pairs are every pair)."""

    pairs: np.ndarray
    cutoff: float


def watch_for(initial: np.ndarray, safety_distance: float) -> Watch:
    """The :class:`Watch` of a run whose drones start at ``initial`` ``(n, 3)``."""
    if not uses_grid(initial.shape[0]):
        return Watch(watched_pairs(initial), float("inf"))
    near = initial_nearest(initial, WATCHED_PER_DRONE)  # once, for the pairs and the cutoff
    return Watch(_pairs_of(near), _cutoff(initial, near[:, 0], safety_distance))


def uses_grid(n: int) -> bool:
    """Whether a run of ``n`` drones finds nearest neighbours with the cell list."""
    return n > ALL_PAIRS_MAX_DRONES


def watched_pairs(pos: np.ndarray) -> np.ndarray:
    """``(P, 2)`` pairs ``i < j``, ascending: all of them for a small formation, else each
    drone's ``WATCHED_PER_DRONE`` nearest at ``pos`` (either way round); ``pos`` at ``t = 0``."""
    n = pos.shape[0]
    if not uses_grid(n):
        return np.stack(np.triu_indices(n, k=1), axis=1).astype(np.int64)
    return _pairs_of(initial_nearest(pos, WATCHED_PER_DRONE))


def _pairs_of(near: np.ndarray) -> np.ndarray:
    """The pairs ``(i, near[i, k])``, ``i < j`` first, each once, ascending."""
    i = np.repeat(np.arange(near.shape[0]), near.shape[1])
    pairs = np.stack([np.minimum(i, near.ravel()), np.maximum(i, near.ravel())], axis=1)
    return np.unique(pairs, axis=0).astype(np.int64)


def nearest_from_pairs(n: int, pairs: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(near, partner)`` from the distances ``d`` of *every* pair (in ``watched_pairs``
    order), as the kernel computes it: ties go to the lower index, as everywhere here."""
    full = np.full((n, n), np.inf)
    full[pairs[:, 0], pairs[:, 1]] = full[pairs[:, 1], pairs[:, 0]] = d
    partner = np.argmin(full, axis=1) if n > 1 else np.full(n, -1)
    near = full[np.arange(n), partner] if n > 1 else np.full(n, np.inf)
    return near, np.where(np.isfinite(near), partner, -1).astype(np.int64)


def initial_nearest(pos: np.ndarray, k: int) -> np.ndarray:
    """``(n, k)``: each drone's ``k`` nearest drones at ``pos`` (ties by index), by blocks."""
    n = pos.shape[0]
    out = np.empty((n, min(k, n - 1)), dtype=np.int64)
    for a in range(0, n, _BLOCK):
        d2 = ((pos[a : a + _BLOCK, None, :] - pos[None, :, :]) ** 2).sum(-1)
        d2[np.arange(d2.shape[0]), np.arange(a, a + d2.shape[0])] = np.inf
        out[a : a + _BLOCK] = np.argsort(d2, axis=1, kind="stable")[:, : out.shape[1]]
    return out


def cutoff_for(pos: np.ndarray, safety_distance: float) -> float:
    """The neighbour-search cutoff of a run (module docstring), m."""
    n = pos.shape[0]
    if n < 2:
        return 2.0 * safety_distance
    return _cutoff(pos, initial_nearest(pos, 1)[:, 0], safety_distance)


def _cutoff(pos: np.ndarray, first: np.ndarray, safety_distance: float) -> float:
    """:func:`cutoff_for`, given each drone's nearest drone ``first`` ``(n,)``."""
    widest = float(np.sqrt(((pos - pos[first]) ** 2).sum(-1)).max())
    return float(min(max(1.05 * widest, 2.0 * safety_distance), max(4.0, 16.0 * safety_distance)))


def table_size(n: int) -> int:
    """Buckets of the cell hash table: a power of two, at least ``4 n``."""
    return 1 << max(4, int(np.ceil(np.log2(4 * max(n, 1)))))


@compiled_part
def _bucket(cx, cy, cz, mask):
    return ((cx * 73856093) ^ (cy * 19349663) ^ (cz * 83492791)) & mask


@compiled_part
def nearest_by_grid(pos, cutoff, cell, head, chain, near, partner):
    """``near[i]``, ``partner[i]``: drone ``i``'s nearest neighbour within ``cutoff`` (cell
    list; ``cell (n, 3)``, ``head (table,)``, ``chain (n,)`` are work arrays)."""
    n, mask, c2 = pos.shape[0], head.shape[0] - 1, cutoff * cutoff
    for b in range(head.shape[0]):
        head[b] = -1
    for i in range(n):
        for a in range(3):
            cell[i, a] = int(np.floor(pos[i, a] / cutoff))
        b = _bucket(cell[i, 0], cell[i, 1], cell[i, 2], mask)
        chain[i], head[b] = head[b], i
        near[i], partner[i] = np.inf, -1
    for i in range(n):
        for dx in range(-1, 2):
            for dy in range(-1, 2):
                for dz in range(-1, 2):
                    cx, cy, cz = cell[i, 0] + dx, cell[i, 1] + dy, cell[i, 2] + dz
                    j = head[_bucket(cx, cy, cz, mask)]
                    while j >= 0:
                        if j > i and cell[j, 0] == cx and cell[j, 1] == cy and cell[j, 2] == cz:
                            ex = pos[i, 0] - pos[j, 0]
                            ey = pos[i, 1] - pos[j, 1]
                            ez = pos[i, 2] - pos[j, 2]
                            d2 = ex * ex + ey * ey + ez * ez
                            if d2 < c2:  # equal distances: the lower index, as argmin does
                                d = np.sqrt(d2)
                                if d < near[i] or (d == near[i] and j < partner[i]):
                                    near[i], partner[i] = d, j
                                if d < near[j] or (d == near[j] and i < partner[j]):
                                    near[j], partner[j] = d, i
                        j = chain[j]


def nearest_by_blocks(pos: np.ndarray, cutoff: float) -> tuple[np.ndarray, np.ndarray]:
    """``(near, partner)`` as :func:`nearest_by_grid` gives them, by every pair in blocks."""
    n = pos.shape[0]
    near, partner = np.full(n, np.inf), np.full(n, -1, dtype=np.int64)
    for a in range(0, n, _BLOCK):
        e = pos[a : a + _BLOCK, None, :] - pos[None, :, :]
        d2 = e[..., 0] * e[..., 0] + e[..., 1] * e[..., 1] + e[..., 2] * e[..., 2]
        d2[np.arange(d2.shape[0]), np.arange(a, a + d2.shape[0])] = np.inf
        j = np.argmin(d2, axis=1)
        best = d2[np.arange(d2.shape[0]), j]
        inside = best < cutoff * cutoff
        near[a : a + _BLOCK] = np.where(inside, np.sqrt(best), np.inf)
        partner[a : a + _BLOCK] = np.where(inside, j, -1)
    return near, partner


def fold_watched(
    drone_min: tuple[np.ndarray, np.ndarray, np.ndarray],
    pairs: np.ndarray,
    pair_min: np.ndarray,
    pair_time: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each drone's minimum ``(distance, partner, time)`` over the run, the watched pairs'
    minima folded in: a drone that never came within the cutoff still has its closest watched
    drone. Copies; the lower partner index wins a tie, as in the search."""
    best, who, when = (a.copy() for a in drone_min)
    for q in np.lexsort((pairs[:, 1], pairs[:, 0])):
        d, t = pair_min[q], pair_time[q]
        for a, b in ((pairs[q, 0], pairs[q, 1]), (pairs[q, 1], pairs[q, 0])):
            if d < best[a] or (d == best[a] and b < who[a] and t <= when[a]):
                best[a], who[a], when[a] = d, b, t
    return best, who, when
