"""Sliding-mode laws with a boundary layer (``controller.kind: smc``).

Per axis, for an error ``x`` (the formation error ``E``, or a wrapped Euler-angle error ``e``)::

    s = x_dot + lambda x
    x_ddot_des = -lambda x_dot - k s - K sat(s / phi)         sat = clip to [-1, 1]

so that, with ``x_ddot = x_ddot_des + d``, ``s_dot = -k s - K sat(s / phi) + d``. The attitude
law adds the reference's Euler-angle acceleration as a feedforward.

Reaching: outside the layer (``|s| > phi``) and with ``|d| <= D < K + k phi``, ``|s|`` obeys
``d|s|/dt <= -k |s| - (K - D)`` and enters the layer within (:func:`reaching_time_bound`)::

    t_reach <= (1 / k) ln((k |s0| + K - D) / (k phi + K - D))

Chattering: inside the layer the law is linear, ``s_dot = -(k + K / phi) s + d``, and continuous
(no switching), so there is no chattering of the control at all; the price is a residual
``|s| <= D / (k + K / phi)`` (< ``phi`` whenever ``D < K + k phi``), hence ``|x| <= D / (lambda
(k + K / phi))`` at steady state (:func:`layer_residual`).
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.lawkit import law

__all__ = [
    "saturation",
    "sliding_mode_accel",
    "integral_sliding_accel",
    "reaching_time_bound",
    "layer_residual",
]


@law
def saturation(x):
    """``sat(x)``: ``x`` clipped to ``[-1, 1]``."""
    return np.minimum(np.maximum(x, -1.0), 1.0)


@law
def sliding_mode_accel(err, err_dot, lam, k, big_k, phi):
    """``(x_ddot_des, s)``: ``s = x_dot + lambda x`` and
    ``x_ddot_des = -lambda x_dot - k s - K sat(s / phi)``."""
    s = err_dot + lam * err
    return -((lam * err_dot + k * s) + big_k * saturation(s / phi)), s


@law
def integral_sliding_accel(err, err_dot, integral, lam, k, big_k, phi):
    """Integral surface: ``(x_ddot_des, s)`` with ``s = x_dot + 2 lambda x + lambda^2 I``
    (``I`` the integral of ``x``) and ``x_ddot_des = -2 lambda x_dot - lambda^2 x - k s - K
    sat(s / phi)``, so that ``s_dot = -k s - K sat(s / phi) + d`` as for the plain surface; on
    ``s = 0``, ``(p + lambda)^2 X = 0``: a constant ``d`` leaves no steady error."""
    s = (err_dot + 2.0 * lam * err) + lam * lam * integral
    feedback = (2.0 * lam * err_dot + lam * lam * err) + k * s
    return -(feedback + big_k * saturation(s / phi)), s


def reaching_time_bound(
    s0: np.ndarray | float,
    k: np.ndarray | float,
    big_k: np.ndarray | float,
    phi: np.ndarray | float,
    d: np.ndarray | float,
) -> np.ndarray:
    """Upper bound (s) on the time ``|s|`` takes from ``|s0| > phi`` into the layer ``|s| <=
    phi`` under a disturbance ``|d| <= D`` (``D < K + k phi``; ``inf`` where it is not)."""
    s0, k, big_k, phi, d = (np.asarray(v, dtype=float) for v in (s0, k, big_k, phi, d))
    margin = k * phi + big_k - d
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.log((k * np.abs(s0) + big_k - d) / margin) / k
    return np.where(margin > 0, np.maximum(t, 0.0), np.inf)


def layer_residual(
    k: np.ndarray | float, big_k: np.ndarray | float, phi: np.ndarray | float, d: np.ndarray | float
) -> np.ndarray:
    """Steady ``|s|`` inside the layer under a constant disturbance ``d``: ``d / (k + K/phi)``."""
    return np.abs(np.asarray(d, dtype=float)) / (np.asarray(k) + np.asarray(big_k) / phi)
