"""Second-order command filter for the desired attitude and its derivatives.

The attitude law needs ``Xi_d_dot`` and ``Xi_d_ddot`` of the desired roll and pitch, which the
position law produces only as values. The filter::

    x1_dot = x2
    x2_dot = wn^2 (u - x1) - 2 zeta wn x2

gives ``(x1, x2, x2_dot)`` as the filtered command and its first two derivatives. It is advanced
with semi-implicit Euler, stable for ``wn dt < 2 (sqrt(1 + zeta^2) - zeta)`` (0.83 for
``zeta = 1``; checked, and capped at 1).
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.lawkit import law

__all__ = ["filter_step", "stability_limit", "CommandFilter"]


@law
def filter_step(value, rate, command, wn, zeta, dt):
    """One semi-implicit Euler step; returns the new ``(value, rate, accel)``."""
    accel = wn * wn * (command - value) - 2.0 * zeta * wn * rate
    rate = rate + dt * accel
    return value + dt * rate, rate, accel


def stability_limit(damping: float) -> float:
    """Largest ``wn * dt`` (exclusive) for which the semi-implicit scheme is stable (max 1)."""
    return float(min(1.0, 2.0 * (np.sqrt(1.0 + damping**2) - damping)))


class CommandFilter:
    """Vectorized command filter over any array shape.

    Args:
        initial: the command at ``t = 0`` (the filter starts at rest on it).
        natural_frequency: ``wn`` in rad/s.
        damping: ``zeta`` (1 = critically damped).
        dt: step in s.
    """

    def __init__(
        self, initial: np.ndarray, natural_frequency: float, damping: float, dt: float
    ) -> None:
        limit = stability_limit(damping)
        if natural_frequency * dt >= limit:
            raise ValueError(
                f"command filter wn*dt = {natural_frequency * dt:.3g} must be < {limit:.3g} "
                "for a stable filter (raise the control rate or lower the natural frequency)"
            )
        self.wn = float(natural_frequency)
        self.zeta = float(damping)
        self.dt = float(dt)
        self.value = np.array(initial, dtype=float)
        self.rate = np.zeros_like(self.value)
        self.accel = np.zeros_like(self.value)

    def update(self, command: np.ndarray) -> None:
        """Advance one step towards ``command``; ``value``, ``rate``, ``accel`` are updated."""
        self.value, self.rate, self.accel = filter_step(
            self.value, self.rate, command, self.wn, self.zeta, self.dt
        )
