"""What a run's recording holds for its formation size, and which parts its first look shows.

Every formation is laid out so that each plot stays readable, from 4 to hundreds of drones
(:func:`plan_recording`; the blueprint itself: :mod:`ppfc_mj.record.blueprint`):

- distances: the distance view shows the ``SHOWN_PAIRS`` closest pairs (by their minimum over
  the run, the run's closest pair first), each in its own colour, with the safety line
  ``/distance/safety`` and the run's minimum ``/distance/minimum``. Every logged pair stays in
  the file.
- funnels: one tab per ``FUNNEL_GROUP`` drones (a 2 x 2 grid), the tab of the closest pair
  open.
- details (observers, networks, attitude, rotors, eps, U1): the ``DETAIL_DRONES`` drones that
  matter most (:attr:`RecordingPlan.focus`): the leader, the two drones of the closest approach,
  then the largest max ``|E| / rho``.

Small formations (``n <= FULL_PAIRS_MAX_DRONES``) are recorded in full: every pair
``/distance/drone{i}-drone{j}`` and funnels for every drone. Larger ones would drown the file
and the viewer in ``n (n - 1) / 2`` distance series (32,640 at 256 drones), so there:

- the pairs logged are the run's watched pairs (each drone's ``WATCHED_PER_DRONE`` nearest
  drones at ``t = 0``, :mod:`ppfc_mj.sim.neighbours`) and each drone's closest approach over the
  run (found every physics step), so the run's closest pair is always in and at most
  ``(WATCHED_PER_DRONE + 1) x n`` pairs are. Their distances come from the logged positions.
- ``/distance/nearest`` has each drone's distance to its nearest neighbour (over all pairs, at the
  logging rate, from the simulator's search): the distance view shows it with the safety line
  and the run's minimum.
- the funnels show ``PLOTTED_DRONES_LARGE`` drones, chosen like the focus drones. Every drone's
  series are in the file all the same.

:func:`RecordingPlan.describe` puts the rule, with its numbers, in ``/run/status``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ppfc_mj.control.base import REQUIRED_TELEMETRY  # every controller logs these
from ppfc_mj.estimation.filters import ESTIMATES
from ppfc_mj.sim.neighbours import ALL_PAIRS_MAX_DRONES, WATCHED_PER_DRONE
from ppfc_mj.sim.result import PLANT_SERIES, WORLD_SERIES, RunResult

__all__ = [
    "TIMELINE",
    "NEAR_FACTOR",
    "FULL_PAIRS_MAX_DRONES",
    "PLOTTED_DRONES_LARGE",
    "SHOWN_PAIRS",
    "FUNNEL_GROUP",
    "DETAIL_DRONES",
    "NEAREST_PATH",
    "ESTIMATE_PARTS",
    "estimate_parts",
    "RecordingPlan",
    "plan_recording",
    "drone_path",
    "pair_path",
    "pair_name",
]

TIMELINE = "sim_time"
NEAR_FACTOR = 1.5  # a safety sphere turns orange below NEAR_FACTOR * safety distance
FULL_PAIRS_MAX_DRONES = ALL_PAIRS_MAX_DRONES  # up to this many: every pair, every drone plotted
PLOTTED_DRONES_LARGE = 8  # larger formations: drones with funnel plots in the blueprint
SHOWN_PAIRS = 6  # the distance view's closest pairs (every pair of 4 drones)
FUNNEL_GROUP = 4  # drones per funnel tab (a 2 x 2 grid)
DETAIL_DRONES = 4  # drones in the detail tabs (observers, networks, attitude, ...)
NEAREST_PATH = "/distance/nearest"


SHOWN_SERIES = ("eps", "d_hat_position", "d_hat_attitude", "network_position", "network_attitude")
"""Telemetry of the paper's controller that has its own views, where a controller logs it."""


def extra_series(result: RunResult) -> list[str]:
    """A controller's own telemetry (a PID's ``integral``, an SMC's ``sliding``...), logged under
    ``/telemetry/<name>/drone{i}``: every series that is neither the plant's, the world's nor the
    above."""
    known = {*PLANT_SERIES, *WORLD_SERIES, *ESTIMATES, *REQUIRED_TELEMETRY, *SHOWN_SERIES}
    return [name for name in result.series if name not in known]


def world_series(result: RunResult) -> list[str]:
    """The world's truth the run logged (wind, downwash, message age: ``WORLD_SERIES``), under
    ``/truth/<name>/drone{i}``."""
    return [name for name in WORLD_SERIES if name in result.series]


ESTIMATE_PARTS = (("position", "position", 1.0), ("velocity", "velocity", 1.0),
                  ("attitude", "euler", 180.0 / np.pi))  # fmt: skip
"""The estimator's views: (part, the truth's series, scale: attitude in degrees)."""


def estimate_parts(result: RunResult) -> tuple[tuple[str, str, float], ...]:
    """The parts the recording shows estimate beside truth for (none without an estimator),
    under ``/estimate/<part>/drone{i}/<axis>``."""
    return ESTIMATE_PARTS if "estimate_position" in result.series else ()


def drone_path(i: int) -> str:
    return f"/world/drone{i}"


def pair_path(i: int, j: int) -> str:
    return f"/distance/drone{i}-drone{j}"


def pair_name(i: int, j: int) -> str:
    """The short name of a pair in legends: ``0-1``."""
    return f"{i}-{j}"


