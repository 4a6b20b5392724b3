"""Cascaded PID on numpy (``controller.kind: pid``): PX4's and gym-pybullet-drones' structure.

Position PID with conditional integration on the formation error, the cascade of
:class:`~ppfc_mj.control.cascade.CascadeController` (thrust vector, ``controller.thrust_mapping``,
roll/pitch command and its filter, the optional observer), then per Euler angle an angle P to a
rate setpoint and a rate PI with the acceleration feed-forward (:mod:`ppfc_mj.control.laws.pid`),
and the rigid-body torque. The feed-forwards are the yaw reference's rate and acceleration on
yaw and the command filter's on roll and pitch. Both integrals advance in :meth:`commit`
(forward Euler over the control period: the integral ``compute`` uses holds the errors up to
the previous step), on both backends; the position integral holds while the thrust vector is
limited, the rate integral is clamped.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ppfc_mj.control.base import CompiledController, ControllerContext, register_controller
from ppfc_mj.control.cascade import CASCADE_TELEMETRY, CascadeController
from ppfc_mj.control.cascade.controller import per_drone
from ppfc_mj.control.laws.pid import attitude_rate_loop, conditional_integral, pid_accel_demand
from ppfc_mj.control.pid.params import PIDGains

__all__ = ["PIDController"]


@register_controller("pid")
class PIDController(CascadeController):
    """Cascaded PID for ``n`` drones.

    Args:
        context: topology, funnel, nominal mass and inertia, gravity, control period.
        params: :class:`PIDGains` (from the rule where the scenario gives ``null``).

    Telemetry: the cascade's, ``integral`` (``I``, the clamped integral of ``E``, m s) and
    ``thrust_limited`` (1 where the thrust vector was cut this step, the integrals held; the
    same on every axis).
    """

    telemetry_widths = {**CASCADE_TELEMETRY, "integral": 3, "thrust_limited": 3}

    def __init__(self, context: ControllerContext, params: PIDGains) -> None:
        n, p = context.n_drones, params
        self.params = p
        self.kp, self.kd, self.ki = per_drone(p.kp, n), per_drone(p.kd, n), per_drone(p.ki, n)
        self.integral_limit = per_drone(p.integral_limit, n)
        self.angle_gain, self.rate_gain = per_drone(p.angle_gain, n), per_drone(p.rate_gain, n)
        self.rate_integral = per_drone(p.rate_integral, n)
        self.rate_integral_limit = per_drone(p.rate_integral_limit, n)
        super().__init__(context, p.cascade)

    @classmethod
    def params_from(cls, config: Mapping[str, Any]) -> PIDGains:
        """``controller`` block -> :class:`PIDGains` (keys: ``docs/baselines.md``)."""
        return PIDGains.from_config(config)

    def reset_state(self) -> None:
        n = self.n_drones
        self.integral = self.tel["integral"]  # I, m s (the telemetry is the state)
        self.integral[:] = 0.0
        self.rate_state = np.zeros((n, 3))  # I_r, rad
        self.err = np.zeros((n, 3))
        self.rate_error = np.zeros((n, 3))

    def position_law(self, err: np.ndarray, err_dot: np.ndarray) -> np.ndarray:
        self.err = err
        return pid_accel_demand(err, err_dot, self.integral, self.kp, self.kd, self.ki)

    def attitude_law(
        self, err: np.ndarray, rate: np.ndarray, rate_d: np.ndarray, accel_d: np.ndarray
    ) -> np.ndarray:
        alpha, self.rate_error = attitude_rate_loop(err, rate, rate_d, accel_d, self.rate_state,
                                                    self.angle_gain, self.rate_gain,
                                                    self.rate_integral)  # fmt: skip
        return alpha

    def advance(self) -> None:
        hold = self.limited
        self.integral[:] = conditional_integral(self.integral, self.err, self.dt, self.ki,
                                                self.integral_limit, hold)  # fmt: skip
        self.rate_state = conditional_integral(self.rate_state, self.rate_error, self.dt,
                                               self.rate_integral, self.rate_integral_limit,
                                               False)  # fmt: skip

    def gains(self) -> dict[str, dict[str, list[float]]]:
        """Per unit mass / inertia, and drone 0's in N/m, N s/m, N/(m s), N m/rad, N m s/rad."""
        m, j = self.mass[0], self.inertia[0]
        rate_gain, angle_gain = self.rate_gain[0], self.angle_gain[0]

        def out(a: np.ndarray) -> list[float]:
            return [float(v) for v in a]

        return {
            "per_unit": {
                "kp": out(self.kp[0]), "kd": out(self.kd[0]), "ki": out(self.ki[0]),
                "integral_limit": out(self.integral_limit[0]), "angle_gain": out(angle_gain),
                "rate_gain": out(rate_gain), "rate_integral": out(self.rate_integral[0]),
            },
            "drone0": {
                "kp_N_per_m": out(m * self.kp[0]), "kd_Ns_per_m": out(m * self.kd[0]),
                "ki_N_per_ms": out(m * self.ki[0]),
                "integral_limit_N": out(m * self.integral_limit[0]),
                "attitude_stiffness_Nm_per_rad": out(j * rate_gain * angle_gain),
                "attitude_damping_Nms_per_rad": out(j * rate_gain),
                "rate_integral_Nm_per_rad": out(j * self.rate_integral[0]),
            },
        }  # fmt: skip

    @classmethod
    def compiled(cls) -> CompiledController:
        from ppfc_mj.control.pid.compiled import COMPILED

        return COMPILED
