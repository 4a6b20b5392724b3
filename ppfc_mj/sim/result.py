"""The typed result of a run: preallocated arrays, one row per logged step, plus its status."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ppfc_mj.estimation.filters import ESTIMATES

if TYPE_CHECKING:
    from ppfc_mj.runspec import RunSpec
    from ppfc_mj.scenario import Scenario

__all__ = [
    "SafetyEvent",
    "RunResult",
    "PLANT_SERIES",
    "WORLD_SERIES",
    "series_shapes",
    "assemble",
    "logged_rows",
]

PLANT_SERIES: dict[str, int] = {
    "position": 3,  # m, world
    "quat_wxyz": 4,
    "velocity": 3,  # m/s, world
    "euler": 3,  # rad, ZYX
    "desired_position": 3,  # X_id, m
    "d_true_position": 3,  # m/s^2 (truth effects' force / m)
    "d_true_attitude": 3,  # rad/s^2 (T(Xi) I^-1 torque)
    "wrench": 4,  # the controller's requested [U1, tau_x, tau_y, tau_z]
    "rotor_command": 4,  # N, after mixer saturation
    "rotor_thrust": 4,  # N, actual rotor force (after limits and motor lag)
    "nearest_distance": 1,  # m, to the nearest other drone (inf: none within the cutoff)
    "nearest_partner": 1,  # which drone that is (-1: none), as a float in the log
    "d_composite_position": 3,  # m/s^2: what the nominal position model leaves (the truth's)
    "d_composite_attitude": 3,  # rad/s^2: what the nominal attitude model leaves
}
"""Series every run logs (values per drone); the world's series and the controller's telemetry
follow them."""

WORLD_SERIES: dict[str, int] = {
    "wind": 3,  # m/s, world: the wind at each drone (truth.wind)
    "downwash": 1,  # N: the downward force of the drones above (truth.downwash)
    "comm_age": 1,  # s: age of the oldest neighbour message a drone holds (communication)
}
"""Series of the world's effects, logged only in runs that have the effect
(``RunSpec.world_series``), in this order."""


def series_shapes(
    n: int, telemetry_widths: Mapping[str, int], world: Sequence[str] = (), estimated: bool = False
) -> dict[str, tuple[int, int]]:
    """Per-row shape of every logged series of a run of ``n`` drones, in log order: the plant's,
    the world series named in ``world`` (:data:`WORLD_SERIES` order), the estimator's
    (:data:`~ppfc_mj.estimation.filters.ESTIMATES`, where ``estimated``), the telemetry."""
    present = {name: w for name, w in WORLD_SERIES.items() if name in world}
    own = ESTIMATES if estimated else {}
    widths = {**PLANT_SERIES, **present, **own, **telemetry_widths}
    return {name: (n, w) for name, w in widths.items()}


@dataclass(frozen=True)
class SafetyEvent:
    """Something a safety reviewer needs to see: what, when, who."""

    kind: str  # "funnel_breach" | "contact" | "diverged" | "fault" (a rotor fault: no breach)
    time_s: float
    drones: tuple[int, ...]
    axis: str | None = None
    value: float | None = None
    detail: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "time_s": round(self.time_s, 6),
            "drones": list(self.drones),
            "axis": self.axis,
            "value": self.value,
            "detail": self.detail,
        }


@dataclass(repr=False)
class RunResult:
    """Arrays of a run (``t`` has one entry per logged sample) and how the run ended.

    Every field and series, with its shape and unit: ``docs/api.md``. A series is an attribute
    (``result.position``, ``(T, n, 3)``) and an entry of ``result.series``; derived ones are
    properties (:attr:`position_error`, :attr:`nearest`, :attr:`pair_distance`).

    ``status``: ``completed`` | ``stopped_on_breach`` | ``diverged`` | ``interrupted`` |
    ``error``. Minimum distances are tracked at the physics rate, every step, not at the log
    rate: each drone's (``drone_min_*``: the nearest neighbour search, see
    :mod:`ppfc_mj.sim.neighbours`) and each *watched* pair's (``pairs``: every pair up to 16
    drones, else each drone's 4 nearest at ``t = 0``). Memory grows like the drones: any pair's
    distance at the log rate comes from the logged positions (:meth:`distances`).
    ``spec`` is what the run was built from (platforms, offsets, topology, funnel...), so the
    analysis and the recording never rebuild the scenario; ``summary`` is filled by
    :func:`ppfc_mj.simulate` from these arrays, once.
    """

    spec: RunSpec
    t: np.ndarray
    series: dict[str, np.ndarray]
    pairs: np.ndarray  # (P, 2) watched drone pairs i < j
    min_distance: np.ndarray  # (P,) each watched pair's minimum over every physics step, m
    min_distance_time: np.ndarray  # (P,) s
    drone_min_distance: np.ndarray  # (n,) each drone's minimum to any other drone, m
    drone_min_partner: np.ndarray  # (n,) int: the other drone of that minimum (-1: none)
    drone_min_time: np.ndarray  # (n,) s
    neighbour_cutoff_m: float  # the nearest-neighbour search's cutoff (inf: every pair)
    steps: int
    status: str = "completed"
    reason: str = ""
    events: list[SafetyEvent] = field(default_factory=list)
    wall_time_s: float = 0.0
    thrust_limits: tuple[np.ndarray, np.ndarray] | None = None  # (n,), (n,) N
    summary: dict[str, Any] | None = field(default=None, repr=False)
    traceback: str = field(default="", repr=False)  # status error: where it happened

    def __getattr__(self, name: str) -> np.ndarray:
        series = self.__dict__.get("series")
        if series is not None and name in series:
            return series[name]
        raise AttributeError(name)

    def __repr__(self) -> str:
        """One line: which run, how it ended, its size and its closest approach."""
        closest = self.closest_approach() if self.steps else None
        near = ""
        if closest is not None:
            d, (i, j), when = closest
            near = f", min distance {d:.3f} m drone{i}-drone{j} at {when:.2f} s"
        span = f"{self.t[-1]:.2f} s" if len(self.t) else "0 s"
        return (
            f"<RunResult {self.scenario.name!r} {self.status}: {self.n_drones} drones, "
            f"{len(self.t)} samples over {span}{near}; series: {', '.join(self.series)}>"
        )

    @property
    def scenario(self) -> Scenario:
        return self.spec.scenario

    @property
    def position_error(self) -> np.ndarray:
        """``(T, n, 3)`` m: each drone's tracking error ``X_i - X_id`` (world frame) at every
        logged sample, the error the position MSE and the convergence time are made of."""
        return self.series["position"] - self.series["desired_position"]

    @property
    def n_drones(self) -> int:
        return self.spec.n_drones

    @property
    def partial(self) -> bool:
        return self.status != "completed"

    def distances(self, pairs: np.ndarray) -> np.ndarray:
        """``(T, len(pairs))``: the distance of drone pairs ``(i, j)`` at every logged sample,
        from the logged positions (the formula of the simulator's own distances)."""
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        pos = self.series["position"]
        d2 = np.zeros((pos.shape[0], len(pairs)))
        for c in range(3):  # one (T, P) temporary at a time
            e = pos[:, pairs[:, 0], c] - pos[:, pairs[:, 1], c]
            d2 += e * e
        return np.sqrt(d2)

    @property
    def pair_distance(self) -> np.ndarray:
        """``(T, P)``: the watched pairs' distances at the log rate (made once, on demand)."""
        if "_pair_distance" not in self.__dict__:
            self.__dict__["_pair_distance"] = self.distances(self.pairs)
        return self.__dict__["_pair_distance"]

    @property
    def nearest(self) -> np.ndarray:
        """``(T, n)``: each drone's distance to its nearest neighbour (``inf``: none within
        ``neighbour_cutoff_m``) at every logged sample."""
        return self.series["nearest_distance"][..., 0]

    @property
    def nearest_partner(self) -> np.ndarray:
        """``(T, n)`` int: which drone that is (``-1``: none)."""
        return np.nan_to_num(self.series["nearest_partner"][..., 0], nan=-1).astype(np.int64)

    def closest_approach(self) -> tuple[float, tuple[int, int], float] | None:
        """The run's minimum distance over all pairs and every physics step: ``(distance,
        (i, j) with i < j, time)``; the lowest drone index wins a tie. ``None`` below 2 drones
        or before the first step."""
        best = self.drone_min_distance
        if best.size < 2 or not np.isfinite(best).any():
            return None
        i = int(np.argmin(best))
        j = int(self.drone_min_partner[i])
        return float(best[i]), (min(i, j), max(i, j)), float(self.drone_min_time[i])


def assemble(parts: Any, backend: Any, steps: int, status: str, reason: str,
             events: list[SafetyEvent], wall: float, error: str = "") -> RunResult:  # fmt: skip
    """The :class:`RunResult` of a backend's buffers after ``steps`` steps (both engines)."""
    from ppfc_mj.sim.neighbours import fold_watched

    spec, rows = parts.spec, backend.rows
    pair_min, pair_time = backend.min_distance.copy(), backend.min_distance_time.copy()
    drone_min, partner, drone_time = fold_watched(
        backend.drone_min, backend.pairs, pair_min, pair_time
    )
    return RunResult(
        spec=spec,
        t=(np.arange(rows) * spec.timing.every_log) * spec.timing.dt,
        series=backend.series(rows),
        pairs=backend.pairs,
        min_distance=pair_min,
        min_distance_time=pair_time,
        drone_min_distance=drone_min,
        drone_min_partner=partner,
        drone_min_time=drone_time,
        neighbour_cutoff_m=parts.watch.cutoff,
        steps=steps,
        status=status,
        reason=reason,
        events=events,
        wall_time_s=wall,
        thrust_limits=(parts.scene.thrust_min.copy(), parts.scene.thrust_max.copy()),
        traceback=error,
    )


def logged_rows(spec: RunSpec, backend: Any) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The rows a backend has logged so far, during a run: ``(t, series)``, the times (s) and
    views of its buffers (no copy; read them before the next step overwrites nothing: rows
    once written stay as they are). What :func:`assemble` puts in the result, as it fills."""
    rows = backend.rows
    return (np.arange(rows) * spec.timing.every_log) * spec.timing.dt, backend.series(rows)