@dataclass(frozen=True)
class RecordingPlan:
    """Which pairs and drones the recording and its blueprint show (see the module docstring)."""

    n_drones: int
    n_pairs: int  # every pair of the formation
    pairs: np.ndarray  # (P, 2) the logged drone pairs i < j, ascending
    distances: np.ndarray  # (T, P) their distances at the log rate
    nearest: np.ndarray  # (T, n) nearest-neighbour distance (NaN: none within the cutoff)
    plotted: tuple[int, ...]  # drones with funnel plots in the default blueprint, ascending
    focus: tuple[int, ...] = ()  # drones of the detail tabs, ascending
    pair_minimum: np.ndarray | None = None  # (P,) each logged pair's minimum over the run, m
    shown_pairs: tuple[int, ...] = ()  # rows of ``pairs`` in the distance view, closest first

    @property
    def large(self) -> bool:
        return self.n_drones > FULL_PAIRS_MAX_DRONES

    def funnel_groups(self) -> list[tuple[int, ...]]:
        """The plotted drones in tabs of at most ``FUNNEL_GROUP``."""
        p = self.plotted
        return [p[k : k + FUNNEL_GROUP] for k in range(0, len(p), FUNNEL_GROUP)]

    def describe(self) -> list[str]:
        """Markdown lines for ``/run/status``: what the recording holds and the views show."""
        lines = []
        if self.shown_pairs and not self.large and len(self.shown_pairs) < len(self.pairs):
            lines.append(
                f"- the distance view shows the {len(self.shown_pairs)} closest of the "
                f"{len(self.pairs)} pairs; every pair is recorded under `/distance`"
            )
        if self.focus and len(self.focus) < self.n_drones:
            shown = ", ".join(f"drone{i}" for i in self.focus)
            lines.append(
                f"- the detail tabs show {shown} (the leader, the closest pair, then the "
                "largest max |E|/rho); every drone's series are recorded"
            )
        if not self.large:
            return lines
        shown = ", ".join(f"drone{i}" for i in self.plotted)
        return [
            f"- recording: {len(self.pairs)} of {self.n_pairs} drone pairs under "
            f"`/distance/drone{{i}}-drone{{j}}` (a large formation, more than "
            f"{FULL_PAIRS_MAX_DRONES} drones): each drone's {WATCHED_PER_DRONE} nearest drones "
            f"at t = 0 and each drone's closest approach over the run; `{NEAREST_PATH}` has "
            f"every drone's nearest-neighbour distance",
            f"- funnels show {shown} (the leader, the closest pair, then the largest "
            f"max |E|/rho); every drone's series are recorded",
            *lines,
        ]


def plan_recording(result: RunResult, summary: dict[str, Any]) -> RecordingPlan:
    """The pairs to log and the drones to plot for ``result`` (the rule: module docstring)."""
    n = result.n_drones
    n_pairs, watched = n * (n - 1) // 2, np.asarray(result.pairs, dtype=np.int64).reshape(-1, 2)
    nearest = np.where(np.isfinite(result.nearest), result.nearest, np.nan)
    order = _by_importance(result, summary)
    focus = tuple(sorted(order[:DETAIL_DRONES]))
    if n <= FULL_PAIRS_MAX_DRONES:  # the watched pairs are every pair
        pairs, distances, plotted = watched, result.pair_distance, tuple(range(n))
        minimum = np.asarray(result.min_distance, dtype=float)  # every physics step
    else:
        partner = np.asarray(result.drone_min_partner, dtype=np.int64)
        own = np.flatnonzero(partner >= 0)
        closest = np.stack([np.minimum(own, partner[own]), np.maximum(own, partner[own])], 1)
        pairs = np.unique(np.concatenate([watched, closest]), axis=0)
        distances, plotted = result.distances(pairs), tuple(sorted(order[:PLOTTED_DRONES_LARGE]))
        minimum = _column_minimum(distances)  # the log rate
    shown = _closest_pairs(pairs, minimum, summary.get("min_distance_pair"))
    return RecordingPlan(n, n_pairs, pairs, distances, nearest, plotted, focus, minimum, shown)


def _column_minimum(values: np.ndarray) -> np.ndarray:
    finite = np.where(np.isfinite(values), values, np.inf)
    return finite.min(axis=0) if len(finite) else np.full(values.shape[1], np.inf)


def _closest_pairs(pairs: np.ndarray, minimum: np.ndarray, first: Any) -> tuple[int, ...]:
    """Rows of the ``SHOWN_PAIRS`` pairs with the smallest minimum, the run's closest first."""
    if len(pairs) == 0 or len(minimum) != len(pairs):
        return ()
    key = np.where(np.isfinite(minimum), minimum, np.inf)
    order = np.lexsort((np.arange(len(pairs)), key)).tolist()
    if first is not None:
        hit = np.flatnonzero((pairs[:, 0] == min(first)) & (pairs[:, 1] == max(first)))
        if hit.size:
            order.remove(int(hit[0]))
            order.insert(0, int(hit[0]))
    return tuple(order[:SHOWN_PAIRS])


def _by_importance(result: RunResult, summary: dict[str, Any]) -> list[int]:
    """Every drone once: the leader, the closest pair's drones, then the largest max |E|/rho."""
    order = [0, *(summary.get("min_distance_pair") or ())]
    iota = np.abs(np.asarray(result.iota, dtype=float))
    worst = np.nan_to_num(iota.max(axis=(0, 2)), nan=np.inf) if iota.size else np.zeros(0)
    order += np.argsort(-worst, kind="stable").tolist()
    order += list(range(result.n_drones))
    chosen: list[int] = []
    for i in order:
        if 0 <= int(i) < result.n_drones and int(i) not in chosen:
            chosen.append(int(i))
    return chosen
