"""Attitude law: desired Euler angles -> body torques (paper: ``u_ir``).

With ``e = Xi - Xi_d`` and ``S_a = Ka1 e + e_dot``::

    u_r = I (Xi_d_ddot - f2 - nn - D_hat - Ka1 e_dot - beta tanh(S_a / o) - Ka2 S_a)

``f2`` is the control-oriented model's known part (gyroscopic coupling in Euler rates).
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.lawkit import law

__all__ = ["gyroscopic", "wrap_angle", "attitude_torque", "gyroscopic_terms", "attitude_error"]


@law
def gyroscopic(p, q, r, ix, iy, iz):
    """Paper's ``f2`` (rad/s^2) from Euler rates ``(p, q, r)`` and principal inertias::

    [q r (Iy - Iz) / Ix, p r (Iz - Ix) / Iy, p q (Ix - Iy) / Iz]
    """
    return q * r * (iy - iz) / ix, p * r * (iz - ix) / iy, p * q * (ix - iy) / iz


@law
def wrap_angle(x):
    """``x`` wrapped to ``[-pi, pi)``."""
    return np.mod(x + np.pi, 2.0 * np.pi) - np.pi


@law
def attitude_torque(err, err_dot, accel_d, f2, network_out, d_hat, inertia, ka1, ka2, beta, width):
    """Paper ``u_ir`` (N m, body axes) and ``S_a``, per axis."""
    s_a = ka1 * err + err_dot
    accel = (
        accel_d - f2 - network_out - d_hat - ka1 * err_dot - beta * np.tanh(s_a / width) - ka2 * s_a
    )
    return inertia * accel, s_a


def gyroscopic_terms(euler_rate: np.ndarray, inertia: np.ndarray) -> np.ndarray:
    """:func:`gyroscopic` for ``(n, 3)`` Euler rates and inertias -> ``(n, 3)``."""
    return np.stack(
        gyroscopic(*(euler_rate[:, k] for k in range(3)), *(inertia[:, k] for k in range(3))),
        axis=1,
    )


def attitude_error(euler: np.ndarray, euler_d: np.ndarray) -> np.ndarray:
    """``e = Xi - Xi_d`` with every angle difference wrapped to ``[-pi, pi)``."""
    return wrap_angle(euler - euler_d)
