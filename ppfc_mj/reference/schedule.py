"""Formation reconfiguration (``formation_schedule``): time-varying offsets and drones that leave.

A schedule changes the desired states ``X_id = X_Ld + h_i`` over time; it depends on time only,
so the closed loop samples it in blocks like the reference (``Inputs.motion``): for every step
and drone the *motion* ``(dX, dV, dA)`` added to the slot of the static offsets (nine values).

- An offset change at ``t0`` over ``T`` seconds moves ``h_i`` from its previous value ``h_a``
  to ``h_b`` along the minimum-jerk profile (Flash and Hogan 1985)::

      s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5,   tau = (t - t0) / T in [0, 1]
      h = h_a + s (h_b - h_a),  h_dot = s' (h_b - h_a) / T,  h_ddot = s'' (h_b - h_a) / T^2

  velocity and acceleration start and end at zero, and both enter ``V_id``, ``A_id`` (the
  controller's feed-forward), so the formation error contains only the tracking lag.
- A drone that leaves at ``t0`` (``hold`` or ``land``) goes from its moving slot ``S(t)`` to a
  fixed point ``P`` (the slot's position at ``t0 + T``; for ``land`` at height 0) as
  ``X_id = S + s (P - S)``, with ``V_id = (1 - s) S_dot + (s' / T) (P - S)`` and
  ``A_id = (1 - s) S_ddot - 2 (s' / T) S_dot + (s'' / T^2) (P - S)``; it stays at ``P``.

The funnel is *kept* across a switch: it bounds the formation error ``E = H (X - X_d)``
relative to the moving desired states, and is not restarted. A schedule needs the fixed
formation heading (``reference.formation_heading: fixed``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ppfc_mj.lawkit import law
from ppfc_mj.reference.heading import formation_slot

__all__ = ["min_jerk", "scheduled_slot", "OffsetChange", "Departure", "FormationSchedule"]


def min_jerk(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``s, ds/dtau, d2s/dtau2`` of the minimum-jerk profile, ``tau`` clipped to ``[0, 1]``."""
    u = np.clip(tau, 0.0, 1.0)
    s = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
    ds = 30.0 * u * u * (1.0 - u) ** 2
    dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
    return s, ds, dds


@law
def scheduled_slot(ref, h, motion):
    """:func:`~ppfc_mj.reference.heading.formation_slot` of the static offset ``h`` plus the
    schedule's ``motion`` (nine values: position, velocity, acceleration; zeros without a
    schedule)."""
    x = formation_slot(ref, h)
    return (
        x[0] + motion[..., 0], x[1] + motion[..., 1], x[2] + motion[..., 2],
        x[3] + motion[..., 3], x[4] + motion[..., 4], x[5] + motion[..., 5],
        x[6] + motion[..., 6], x[7] + motion[..., 7], x[8] + motion[..., 8],
    )  # fmt: skip


@dataclass(frozen=True)
class OffsetChange:
    """From ``time`` on, over ``duration`` s, every drone's offset goes to ``offsets`` (n, 3)."""

    time: float
    duration: float
    offsets: np.ndarray


@dataclass(frozen=True)
class Departure:
    """Drone ``drone`` leaves at ``time`` (``hold``: stays where its slot is at ``time +
    duration``; ``land``: at that point on the ground, height 0)."""

    time: float
    duration: float
    drone: int
    mode: str


@dataclass(frozen=True)
class FormationSchedule:
    """The static offsets ``(n, 3)`` and what changes them, sorted by time."""

    offsets: np.ndarray
    changes: tuple[OffsetChange, ...] = ()
    departures: tuple[Departure, ...] = ()

    def offset_motion(self, t: np.ndarray) -> np.ndarray:
        """``(T, n, 9)``: ``h(t) - h_0`` and its two derivatives at the times ``t``."""
        n = len(self.offsets)
        out = np.zeros((t.size, n, 9))
        start = self.offsets
        for c in self.changes:
            s, ds, dds = min_jerk((t - c.time) / c.duration)
            step = c.offsets - start
            out[:, :, 0:3] += s[:, None, None] * step
            out[:, :, 3:6] += (ds / c.duration)[:, None, None] * step
            out[:, :, 6:9] += (dds / c.duration**2)[:, None, None] * step
            start = c.offsets
        return out

    def motion(self, t: np.ndarray, slot_at, out: np.ndarray) -> None:
        """Fill ``out`` ``(T, n, 9)`` with the motion at the times ``t``; ``slot_at(t)`` gives
        the static offsets' slots ``(T, n, 9)`` there (``x, v, a`` of each drone)."""
        out[...] = self.offset_motion(t)
        if not self.departures:
            return
        slots = slot_at(t) + out  # the scheduled slots S, S_dot, S_ddot
        for d in self.departures:
            end = np.array([d.time + d.duration])
            p = (slot_at(end) + self.offset_motion(end))[0, d.drone, 0:3].copy()
            if d.mode == "land":
                p[2] = 0.0
            s, ds, dds = min_jerk((t - d.time) / d.duration)
            s, ds, dds = s[:, None], (ds / d.duration)[:, None], (dds / d.duration**2)[:, None]
            x, v, a = (slots[:, d.drone, k : k + 3] for k in (0, 3, 6))
            gap = p - x
            out[:, d.drone, 0:3] += s * gap
            out[:, d.drone, 3:6] += -s * v + ds * gap
            out[:, d.drone, 6:9] += -s * a - 2.0 * ds * v + dds * gap
