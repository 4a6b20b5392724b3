"""Cascaded PID laws (``controller.kind: pid``): the position PID and the attitude P / rate PI.

Position, on the formation error ``E`` per axis, with ``I`` the integral of ``E`` (m s)::

    E_ddot_des = -kp E - kd E_dot - ki I,       |ki I| <= integral_limit

With ``E_ddot = E_ddot_des + d`` this is ``(s^3 + kd s^2 + kp s + ki) E = s d``: the integral
removes the steady error ``d / kp`` a PD leaves, and a sinusoid ``d`` of frequency ``w`` leaves
``|E| = |d| w / |ki - kd w^2 + j w (kp - w^2)|`` (:func:`pid_residual_gain`).

Anti-windup is conditional integration (:func:`conditional_integral`, PX4's vertical rule for
every axis): the position integral holds while the thrust vector is limited (cut to a flyable
tilt or vertical thrust, or changed by the safety filter), and is clamped besides; the rate
integral is clamped (rotor saturation is not seen by the controller).

Attitude, per Euler angle, with the wrapped error ``e = Xi - Xi_d``::

    rate_sp = rate_ff - angle_gain e
    alpha   = accel_ff + rate_gain (rate_sp - Xi_dot) + rate_integral I_r

(``I_r`` the integral of the rate error), so with ``rate_ff = Xi_d_dot``,
``accel_ff = Xi_d_ddot`` and no integral ``e_ddot + rate_gain e_dot + rate_gain angle_gain e =
0``: the PD of the two gains, with the command's acceleration fed forward as every other
controller here does. ``alpha`` (rad/s^2) becomes a body torque through
:func:`~ppfc_mj.control.laws.attitude.rigid_body_torque`.
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.lawkit import law, where

__all__ = ["pid_accel_demand", "conditional_integral", "attitude_rate_loop", "pid_residual_gain"]


@law
def pid_accel_demand(err, err_dot, integral, kp, kd, ki):
    """``E_ddot_des = -kp E - kd E_dot - ki I`` (m/s^2)."""
    return -((kp * err + kd * err_dot) + ki * integral)


@law
def conditional_integral(integral, value, dt, gain, limit, hold):
    """Conditional integration: ``I`` unchanged where ``hold`` (the loop is limited), else one
    forward-Euler step ``I + value dt`` clamped so that ``|gain I| <= limit``; a zero ``gain``
    holds ``I`` at 0 (no action, nothing to wind up)."""
    step = integral + value * dt
    bound = limit / where(gain > 0.0, gain, 1.0)
    clamped = where(gain > 0.0, np.minimum(np.maximum(step, -bound), bound), 0.0)
    return where(hold, integral, clamped)


@law
def attitude_rate_loop(err, rate, rate_ff, accel_ff, integral, angle_gain, rate_gain,
                       rate_integral):  # fmt: skip
    """Angle P to a rate setpoint, then the rate PI with the acceleration feed-forward:
    ``(alpha, rate_sp - rate)``, ``rate_sp = rate_ff - angle_gain e``, ``alpha = accel_ff +
    rate_gain (rate_sp - rate) + rate_integral I_r`` (rad/s^2)."""
    rate_error = (rate_ff - angle_gain * err) - rate
    return (accel_ff + rate_gain * rate_error) + rate_integral * integral, rate_error


def pid_residual_gain(
    kp: np.ndarray | float, kd: np.ndarray | float, ki: np.ndarray | float, w: float
) -> np.ndarray:
    """``|E / d|`` (s^2) of the linear position loop for a sinusoidal disturbance acceleration
    of frequency ``w`` (rad/s): ``w / |ki - kd w^2 + j w (kp - w^2)|``."""
    kp, kd, ki = (np.asarray(v, dtype=float) for v in (kp, kd, ki))
    return w / np.abs((ki - kd * w * w) + 1j * w * (kp - w * w))
