"""Nonlinear disturbance observer (paper: NDO for the position and the attitude subsystem).

For a second-order channel ``q_ddot = a_model + D`` (``a_model`` the known part: control input
plus known dynamics plus the network's estimate), the observer is::

    D_hat  = K_o (q_dot - xi)
    xi_dot = a_model + D_hat

so that ``D_hat_dot = K_o (D - D_hat)``: first-order tracking of the composite disturbance with
time constant ``1 / K_o``. The paper calls ``K_o`` ``L_iX`` / ``L_iXi`` (250); it is named
``gain`` here because the paper's ``L`` also means the graph Laplacian and the network scaling.

Discretization (control period ``dt``): ``xi`` advances by explicit Euler and the estimate uses
the pole-matched gain ``K_d = (1 - exp(-K_o dt)) / dt`` (:func:`discrete_gain`). With the
plant's velocity sampled every ``dt`` the estimation error then obeys
``e_{k+1} = exp(-K_o dt) e_k``, the continuous observer's pole, unbiased for a constant
disturbance and stable for every ``K_o dt`` (plain Euler with ``K_o`` diverges beyond
``K_o dt = 2``; integrating the observer's own ODE exactly would bias the estimate by
``K_o dt / (1 - exp(-K_o dt))``, 13 % at the paper's ``K_o dt = 0.25``). ``K_d`` is ``0.885 K_o``
at 1 kHz.

The known parts of the two channels (:func:`thrust_accel`, :func:`torque_accel`) are what the
rotors really produced, as the drone's motor telemetry reports it.
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.lawkit import law

__all__ = [
    "discrete_gain",
    "observer_estimate",
    "observer_advance",
    "thrust_accel",
    "torque_accel",
    "DisturbanceObserver",
]


@law
def discrete_gain(gain, dt):
    """The pole-matched discrete observer gain ``(1 - exp(-K_o dt)) / dt`` (module docstring)."""
    return -np.expm1(-gain * dt) / dt


@law
def observer_estimate(gain, rate, xi):
    """Paper NDO: ``D_hat = K_o (q_dot - xi)``."""
    return gain * (rate - xi)


@law
def observer_advance(xi, a_model, d_hat, dt):
    """Paper NDO: ``xi += dt (a_model + D_hat)`` (explicit Euler)."""
    return xi + dt * (a_model + d_hat)


@law
def thrust_accel(u1, thrust_axis, mass, fall, network_out):
    """Position channel's known acceleration: ``U1 (R e3) / m + f1 + nn`` per axis, with
    ``thrust_axis`` the axis' entry of ``R e3`` and ``fall = g`` on z (else 0)."""
    return (u1 * thrust_axis / mass - fall) + network_out


@law
def torque_accel(torque, inertia, f2, network_out):
    """Attitude channel's known acceleration: ``B u_r + f2 + nn`` per axis, ``B = 1 / I``."""
    return torque / inertia + f2 + network_out


class DisturbanceObserver:
    """Vectorized NDO for ``n`` drones x 3 axes.

    Args:
        gain: observer gain ``K_o`` (1/s), scalar or ``(n, 3)``.
        rate0: the measured rate ``q_dot(0)``, ``(n, 3)``; ``xi(0) = q_dot(0)`` so ``D_hat(0) = 0``.
        enabled: ``False`` makes :meth:`estimate` return zeros (ablation).
        dt: the period the observer is sampled at; the estimate then uses
            :func:`discrete_gain` (``None``: ``gain`` as given, for continuous-time studies).
    """

    def __init__(
        self,
        gain: float | np.ndarray,
        rate0: np.ndarray,
        enabled: bool = True,
        dt: float | None = None,
    ) -> None:
        k = np.broadcast_to(np.asarray(gain, dtype=float), rate0.shape)
        self.gain = (k if dt is None else discrete_gain(k, dt)).copy()
        self.enabled = enabled
        self.xi = np.array(rate0, dtype=float)
        self.d_hat = np.zeros_like(self.xi)

    def estimate(self, rate: np.ndarray) -> np.ndarray:
        """``D_hat`` for the current measured rate; zeros when disabled."""
        if self.enabled:
            self.d_hat[...] = observer_estimate(self.gain, rate, self.xi)
        return self.d_hat

    def update(self, a_model: np.ndarray, dt: float) -> None:
        """Advance ``xi`` by ``dt`` with ``xi_dot = a_model + D_hat``."""
        if self.enabled:
            self.xi[...] = observer_advance(self.xi, a_model, self.d_hat, dt)
