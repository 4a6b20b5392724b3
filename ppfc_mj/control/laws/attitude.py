"""Attitude law: desired Euler angles -> body torques (paper: ``u_ir``).

With ``e = Xi - Xi_d`` and ``S_a = Ka1 e + e_dot`` the law asks for the Euler-angle acceleration
(:func:`attitude_accel`)::

    a = Xi_d_ddot - f2 - nn - D_hat - Ka1 e_dot - beta tanh(S_a / o) - Ka2 S_a

Two attitude models turn it into a body torque (``controller.attitude_model``):

- ``paper`` (default): the paper's control-oriented model ``Xi_ddot = B u_r + f2``, so
  ``u_r = I a`` (:func:`attitude_torque`) with ``f2`` the gyroscopic coupling in Euler rates.
  A body torque does not produce that Euler-angle acceleration away from level attitude (no
  ``T(Xi)^-1``, no ``omega x J omega``); the attitude observer absorbs the difference.
- ``rigid_body``: the rigid body MuJoCo integrates. With ``omega = W(Xi) Xi_dot``
  (``W = T^-1``), ``omega_dot = W Xi_ddot + W_dot Xi_dot`` and Euler's equation,
  ``tau = J (W a + W_dot Xi_dot) + omega x J omega`` (:func:`rigid_body_torque`, ``f2 = 0``):
  exact for the rigid body, singular only where the Euler angles are (``cos theta = 0``).
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.lawkit import law
from ppfc_mj.rotation import body_to_euler_rates

__all__ = [
    "gyroscopic",
    "wrap_angle",
    "attitude_accel",
    "attitude_torque",
    "euler_rates_to_body",
    "body_rate_drift",
    "rigid_body_torque",
    "rigid_body_euler_accel",
    "gyroscopic_terms",
    "attitude_error",
]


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
def attitude_accel(err, err_dot, accel_d, f2, network_out, d_hat, ka1, ka2, beta, width):
    """The Euler-angle acceleration the attitude law asks for, and ``S_a``, per axis."""
    s_a = ka1 * err + err_dot
    accel = (
        accel_d - f2 - network_out - d_hat - ka1 * err_dot - beta * np.tanh(s_a / width) - ka2 * s_a
    )
    return accel, s_a


@law
def attitude_torque(err, err_dot, accel_d, f2, network_out, d_hat, inertia, ka1, ka2, beta, width):
    """Paper ``u_ir = I a`` (N m, body axes) and ``S_a``, per axis."""
    accel, s_a = attitude_accel(err, err_dot, accel_d, f2, network_out, d_hat, ka1, ka2, beta,
                                width)  # fmt: skip
    return inertia * accel, s_a


@law
def euler_rates_to_body(phi, theta, d_phi, d_theta, d_psi):
    """``omega = W(phi, theta) Xi_dot`` with ``W = T^-1 = [[1, 0, -s_theta],
    [0, c_phi, s_phi c_theta], [0, -s_phi, c_phi c_theta]]``."""
    sp, cp, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    return d_phi - st * d_psi, cp * d_theta + sp * ct * d_psi, -sp * d_theta + cp * ct * d_psi


@law
def body_rate_drift(phi, theta, d_phi, d_theta, d_psi):
    """``W_dot Xi_dot``, the part of ``omega_dot = W Xi_ddot + W_dot Xi_dot`` from the rates."""
    sp, cp, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    return (
        -ct * d_theta * d_psi,
        -sp * d_phi * d_theta + (cp * ct * d_phi - sp * st * d_theta) * d_psi,
        -cp * d_phi * d_theta - (sp * ct * d_phi + cp * st * d_theta) * d_psi,
    )


@law
def rigid_body_torque(a0, a1, a2, phi, theta, d_phi, d_theta, d_psi, ix, iy, iz):
    """Body torque that gives the Euler-angle acceleration ``a`` to a rigid body with principal
    inertias ``(ix, iy, iz)``: ``J (W a + W_dot Xi_dot) + omega x J omega``."""
    p, q, r = euler_rates_to_body(phi, theta, d_phi, d_theta, d_psi)
    w0, w1, w2 = euler_rates_to_body(phi, theta, a0, a1, a2)  # W a
    c0, c1, c2 = body_rate_drift(phi, theta, d_phi, d_theta, d_psi)
    return (
        ix * (w0 + c0) + (q * (iz * r) - r * (iy * q)),
        iy * (w1 + c1) + (r * (ix * p) - p * (iz * r)),
        iz * (w2 + c2) + (p * (iy * q) - q * (ix * p)),
    )


@law
def rigid_body_euler_accel(t0, t1, t2, phi, theta, d_phi, d_theta, d_psi, ix, iy, iz):
    """Euler-angle acceleration the body torque ``tau`` gives a rigid body,
    ``T (J^-1 (tau - omega x J omega) - W_dot Xi_dot)``: the inverse of
    :func:`rigid_body_torque`."""
    p, q, r = euler_rates_to_body(phi, theta, d_phi, d_theta, d_psi)
    c0, c1, c2 = body_rate_drift(phi, theta, d_phi, d_theta, d_psi)
    w0 = (t0 - (q * (iz * r) - r * (iy * q))) / ix - c0
    w1 = (t1 - (r * (ix * p) - p * (iz * r))) / iy - c1
    w2 = (t2 - (p * (iy * q) - q * (ix * p))) / iz - c2
    return body_to_euler_rates(phi, theta, w0, w1, w2)


def gyroscopic_terms(euler_rate: np.ndarray, inertia: np.ndarray) -> np.ndarray:
    """:func:`gyroscopic` for ``(n, 3)`` Euler rates and inertias -> ``(n, 3)``."""
    return np.stack(
        gyroscopic(*(euler_rate[:, k] for k in range(3)), *(inertia[:, k] for k in range(3))),
        axis=1,
    )


def attitude_error(euler: np.ndarray, euler_d: np.ndarray) -> np.ndarray:
    """``e = Xi - Xi_d`` with every angle difference wrapped to ``[-pi, pi)``."""
    return wrap_angle(euler - euler_d)
