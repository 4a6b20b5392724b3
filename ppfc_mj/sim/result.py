"""The typed result of a run: preallocated arrays, one row per logged step, plus its status."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ppfc_mj.build import RunSpec
    from ppfc_mj.scenario import Scenario

__all__ = ["SafetyEvent", "RunResult", "PLANT_SERIES", "series_shapes"]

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
}
"""Series every run logs (values per drone); the controller's telemetry follows them."""


def series_shapes(n: int, telemetry_widths: Mapping[str, int]) -> dict[str, tuple[int, int]]:
    """Per-row shape of every logged series of a run of ``n`` drones, in log order."""
    return {name: (n, w) for name, w in {**PLANT_SERIES, **telemetry_widths}.items()}


@dataclass(frozen=True)
class SafetyEvent:
    """Something a safety reviewer needs to see: what, when, who."""

    kind: str  # "funnel_breach" | "contact" | "diverged"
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


@dataclass
class RunResult:
    """Arrays of a run (``t`` has one entry per logged sample) and how the run ended.

    ``status``: ``completed`` | ``stopped_on_breach`` | ``diverged`` | ``interrupted``.
    The minimum distances are tracked at the physics rate, every step, not at the log rate.
    ``spec`` is what the run was built from (platforms, offsets, topology, funnel...), so the
    analysis and the recording never rebuild the scenario; ``summary`` is filled by
    :func:`ppfc_mj.simulate` from these arrays, once.
    """

    spec: RunSpec
    t: np.ndarray
    series: dict[str, np.ndarray]
    pairs: np.ndarray  # (P, 2) drone index pairs i < j
    pair_distance: np.ndarray  # (T, P) at the log rate
    min_distance: np.ndarray  # (P,) over every physics step
    min_distance_time: np.ndarray  # (P,) s
    steps: int
    status: str = "completed"
    reason: str = ""
    events: list[SafetyEvent] = field(default_factory=list)
    wall_time_s: float = 0.0
    thrust_limits: tuple[np.ndarray, np.ndarray] | None = None  # (n,), (n,) N
    summary: dict[str, Any] | None = field(default=None, repr=False)

    def __getattr__(self, name: str) -> np.ndarray:
        series = self.__dict__.get("series")
        if series is not None and name in series:
            return series[name]
        raise AttributeError(name)

    @property
    def scenario(self) -> Scenario:
        return self.spec.scenario

    @property
    def n_drones(self) -> int:
        return self.spec.n_drones

    @property
    def partial(self) -> bool:
        return self.status != "completed"
