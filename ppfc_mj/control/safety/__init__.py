"""The collision-avoidance safety filter (``safety_filter.kind: cbf``): its parameters, its
buffers and its numpy step.

Every shipped controller turns its desired acceleration into a flyable thrust vector ``u``
(``virtual_input``, then ``limit_thrust_vector``) before it takes the collective thrust and the
attitude from it. With the filter on, that ``u`` goes through :func:`filter_drone
<ppfc_mj.control.laws.barrier.filter_drone>` first, drone by drone: the smallest change of
the commanded acceleration that keeps every braking-distance barrier of the drone (its
neighbours within range, the obstacles) non-negative, within the thrust limits where it can
(``docs/safety_filter.md``). The filter is decentralised: drone ``i`` solves its own QP from its
measured state and its neighbours' measured positions and velocities, which it is assumed to
know (communication or relative sensing; the run hands it the measurement of every drone).

:class:`SafetyFilter` is the numpy step (one call per drone of the same law the compiled step
calls, :mod:`ppfc_mj.control.safety.compiled`); :meth:`SafetyFilter.shapes` and
:meth:`SafetyFilter.fill` put the same buffers into a controller's compiled layout.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import numpy as np

from ppfc_mj.control.laws.barrier import ROW, filter_drone

__all__ = ["SafetyParams", "SafetyFilter", "SAFETY_SERIES", "SAFETY_FIELDS", "N_PAR"]

SAFETY_SERIES = (
    "filter_correction",  # |a - a_nom|, m/s^2 (0: the filter did not act)
    "filter_active",  # barrier rows active at the optimum
    "barrier_min",  # smallest barrier value h among the drone's rows, m/s (NaN: none in range)
    "filter_status",  # 0 solved, 1 thrust limits dropped (infeasible), 2 most critical row only
    "filter_source",  # what the active row of largest multiplier is: drone j, -2-k obstacle k, -1
)
"""Series a filtered run logs, ``(n, 1)`` each (the controller's telemetry)."""
SAFETY_FIELDS = ("SAFE_PAR", "SAFE_DRONES", "SAFE_OBSTACLES", "SAFE_ROWS", "SAFE_LAM",
                 "SAFE_WORK", *(name.upper() for name in SAFETY_SERIES))  # fmt: skip
"""The float fields a compiled controller layout holds for the filter, consecutive and in this
order (the compiled step finds them from the first, ``SAFE_PAR``)."""
N_PAR = 9  # gamma, D_s, range, floor, D_obstacle, neighbours, actuator rows, g, on
_ACTUATOR_ROWS = 10  # vertical floor, 8 tilt faces, vertical cap
_WORK = 24


@dataclass(frozen=True)
class SafetyParams:
    """The filter's parameters, built from ``safety_filter`` and ``obstacles``.

    Attributes:
        gamma: class-K gain of ``h_dot >= -gamma h^3`` (s/m^2).
        distance: ``D_s``, the centre distance a pair keeps, m.
        obstacle_distance: the distance a drone's centre keeps from an obstacle's surface, m.
        range: pairs and obstacles nearer than this get a row, m.
        max_neighbours: at most this many pair rows per drone (those of smallest ``h``).
        floor: ``d - D_s`` is floored here in the barrier, m.
        actuator_limits: add the thrust-limit rows.
        brake: ``(n,)`` each drone's braking acceleration ``alpha_i``, m/s^2.
        thrust_max: ``(n,)`` the sum of each drone's rotor maxima, N (inf: ideal rotors).
        obstacles: ``(k, 6)`` ``[kind (0 sphere, 1 cylinder), cx, cy, cz, radius,
            half_height]``, m.
    """

    gamma: float
    distance: float
    obstacle_distance: float
    range: float
    max_neighbours: int
    floor: float
    actuator_limits: bool
    brake: np.ndarray
    thrust_max: np.ndarray
    obstacles: np.ndarray

    @property
    def capacity(self) -> int:
        """Rows of a drone's QP at most."""
        return self.max_neighbours + len(self.obstacles) + _ACTUATOR_ROWS


class SafetyFilter:
    """The filter's buffers for ``n`` drones and its numpy step.

    Args:
        params: the filter's parameters; ``None`` gives the buffers of a run without the
            filter (the compiled layouts always hold them; ``on`` is then 0).
        mass: ``(n,)`` nominal masses, kg; min_uz ``(n,)`` N and max_tan: the controller's
            thrust-vector bounds; gravity: m/s^2.
    """

    def __init__(
        self,
        params: SafetyParams | None,
        mass: np.ndarray,
        min_uz: np.ndarray,
        max_tan: float,
        gravity: float,
    ) -> None:
        n = len(mass)
        self.params, self.n = params, n
        self.mass, self.min_uz, self.max_tan = np.asarray(mass, float), min_uz, float(max_tan)
        p = params
        self.par = np.zeros(N_PAR)
        self.drones = np.zeros((n, 2))
        self.obstacles = np.zeros((0, 6)) if p is None else np.asarray(p.obstacles, float)
        self.rows = np.zeros((1 if p is None else p.capacity, ROW))
        if p is not None:
            self.par[:] = [p.gamma, p.distance, p.range, p.floor, p.obstacle_distance,
                           p.max_neighbours, float(p.actuator_limits), gravity, 1.0]  # fmt: skip
            self.drones[:, 0], self.drones[:, 1] = p.brake, p.thrust_max
        self.lam = np.zeros(len(self.rows))
        self.work = np.zeros(_WORK)
        self.tel = tuple(np.zeros((n, 1)) for _ in SAFETY_SERIES)
        self.tel[2][:] = np.nan

    @property
    def on(self) -> bool:
        return self.params is not None

    def apply(
        self, ux: np.ndarray, uy: np.ndarray, uz: np.ndarray, position: np.ndarray,
        velocity: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
        """The change ``(du_x, du_y, du_z)`` ``(n,)`` each (N) of the flyable thrust vectors
        ``u``, from the measured positions and velocities ``(n, 3)``; the telemetry updated."""
        du = np.zeros((3, self.n))
        for i in range(self.n):
            du[:, i] = filter_drone(
                i, float(ux[i]), float(uy[i]), float(uz[i]), self.mass[i], self.min_uz[i],
                self.max_tan, position, velocity, self.par, self.drones, self.obstacles,
                self.rows, self.lam, self.work, self.tel,
            )  # fmt: skip
        return du[0], du[1], du[2]

    def telemetry(self) -> Mapping[str, np.ndarray]:
        """The filter's series of the last step, ``(n, 1)`` each."""
        return dict(zip(SAFETY_SERIES, self.tel, strict=True))

    def shapes(self, fields: Any) -> dict[IntEnum, tuple[int, ...]]:
        """The shapes of the filter's fields (:data:`SAFETY_FIELDS`) of a compiled layout
        whose float fields are ``fields``."""
        n = self.n
        sizes = [(N_PAR,), (n, 2), self.obstacles.shape, self.rows.shape, self.lam.shape,
                 (_WORK,), *((n, 1) for _ in SAFETY_SERIES)]  # fmt: skip
        return {fields[name]: shape for name, shape in zip(SAFETY_FIELDS, sizes, strict=True)}

    def fill(self, layout: Any, fields: Any) -> None:
        """Copy the parameters into a compiled layout (its fields from :meth:`shapes`)."""
        values = {"SAFE_PAR": self.par, "SAFE_DRONES": self.drones,
                  "SAFE_OBSTACLES": self.obstacles, "BARRIER_MIN": np.nan}  # fmt: skip
        for name, value in values.items():
            layout.fv(fields[name])[...] = value
