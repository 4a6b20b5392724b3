"""Wind and turbulence, acting through the airspeed: scenario key ``truth.wind``.

The wind at drone ``i`` is ``mean + turbulence_i(t) + gusts(t)`` (m/s, world frame):

- ``mean``: constant.
- ``turbulence``: Dryden, low-altitude MIL-HDBK-1797 / MIL-F-8785C form, sampled exactly
  (:mod:`ppfc_mj.world.dryden`). ``u`` lies along the horizontal direction of the mean wind
  (world x when the mean is zero or vertical), ``v`` horizontal and perpendicular to it (``u``
  turned +90 deg about z), ``w`` vertical (up). One field sampled at every drone: drones ``i`` and
  ``j`` get turbulence correlated by ``exp(-d_ij / L_c)`` per component (``L_c`` = ``L_u, L_v,
  L_w``), ``d_ij`` their distance at t = 0: a simplification, the correlation stays that of the
  initial geometry however the formation moves.
- ``gusts``: 1-cosine, ``amplitude / 2 (1 - cos(2 pi (t - time) / duration))`` inside
  ``[time, time + duration]``, zero outside, the same at every drone.

It depends on time only and is sampled in blocks like the other time-only inputs
(:class:`~ppfc_mj.sim.parts.Inputs`). The force (world frame) comes from the airspeed
``v_a = X_dot - wind``::

    F = -m (linear_drag + quadratic_drag |v_a|) v_a                      (:func:`airspeed_drag`)

and *replaces* the still-air linear drag ``-m truth.linear_drag X_dot`` (the angular drag
stays): with ``truth.wind`` given, :class:`~ppfc_mj.world.effects.drag.LinearDrag` applies no
force.

:func:`add_airspeed_drag` is the kernel's loop of the wind's part of ``Plant.apply_truth``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ppfc_mj.lawkit import compiled_part, law
from ppfc_mj.world.dryden import FT, H_MAX_FT, DrydenField, low_altitude_scales
from ppfc_mj.world.effects.base import RunFacts, TruthEffect, truth_effect

__all__ = ["Wind", "airspeed_drag", "add_airspeed_drag", "gust_profile", "WIND_STREAM"]

WIND_STREAM = 0x57494E44
"""Second word of the turbulence generator's seed, ``default_rng([seed, WIND_STREAM])``: its own
stream, so the sensor noise (``default_rng(seed)``) of a run does not change with the wind."""


@law
def airspeed_drag(k_lin, k_quad, vx, vy, vz, wx, wy, wz):
    """The drag force of the airspeed ``v_a = v - w``: ``-(k_lin + k_quad |v_a|) v_a`` (N, per
    component), ``k_lin = m linear_drag`` (kg/s), ``k_quad = m quadratic_drag`` (kg/m)."""
    ax, ay, az = vx - wx, vy - wy, vz - wz
    k = -(k_lin + k_quad * np.sqrt(ax * ax + ay * ay + az * az))
    return k * ax, k * ay, k * az


@compiled_part
def add_airspeed_drag(k, vel, wind_row, wind, force_world):
    """The wind's part of ``Plant.apply_truth`` for the kernel: ``wind`` ``(n, 3)`` the wind at
    each drone from this step's row ``wind_row`` (``(m, 3)``, ``m``: 1 or ``n``), and the drag of
    the airspeed ``vel - wind`` (``k`` ``(n, 2)`` each drone's ``[k_lin, k_quad]``) added to
    ``force_world``."""
    for i in range(vel.shape[0]):
        wind[i, :] = wind_row[i if wind_row.shape[0] > 1 else 0]
        drag = airspeed_drag(k[i, 0], k[i, 1], vel[i, 0], vel[i, 1], vel[i, 2],
                             wind[i, 0], wind[i, 1], wind[i, 2])  # fmt: skip
        for c in range(3):
            force_world[i, c] = force_world[i, c] + drag[c]


def gust_profile(t: np.ndarray, time: float, duration: float) -> np.ndarray:
    """The 1-cosine shape, 0 outside ``[time, time + duration]``, 1 at ``time + duration/2``."""
    t = np.asarray(t, dtype=float)
    phase = (t - time) / duration
    inside = (phase >= 0.0) & (phase <= 1.0)
    return np.where(inside, 0.5 * (1.0 - np.cos(2.0 * np.pi * phase)), 0.0)


def wind_axes(mean: Sequence[float]) -> np.ndarray:
    """``(3, 3)`` rows ``u, v, w`` in the world frame: ``u`` along the horizontal mean wind
    (world x when it has no horizontal part), ``v`` = ``u`` turned +90 deg about z, ``w`` = z."""
    mx, my = float(mean[0]), float(mean[1])
    heading = np.arctan2(my, mx) if (mx != 0.0 or my != 0.0) else 0.0
    c, s = np.cos(heading), np.sin(heading)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


@truth_effect("wind")
class Wind(TruthEffect):
    """The wind of ``truth.wind`` at the drones (see the module docstring).

    Attributes:
        mean: ``(3,)`` m/s. axes: ``(3, 3)`` rows ``u, v, w`` in the world frame.
        field: the turbulence (:class:`~ppfc_mj.world.dryden.DrydenField`), or ``None``.
        gusts: ``(g, 5)`` rows ``[time, duration, ax, ay, az]``.
        drag: ``(n, 2)`` per drone ``[m linear_drag, m quadratic_drag]``.
    """

    def __init__(self, config: dict, mass: np.ndarray, facts: RunFacts) -> None:
        mass = np.asarray(mass, dtype=float).reshape(-1)
        self.n = mass.size
        self.mean = np.asarray(config.get("mean", (0.0, 0.0, 0.0)), dtype=float).reshape(3)
        self.axes = wind_axes(self.mean)
        self.drag = np.column_stack(
            [mass * config.get("linear_drag", 0.01), mass * config.get("quadratic_drag", 0.01)]
        )
        gusts = config.get("gusts") or ()
        self.gusts = np.array(
            [[g["time"], g["duration"], *g["amplitude"]] for g in gusts], dtype=float
        ).reshape(-1, 5)
        self.dt = float(facts.dt)
        self.field = None
        turb = config.get("turbulence")
        if turb is not None:
            positions = np.asarray(facts.positions, dtype=float).reshape(self.n, 3)
            altitude = turb.get("altitude")
            altitude = float(positions[:, 2].mean()) if altitude is None else float(altitude)
            if altitude > H_MAX_FT * FT:
                raise ValueError(
                    f"altitude {altitude:g} m is above the {H_MAX_FT * FT:g} m "
                    f"({H_MAX_FT:g} ft) of the low-altitude Dryden model"
                )
            sigma, length = low_altitude_scales(altitude, turb.get("intensity"), turb.get("sigma"))
            speed = turb.get("airspeed")
            speed = max(float(np.linalg.norm(self.mean)), 1.0) if speed is None else float(speed)
            self.altitude, self.sigma, self.length, self.airspeed = altitude, sigma, length, speed
            seed = [int(facts.seed), WIND_STREAM]
            self.field = DrydenField(sigma, length, speed, self.dt, positions, seed, self.axes)

    @classmethod
    def from_truth(cls, truth: dict, mass: np.ndarray, inertia: np.ndarray) -> Wind | None:
        if truth.get("wind") is None:
            return None
        raise ValueError("truth.wind needs the run's facts (timestep, seed, initial positions)")

    @classmethod
    def from_run(
        cls, truth: dict, mass: np.ndarray, inertia: np.ndarray, facts: RunFacts
    ) -> Wind | None:
        config = truth.get("wind")
        return None if config is None else cls(config, mass, facts)

    def airspeed_drag(self) -> np.ndarray:
        return self.drag

    @property
    def width(self) -> int:
        """Rows of the wind table per time: ``n`` with turbulence, else 1."""
        return self.n if self.field is not None else 1

    def wind(self, t: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """``(T, width, 3)`` world wind at the times ``t``, m/s; ``t`` on the run's step grid
        and consecutive (the turbulence is a sampled process)."""
        t = np.asarray(t, dtype=float).reshape(-1)
        if out is None:
            out = np.empty((t.size, self.width, 3))
        out[...] = self.mean
        if self.field is not None and t.size:
            k = np.rint(t / self.dt).astype(np.int64)
            if not np.array_equal(k, k[0] + np.arange(t.size)):
                raise ValueError("turbulence is sampled at consecutive steps of the run only")
            out += self.field.sample(int(k[0]), t.size)  # (T, n, 3), world frame
        for time, duration, *amplitude in self.gusts:
            out += gust_profile(t, time, duration)[:, None, None] * np.asarray(amplitude)
        return out
