"""Sliding-mode control with a boundary layer on numpy (``controller.kind: smc``).

The cascade of :class:`~ppfc_mj.control.cascade.CascadeController` with the laws of
:mod:`ppfc_mj.control.laws.sliding`: position on the formation error,
``s = E_dot + lambda E``, ``E_ddot_des = -lambda E_dot - k s - K sat(s / phi)`` (with
``smc.integral_surface``: ``s = E_dot + 2 lambda E + lambda^2 int E``, the integral advanced
in :meth:`commit`, held while the thrust vector is limited and clamped at ``integral_limit``);
attitude on the wrapped Euler-angle error with the command filter's rate and acceleration (the yaw
reference's on yaw), ``s_a = e_dot + lambda_a e``, ``alpha = Xi_d_ddot - lambda_a e_dot - k_a s_a
- K_a sat(s_a / phi_a)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ppfc_mj.control.base import CompiledController, ControllerContext, register_controller
from ppfc_mj.control.cascade import CASCADE_TELEMETRY, CascadeController
from ppfc_mj.control.cascade.controller import per_drone
from ppfc_mj.control.laws.pid import conditional_integral
from ppfc_mj.control.laws.sliding import integral_sliding_accel, sliding_mode_accel
from ppfc_mj.control.smc.params import SMCGains

__all__ = ["SMCController"]


@register_controller("smc")
class SMCController(CascadeController):
    """Sliding-mode controller for ``n`` drones.

    Args:
        context: topology, funnel (its ``rho_inf`` scales the rule's ``K`` and ``phi``),
            nominal mass and inertia, gravity, control period.
        params: :class:`SMCGains`.

    Telemetry: the cascade's, and ``sliding`` (the position surface ``s``, m/s).
    """

    telemetry_widths = {**CASCADE_TELEMETRY, "sliding": 3}

    def __init__(self, context: ControllerContext, params: SMCGains) -> None:
        n, p = context.n_drones, params
        rho_inf = np.asarray(context.funnel.rho_inf, dtype=float)
        self.params = p
        self.lam, self.k = per_drone(p.surface, n), per_drone(p.linear_gain, n)
        big_k, phi = p.switching(rho_inf)
        self.big_k, self.phi = per_drone(big_k, n), per_drone(phi, n)
        self.integral_on = p.integral_surface
        # |lambda^2 I| <= integral_limit; lambda^2 = 0 would hold I at 0
        self.integral_gain = self.lam * self.lam if p.integral_surface else 0.0 * self.lam
        self.integral_limit = per_drone(p.integral_limit, n)
        self.lam_a = per_drone(p.attitude_surface, n)
        self.k_a = per_drone(p.attitude_linear_gain, n)
        self.big_k_a = per_drone(p.attitude_switching_gain, n)
        self.phi_a = per_drone(p.attitude_boundary_layer, n)
        super().__init__(context, p.cascade)

    @classmethod
    def params_from(cls, config: Mapping[str, Any]) -> SMCGains:
        """``controller`` block -> :class:`SMCGains` (keys: ``docs/baselines.md``)."""
        return SMCGains.from_config(config)

    def reset_state(self) -> None:
        n = self.n_drones
        self.integral = np.zeros((n, 3))  # int E, m s (integral surface only)
        self.err = np.zeros((n, 3))

    def position_law(self, err: np.ndarray, err_dot: np.ndarray) -> np.ndarray:
        self.err = err
        if self.integral_on:
            e_ddot, self.tel["sliding"][:] = integral_sliding_accel(
                err, err_dot, self.integral, self.lam, self.k, self.big_k, self.phi
            )
            return e_ddot
        e_ddot, self.tel["sliding"][:] = sliding_mode_accel(err, err_dot, self.lam, self.k,
                                                            self.big_k, self.phi)  # fmt: skip
        return e_ddot

    def attitude_law(
        self, err: np.ndarray, rate: np.ndarray, rate_d: np.ndarray, accel_d: np.ndarray
    ) -> np.ndarray:
        law, _ = sliding_mode_accel(err, rate - rate_d, self.lam_a, self.k_a, self.big_k_a,
                                    self.phi_a)  # fmt: skip
        return accel_d + law

    def advance(self) -> None:
        self.integral = conditional_integral(self.integral, self.err, self.dt,
                                             self.integral_gain, self.integral_limit,
                                             self.limited)  # fmt: skip

    def gains(self) -> dict[str, dict[str, list[float]]]:
        """Per unit mass / inertia, and drone 0's equivalent linear gains outside and inside
        the layer (``E_ddot = -k lambda E - (lambda + k) E_dot`` outside, ``k + K / phi`` for
        ``k`` inside) in N/m and N s/m, N m/rad and N m s/rad, and ``K`` in N and N m."""
        m, j = self.mass[0], self.inertia[0]
        lam, k, big_k, phi = self.lam[0], self.k[0], self.big_k[0], self.phi[0]
        lam_a, k_a, big_k_a, phi_a = self.lam_a[0], self.k_a[0], self.big_k_a[0], self.phi_a[0]
        k_in, k_a_in = k + big_k / phi, k_a + big_k_a / phi_a

        def out(a: np.ndarray) -> list[float]:
            return [float(v) for v in a]

        return {
            "per_unit": {
                "surface": out(lam), "linear_gain": out(k), "switching_gain": out(big_k),
                "boundary_layer": out(phi), "attitude_surface": out(lam_a),
                "attitude_linear_gain": out(k_a), "attitude_switching_gain": out(big_k_a),
                "attitude_boundary_layer": out(phi_a),
            },
            "drone0": {
                "stiffness_N_per_m": out(m * k * lam), "damping_Ns_per_m": out(m * (lam + k)),
                "stiffness_in_layer_N_per_m": out(m * k_in * lam),
                "damping_in_layer_Ns_per_m": out(m * (lam + k_in)),
                "switching_N": out(m * big_k),
                "attitude_stiffness_Nm_per_rad": out(j * k_a * lam_a),
                "attitude_damping_Nms_per_rad": out(j * (lam_a + k_a)),
                "attitude_stiffness_in_layer_Nm_per_rad": out(j * k_a_in * lam_a),
                "attitude_damping_in_layer_Nms_per_rad": out(j * (lam_a + k_a_in)),
                "attitude_switching_Nm": out(j * big_k_a),
            },
        }  # fmt: skip

    @classmethod
    def compiled(cls) -> CompiledController:
        from ppfc_mj.control.smc.compiled import COMPILED

        return COMPILED
