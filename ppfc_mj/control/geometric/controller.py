"""Lee, Leok and McClamroch's geometric SE(3) controller on numpy, with the graph formation
error of every ppfc-mj controller.

One control step (all arrays ``(n, 3)``; laws of :mod:`ppfc_mj.control.laws.geometric`)::

    X_tilde = X - X_d,  E = H X_tilde,  rho(t), iota = E / rho        formation error, funnel
    X_tilde_ddot_des = H^-1 (-kx E - kv E_dot)                       position law (coupling)
    u = m (X_d_ddot + X_tilde_ddot_des - D_hat + g e3), limited      thrust vector F_des
    f = u_z / (R e3)_z, u . R e3 (Lee's) or |u|                     controller.thrust_mapping
    (u_c, u_c_dot, u_c_ddot) = command filter of u                   (PPF's command filter)
    R_d = [b1 b2 b3] of (u_c, psi_d), Omega_d, Omega_d_dot analytic  desired attitude
    Omega = W(phi, theta) Xi_dot                                     measured body rates
    M = -k_R e_R - k_Omega e_Omega + Omega x J Omega
        - J (Omega^ R^T R_d Omega_d - R^T R_d Omega_d_dot)           attitude law
    wrench = [f, M] (n, 4)

Why the filter (``docs/baselines.md, geometric``): Lee's attitude law needs ``Omega_d`` and
``Omega_d_dot``, the derivatives of ``R_d``; the command filter gives the thrust vector's first
two derivatives from which they follow exactly (:func:`desired_frame`), so the attitude loop
tracks ``R_d`` with its full feedforward, as in Lee et al. The yaw's derivatives come from the
reference. Without that feedforward (``Omega_d`` from the yaw rate only, ``Omega_d_dot = 0``)
the rule's gains give an unstable x loop. ``D_hat`` is the PPF controller's position
disturbance observer where ``geometric.observer`` is on (else 0). With
``controller.coupling: distributed`` ``E`` and ``X_tilde_ddot_des`` are each drone's own, from
what it received
(:class:`~ppfc_mj.control.laws.coupling.FormationCoupling`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ppfc_mj.control.base import (
    CompiledController,
    Controller,
    ControllerContext,
    Desired,
    Measurement,
    NominalModel,
    register_controller,
)
from ppfc_mj.control.geometric.params import GeometricGains
from ppfc_mj.control.laws.attitude import euler_rates_to_body
from ppfc_mj.control.laws.cascade import cascade_thrust
from ppfc_mj.control.laws.command_filter import CommandFilter, stability_limit
from ppfc_mj.control.laws.funnel import funnel_value
from ppfc_mj.control.laws.geometric import (
    body_columns,
    command_frame,
    desired_frame,
    formation_pd,
    geometric_moment,
)
from ppfc_mj.control.laws.observer import DisturbanceObserver, thrust_accel
from ppfc_mj.control.laws.position import limit_thrust_vector, virtual_input
from ppfc_mj.rotation import rotation_to_euler

__all__ = ["GeometricController", "GeometricGains", "TELEMETRY"]

TELEMETRY = (
    "formation_error",  # E, m
    "funnel",  # rho, m
    "iota",  # E / rho (unclamped)
    "euler_desired",  # ZYX angles of R_d (of the filtered thrust vector): what M tracks, rad
    "euler_command",  # ZYX angles of R_d of the unfiltered thrust vector, rad
    "attitude_error",  # e_R = 1/2 (R_d^T R - R^T R_d)^vee (sin of the error angle), -
)
"""Telemetry series, ``(n, 3)`` each."""


def _euler_of(frame: tuple) -> np.ndarray:
    """ZYX Euler angles ``(n, 3)`` of ``R = [b1 b2 b3]`` given by its columns."""
    b1, b2, b3 = frame
    return np.stack(rotation_to_euler(b1[0], b1[1], b1[2], b2[2], b3[2]), axis=1)


@register_controller("geometric")
class GeometricController(NominalModel, Controller):
    """Lee et al.'s geometric tracking controller for ``n`` drones on the formation error.

    Args:
        context: topology, funnel, nominal mass ``(n,)`` and inertia ``(n, 3)``, gravity and
            control period.
        params: gains per unit mass and inertia, filter and thrust limits
            (:class:`GeometricGains`).
    """

    telemetry_widths = {name: 3 for name in TELEMETRY}

    def __init__(self, context: ControllerContext, params: GeometricGains) -> None:
        n, self.params = context.n_drones, params
        self.adopt(context, params.coupling, params.min_vertical_thrust, params.max_tilt_deg)
        self.kx, self.kv, self.kr, self.komega = (
            np.broadcast_to(np.asarray(getattr(params, k), dtype=float), (n, 3)).copy()
            for k in ("kx", "kv", "kr", "komega")
        )
        limit = stability_limit(params.filter_damping)
        if params.filter_frequency * self.dt >= limit:
            raise ValueError(
                f"command filter wn*dt = {params.filter_frequency * self.dt:.3g} must be "
                f"< {limit:.3g} (raise the control rate or lower the natural frequency)"
            )
        self.reset()

    @classmethod
    def params_from(cls, config: Mapping[str, Any]) -> GeometricGains:
        """``controller`` block -> :class:`GeometricGains` (``controller.geometric``; ``None``
        gains from the rule, ``docs/baselines.md, geometric``)."""
        return GeometricGains.from_config(config)

    def gains(self) -> dict[str, list[float]]:
        """The gains in use: per unit mass / inertia (``kx`` 1/s^2, ``kv`` 1/s, ``kr`` 1/s^2,
        ``komega`` 1/s) and for drone 0 in physical units (``k_x`` N/m, ``k_v`` N s/m, ``k_R``
        N m/rad, ``k_Omega`` N m s/rad)."""
        m, j = self.mass[0], self.inertia[0]
        return {
            "kx": self.kx[0].tolist(),
            "kv": self.kv[0].tolist(),
            "kr": self.kr[0].tolist(),
            "komega": self.komega[0].tolist(),
            "k_x_N_per_m": (m * self.kx[0]).tolist(),
            "k_v_Ns_per_m": (m * self.kv[0]).tolist(),
            "k_R_Nm_per_rad": (j * self.kr[0]).tolist(),
            "k_Omega_Nms_per_rad": (j * self.komega[0]).tolist(),
        }

    def reset(self) -> None:
        n = self.n_drones
        self.cmd_filter: CommandFilter | None = None  # starts at rest on the first command
        self.tel = {name: np.zeros((n, 3)) for name in TELEMETRY}
        self.breach = np.zeros((n, 3), dtype=bool)
        self.coupled_accel = np.zeros((n, 3))  # X_tilde_ddot_des, what the drones send as a_i
        self.observer: DisturbanceObserver | None = None  # starts on the first measurement

    def compute(self, t: float, meas: Measurement, desired: Desired) -> np.ndarray:
        """Wrench ``[f, M_x, M_y, M_z]`` ``(n, 4)``; sets :attr:`breach` where
        ``|E| >= rho`` (a safety event for the caller; the law does not use the funnel)."""
        tel, p = self.tel, self.params
        # Formation error, funnel diagnostic, position law.
        err, err_dot = self.formation.errors(
            meas.position - desired.position, meas.velocity - desired.velocity, meas.received
        )
        rho = funnel_value(self.funnel.rho0, self.funnel.rho_inf, self.funnel.decay, t)[0]
        tel["formation_error"][:], tel["funnel"][:] = err, rho
        tel["iota"][:] = err / rho
        self.breach = np.abs(tel["iota"]) >= 1.0
        accel = self.formation.accel(formation_pd(err, err_dot, self.kx, self.kv), meas.received)
        self.coupled_accel = accel
        if self.observer is None:  # xi(0) = v(0), D_hat(0) = 0
            self.observer = DisturbanceObserver(p.observer_gain, meas.velocity, p.observer,
                                                self.dt)  # fmt: skip
        d_hat = self.observer.estimate(meas.velocity)
        u = virtual_input(desired.accel, accel, 0.0, d_hat, self.lift, self.mass[:, None])
        limited = limit_thrust_vector(*u.T, self.min_uz, self.max_tan)
        flyable = np.stack(self.safe_thrust_vector(*limited, meas)[:3], axis=1)
        r = body_columns(meas.rotation)
        thrust = cascade_thrust(*flyable.T, *r[2], p.thrust_code)
        # Desired attitude of the filtered thrust direction, with its rates.
        if self.cmd_filter is None:
            self.cmd_filter = CommandFilter(flyable, p.filter_frequency, p.filter_damping,
                                            self.dt)  # fmt: skip
        cf = self.cmd_filter
        cf.update(flyable)
        frame, omega_d, omega_d_dot = desired_frame(
            tuple(cf.value.T), tuple(cf.rate.T), tuple(cf.accel.T),
            desired.yaw, desired.yaw_rate, desired.yaw_accel,
        )  # fmt: skip
        tel["euler_desired"][:] = _euler_of(frame)
        tel["euler_command"][:] = _euler_of(command_frame(tuple(flyable.T), desired.yaw))
        # Attitude law.
        omega = euler_rates_to_body(*meas.euler[:, :2].T, *meas.euler_rate.T)
        moment, e_r, _ = geometric_moment(
            r, frame, omega, omega_d, omega_d_dot,
            tuple(self.inertia.T), tuple(self.kr.T), tuple(self.komega.T),
        )  # fmt: skip
        tel["attitude_error"][:] = np.stack(e_r, axis=1)
        return np.column_stack([thrust, *moment])

    def commit(self, applied_wrench: np.ndarray, meas: Measurement) -> None:
        """The observer advances with the thrust the rotors produced along the measured ``R
        e3`` (the law itself has no state)."""
        accel = thrust_accel(applied_wrench[:, :1], meas.rotation[:, :, 2], self.mass[:, None],
                             self.lift, 0.0)  # fmt: skip
        self.observer.update(accel, self.dt)

    def telemetry(self) -> Mapping[str, np.ndarray]:
        return dict(self.tel)

    @classmethod
    def compiled(cls) -> CompiledController:
        from ppfc_mj.control.geometric.compiled import COMPILED

        return COMPILED
