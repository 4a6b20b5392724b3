"""A formation controller of your own: PD on the graph formation error (a worked example).

Select it in a scenario with ``controller.kind: my_controller:FormationPD`` (module
``my_controller``, class ``FormationPD``) and make the module importable; ppfc-mj imports it from
the Python path, never from the scenario file's folder::

    PYTHONPATH=examples ppfc-mj run examples/my_controller.yaml
    PYTHONPATH=examples ppfc-mj compare scenarios/paper_safe.yaml \\
        --controllers ppfc my_controller:FormationPD

The law, per control step (arrays ``(n, 3)``, one row per drone)::

    X_tilde = X - X_d,   E = H X_tilde                     the paper's graph formation error
    E_ddot_des = -kp E - kd E_dot                          PD on the formation error
    X_tilde_ddot_des = H^-1 E_ddot_des                     back to each drone (H = Lap + B)
    u = m (X_d_ddot + X_tilde_ddot_des + g e3)             thrust vector, then made flyable
    U1 = u . R e3                                          collective thrust on the body z axis
    (phi_d, theta_d) from u and psi_d;  tau = I (-kr e - kw e_dot + [0, 0, psi_d_ddot])

Gains are accelerations per unit of error (1/s^2 and 1/s), so the same numbers suit any mass and
inertia; they come from the scenario's ``controller.params`` mapping. The controller only sees
what the drones measure (:class:`~ppfc_mj.control.base.Measurement`) and where they should be
(:class:`~ppfc_mj.control.base.Desired`); the run's topology, funnel and nominal model arrive in
the :class:`~ppfc_mj.control.base.ControllerContext`. It has no compiled step, so it runs with
``controller.backend: numpy``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppfc_mj.control.base import (
    REQUIRED_TELEMETRY,
    Controller,
    ControllerContext,
    Desired,
    Measurement,
    NominalModel,
)
from ppfc_mj.control.laws.attitude import wrap_angle
from ppfc_mj.control.laws.funnel import funnel_value
from ppfc_mj.control.laws.position import desired_roll_pitch, limit_thrust_vector, virtual_input

__all__ = ["FormationPD", "PDGains"]


@dataclass(frozen=True)
class PDGains:
    """Per-axis gains, ``(3,)`` each: position (x, y, z) and attitude (roll, pitch, yaw)."""

    kp: np.ndarray  # 1/s^2: formation error -> formation-error acceleration
    kd: np.ndarray  # 1/s
    attitude_kp: np.ndarray  # 1/s^2: Euler-angle error -> angular acceleration
    attitude_kd: np.ndarray  # 1/s
    min_vertical_thrust: float  # fraction of m g (the scenario's controller.min_vertical_thrust)
    max_tilt_deg: float  # deg (controller.max_tilt_deg)


DEFAULTS = {"kp": 16.0, "kd": 8.0, "attitude_kp": 100.0, "attitude_kd": 20.0}
"""``controller.params`` keys and their defaults (a number, or ``[x, y, z]``)."""


class FormationPD(NominalModel, Controller):
    """PD formation control over ``E = H X_tilde`` with ``H^-1`` coupling (module docstring).

    :class:`~ppfc_mj.control.base.NominalModel` keeps the context's nominal model and gives
    :meth:`safe_thrust_vector`: with ``safety_filter: {kind: cbf}`` in the scenario the thrust
    vector goes through the CBF safety filter, as the shipped controllers' does."""

    # Every controller logs these five series (n, 3); a controller may add its own.
    telemetry_widths = {name: 3 for name in REQUIRED_TELEMETRY}

    def __init__(self, context: ControllerContext, params: PDGains) -> None:
        self.ctx, self.gains = context, params
        # mass (n,) kg, inertia (n, 3) kg m^2, lift g e3, the flyable thrust vector's bounds
        # min_uz (n,) N and max_tan, and the safety filter where the scenario has one:
        self.adopt(context, "inverse", params.min_vertical_thrust, params.max_tilt_deg)
        self.reset()

    @classmethod
    def params_from(cls, config: Mapping[str, Any]) -> PDGains:
        """The whole ``controller`` block (a plain dict): the gains from ``params``, the thrust
        limits from the keys every controller shares. A ``ValueError`` becomes the scenario's
        one-line error at ``controller``."""
        given = dict(config.get("params") or {})
        unknown = sorted(set(given) - set(DEFAULTS))
        if unknown:
            raise ValueError(
                f"params: unknown key '{unknown[0]}' (FormationPD takes {', '.join(DEFAULTS)})"
            )
        gains = {}
        for key, default in DEFAULTS.items():
            value = np.broadcast_to(np.asarray(given.get(key, default), dtype=float), (3,))
            if not np.all(np.isfinite(value)) or np.any(value <= 0):
                raise ValueError(f"params.{key}: every gain must be a finite number > 0")
            gains[key] = value.copy()
        return PDGains(
            **gains,
            min_vertical_thrust=float(config["min_vertical_thrust"]),
            max_tilt_deg=float(config["max_tilt_deg"]),
        )

    def reset(self) -> None:
        n = self.ctx.n_drones
        self.tel = {name: np.zeros((n, 3)) for name in self.telemetry_widths}
        self.breach = np.zeros((n, 3), dtype=bool)

    def compute(self, t: float, meas: Measurement, desired: Desired) -> np.ndarray:
        """The wrench ``[U1, tau_x, tau_y, tau_z]`` ``(n, 4)``; flags ``|E| >= rho``."""
        g, topo, funnel, tel = self.gains, self.ctx.topology, self.ctx.funnel, self.tel
        # Formation error E = H X_tilde and its rate; the funnel is only watched here.
        err = topo.coupling @ (meas.position - desired.position)
        err_dot = topo.coupling @ (meas.velocity - desired.velocity)
        rho, _, _ = funnel_value(funnel.rho0, funnel.rho_inf, funnel.decay, t)
        tel["formation_error"][:], tel["funnel"][:], tel["iota"][:] = err, rho, err / rho
        self.breach = np.abs(tel["iota"]) >= 1.0
        # PD on E, then each drone's own acceleration through H^-1.
        tracking = topo.coupling_inv @ (-g.kp * err - g.kd * err_dot)
        zero = np.zeros_like(tracking)  # no network, no disturbance estimate
        u = virtual_input(desired.accel, tracking, zero, zero, self.lift, self.mass[:, None])
        ux, uy, uz = limit_thrust_vector(u[:, 0], u[:, 1], u[:, 2], self.min_uz, self.max_tan)
        ux, uy, uz, _ = self.safe_thrust_vector(ux, uy, uz, meas)  # unchanged without a filter
        body_z = meas.rotation[:, :, 2]  # (n, 3): the measured thrust direction R e3
        u1 = ux * body_z[:, 0] + uy * body_z[:, 1] + uz * body_z[:, 2]
        # Attitude: track the roll and pitch that point the thrust along u, and the yaw reference.
        phi_d, theta_d = desired_roll_pitch(ux, uy, uz, desired.yaw)
        euler_d = np.column_stack([phi_d, theta_d, desired.yaw])
        tel["euler_desired"][:] = tel["euler_command"][:] = euler_d
        rate_d = np.column_stack([np.zeros_like(phi_d), np.zeros_like(phi_d), desired.yaw_rate])
        accel_d = np.column_stack([np.zeros_like(phi_d), np.zeros_like(phi_d), desired.yaw_accel])
        e, e_dot = wrap_angle(meas.euler - euler_d), meas.euler_rate - rate_d
        torque = self.inertia * (accel_d - g.attitude_kp * e - g.attitude_kd * e_dot)
        return np.column_stack([u1, torque])

    def commit(self, applied_wrench: np.ndarray, meas: Measurement) -> None:
        """Nothing to integrate: a PD has no state (an observer or an integrator would advance
        here, with the wrench the rotors really produced)."""

    def telemetry(self) -> Mapping[str, np.ndarray]:
        return self.tel
