"""Scale: the all-pairs minimum from the neighbour search against brute force at every physics
step, the run's memory and time estimate, and what an internal error leaves behind."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ppfc_mj
from ppfc_mj.analysis.metrics import summarize
from ppfc_mj.api import build_checked
from ppfc_mj.sim.loop import run
from ppfc_mj.sim.neighbours import uses_grid

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


class BruteForce:
    """Every pair's distance at every physics step (the probe of ``sim.loop.run``): each
    drone's minimum, its partner and the time, by the simulator's time rule."""

    def __init__(self, n: int, dt: float) -> None:
        self.ii, self.jj = np.triu_indices(n, 1)
        self.best, self.who, self.when = np.full(n, np.inf), np.full(n, -1), np.zeros(n)
        self.dt = dt

    def __call__(self, k: int, data) -> None:
        pos = data.qpos.reshape(-1, 7)[:, :3]
        e = pos[self.ii] - pos[self.jj]
        d = np.sqrt(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1] + e[:, 2] * e[:, 2])
        n = len(self.best)
        full = np.full((n, n), np.inf)
        full[self.ii, self.jj] = full[self.jj, self.ii] = d
        partner = np.argmin(full, axis=1)  # ties: the lower index
        near = full[np.arange(n), partner]
        t = 0.0 if k == 0 else (k - 1) * self.dt + self.dt
        closer = near < self.best
        self.best[closer], self.who[closer], self.when[closer] = near[closer], partner[closer], t


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_the_minimum_distance_is_the_brute_force_minimum_over_every_step(backend):
    """64 drones started off their slots (jitter), so neighbours come and go: the cell-list
    search (numba) and the blocks (numpy) find exactly what every pair at every step gives."""
    scenario = ppfc_mj.load_scenario(
        SCENARIOS / "grid_64.yaml",
        ["formation.jitter=0.3", "duration=0.4", f"controller.backend={backend}"],
    )
    spec = build_checked(scenario)
    assert uses_grid(spec.n_drones)
    brute = BruteForce(spec.n_drones, spec.timing.dt)
    result = run(spec, on_step=brute)
    assert result.status == "completed"
    np.testing.assert_array_equal(result.drone_min_distance, brute.best)
    np.testing.assert_array_equal(result.drone_min_partner, brute.who)
    np.testing.assert_array_equal(result.drone_min_time, brute.when)
    s = summarize(result)
    i = int(np.argmin(brute.best))
    j = int(brute.who[i])
    assert s["min_distance_m"] == brute.best.min()
    assert s["min_distance_pair"] == [min(i, j), max(i, j)]
    assert s["min_distance_time_s"] == brute.when[i]
    assert result.neighbour_cutoff_m < np.inf and s["neighbour_cutoff_m"] == pytest.approx(
        result.neighbour_cutoff_m
    )
    # Each drone's nearest neighbour at the log rate, from every pair of the logged positions.
    pos = result.position
    every = np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1)
    every += np.diag(np.full(spec.n_drones, np.inf))
    np.testing.assert_allclose(result.nearest, every.min(axis=2), rtol=0, atol=1e-12)
    assert np.array_equal(result.nearest_partner, every.argmin(axis=2))
