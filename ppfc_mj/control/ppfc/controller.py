"""The PPF / NDO / RBFNN controller on numpy: one call computes every drone's wrench.

One control step (all arrays ``(n, 3)`` unless noted)::

    X_tilde = X - X_d,  E = H X_tilde                         formation error
    rho(t), (eps, r, eta, mu) = transform(E, E_dot)           funnel and error transform
    S = Kp1 eps + eps_dot;   X_tilde_ddot = H^-1 E_ddot_des   position law
    u_s = m (X_d_ddot + X_tilde_ddot + g e3 - nn_X - D_hat_X)
    U1, (phi_d, theta_d) from u_s;  psi_d from the reference; command filter -> derivatives
    u_r = I (Xi_d_ddot - f2 - nn_Xi - D_hat_Xi - Ka1 e_dot - beta tanh(S_a/o) - Ka2 S_a)
    wrench = [U1, u_r] (n, 4)

After the mixer has allocated (and possibly saturated) the wrench, :meth:`PPFController.commit`
feeds back the wrench actually applied, which advances the observers and the networks. With
``coupling: distributed`` the formation error and ``X_tilde_ddot`` are each drone's own, from
what it received (:class:`~ppfc_mj.control.laws.coupling.FormationCoupling`). Every formula is a
law of :mod:`ppfc_mj.control.laws`; :mod:`.compiled` calls the same ones.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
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
from ppfc_mj.control.laws.attitude import (
    attitude_accel,
    attitude_error,
    attitude_torque,
    gyroscopic_terms,
    rigid_body_euler_accel,
    rigid_body_torque,
)
from ppfc_mj.control.laws.command_filter import CommandFilter
from ppfc_mj.control.laws.funnel import funnel_rates, funnel_value, transform_error
from ppfc_mj.control.laws.network import RBFNetwork
from ppfc_mj.control.laws.observer import DisturbanceObserver, thrust_accel, torque_accel
from ppfc_mj.control.laws.position import (
    collective_thrust,
    desired_roll_pitch,
    formation_accel_demand,
    limit_thrust_vector,
    literal_accel_demand,
    sliding_variable,
    virtual_input,
)
from ppfc_mj.control.ppfc.params import NetworkParams, PPFCGains

__all__ = ["PPFController", "Telemetry"]


@dataclass
class Telemetry:
    """What one control step exposes for metrics and recordings (overwritten every step)."""

    formation_error: np.ndarray  # E, m
    funnel: np.ndarray  # rho, m
    iota: np.ndarray  # E / rho (unclamped)
    eps: np.ndarray  # transformed error
    sliding: np.ndarray  # S
    d_hat_position: np.ndarray  # m/s^2
    d_hat_attitude: np.ndarray  # rad/s^2
    network_position: np.ndarray  # m/s^2
    network_attitude: np.ndarray  # rad/s^2
    euler_desired: np.ndarray  # (phi_d, theta_d) filtered, psi_d; rad
    euler_command: np.ndarray  # (phi_d, theta_d) as the position law asks, before the filter

    @classmethod
    def zeros(cls, n: int) -> Telemetry:
        return cls(*(np.zeros((n, 3)) for _ in fields(cls)))


@register_controller("ppfc")
class PPFController(NominalModel, Controller):
    """The paper's controller for ``n`` drones.

    Args:
        context: topology, funnel, nominal mass ``(n,)`` and inertia ``(n, 3)``, gravity and
            control period.
        params: gains and switches (:class:`PPFCGains`).
    """

    telemetry_widths = {f.name: 3 for f in fields(Telemetry)}

    def __init__(self, context: ControllerContext, params: PPFCGains) -> None:
        g = self.gains = params
        self.adopt(context, g.coupling, g.min_vertical_thrust, g.max_tilt_deg)  # lift = -f1
        self.kp1, self.kp2 = np.asarray(g.kp1, float), np.asarray(g.kp2, float)
        self.ka1, self.ka2 = np.asarray(g.ka1, float), np.asarray(g.ka2, float)
        self.reset()

    @classmethod
    def params_from(cls, config: Mapping[str, Any]) -> PPFCGains:
        """``controller`` block -> :class:`PPFCGains` (the keys are documented in
        ``docs/scenarios.md``)."""
        c = config
        return PPFCGains(
            kp1=tuple(c["kp1"]), kp2=tuple(c["kp2"]), ka1=tuple(c["ka1"]), ka2=tuple(c["ka2"]),
            beta_position=c["beta_position"], beta_attitude=c["beta_attitude"],
            width_position=c["width_position"], width_attitude=c["width_attitude"],
            observer_enabled=c["observer"]["enabled"],
            observer_gain_position=c["observer"]["gain_position"],
            observer_gain_attitude=c["observer"]["gain_attitude"],
            network=NetworkParams(**c["network"]),
            filter_frequency=c["command_filter"]["natural_frequency"],
            filter_damping=c["command_filter"]["damping"],
            thrust_mode=c["thrust_mode"], coupling=c.get("coupling") or "inverse",
            position_law=c["position_law"], breach_clamp=c["breach_clamp"],
            max_tilt_deg=c["max_tilt_deg"], min_vertical_thrust=c["min_vertical_thrust"],
            roll_pitch_yaw=c["roll_pitch_yaw"], attitude_model=c["attitude_model"],
        )  # fmt: skip

    def reset(self) -> None:
        g, n = self.gains, self.n_drones
        net = g.network
        self.net_position = RBFNetwork(
            n, net.n_nodes, net.position_span, net.position_width, net.scale, net.gamma,
            net.leakage, net.enabled,
        )  # fmt: skip
        self.net_attitude = RBFNetwork(
            n, net.n_nodes, net.attitude_span, net.attitude_width, net.scale, net.gamma,
            net.leakage, net.enabled,
        )  # fmt: skip
        self.obs_position: DisturbanceObserver | None = None  # start on the first measurement
        self.obs_attitude: DisturbanceObserver | None = None
        self.cmd_filter: CommandFilter | None = None  # starts at rest on the first command
        self.coupled_accel = np.zeros((n, 3))  # X_tilde_ddot, what the drones send as a_i
        self.tel = Telemetry.zeros(n)
        self.breach = np.zeros((n, 3), dtype=bool)

    def compute(self, t: float, meas: Measurement, desired: Desired) -> np.ndarray:
        """Wrench ``[U1, tau_x, tau_y, tau_z]`` ``(n, 4)``; sets :attr:`breach` where
        ``|E| >= rho`` (a safety event for the caller)."""
        g, tel = self.gains, self.tel
        # Formation error and funnel.
        err, err_dot = self.formation.errors(
            meas.position - desired.position, meas.velocity - desired.velocity, meas.received
        )
        rho, rho_dot, rho_ddot = funnel_value(self.funnel.rho0, self.funnel.rho_inf,
                                              self.funnel.decay, t)  # fmt: skip
        eta, eta_dot = funnel_rates(rho, rho_dot, rho_ddot)
        tel.formation_error[:], tel.funnel[:] = err, rho
        tel.iota[:] = err / rho
        self.breach = np.abs(tel.iota) >= 1.0
        _, eps, eps_dot, r, mu = transform_error(err, err_dot, rho, rho_dot, eta, eta_dot,
                                                 g.breach_clamp)  # fmt: skip
        s = sliding_variable(self.kp1, eps, eps_dot)
        tel.eps[:], tel.sliding[:] = eps, s
        # Position law.
        args = (s, eps_dot, r, mu, self.kp1, self.kp2, g.beta_position, g.width_position)
        if g.position_law == "normalized":
            e_ddot, direct = formation_accel_demand(*args), 0.0
        else:
            e_ddot, direct = literal_accel_demand(*args)
        self.coupled_accel = self.formation.accel(e_ddot, meas.received)
        tracking = self.coupled_accel + direct
        nn_x = self.net_position.evaluate(meas.velocity)
        nn_a = self.net_attitude.evaluate(meas.euler_rate)
        if self.obs_position is None:  # xi(0) = q_dot(0), D_hat(0) = 0
            self.obs_position = DisturbanceObserver(
                g.observer_gain_position, meas.velocity, g.observer_enabled, self.dt
            )
            self.obs_attitude = DisturbanceObserver(
                g.observer_gain_attitude, meas.euler_rate, g.observer_enabled, self.dt
            )
        d_x = self.obs_position.estimate(meas.velocity)
        d_a = self.obs_attitude.estimate(meas.euler_rate)
        u = virtual_input(desired.accel, tracking, nn_x, d_x, self.lift, self.mass[:, None])
        ux, uy, uz = limit_thrust_vector(u[:, 0], u[:, 1], u[:, 2], self.min_uz, self.max_tan)
        ux, uy, uz, du_z = self.safe_thrust_vector(ux, uy, uz, meas)
        u1 = collective_thrust(ux, uy, u[:, 2] + du_z, meas.euler[:, 0], meas.euler[:, 1],
                               g.thrust_mode == "norm")  # fmt: skip
        psi = desired.yaw if g.roll_pitch_yaw == "reference" else meas.euler[:, 2]
        roll_pitch = np.stack(desired_roll_pitch(ux, uy, uz, psi), axis=1)
        if self.cmd_filter is None:
            self.cmd_filter = CommandFilter(
                roll_pitch, g.filter_frequency, g.filter_damping, self.dt
            )
        self.cmd_filter.update(roll_pitch)
        tel.euler_command[:, :2], tel.euler_command[:, 2] = roll_pitch, desired.yaw
        euler_d = tel.euler_desired
        euler_d[:, :2], euler_d[:, 2] = self.cmd_filter.value, desired.yaw
        rate_d = np.column_stack([self.cmd_filter.rate, desired.yaw_rate])
        accel_d = np.column_stack([self.cmd_filter.accel, desired.yaw_accel])
        # Attitude law.
        e_a, e_a_dot = attitude_error(meas.euler, euler_d), meas.euler_rate - rate_d
        law = (nn_a, d_a)
        if g.attitude_model == "paper":
            self.f2 = gyroscopic_terms(meas.euler_rate, self.inertia)
            torque, s_a = attitude_torque(e_a, e_a_dot, accel_d, self.f2, *law, self.inertia,
                                          self.ka1, self.ka2, g.beta_attitude,
                                          g.width_attitude)  # fmt: skip
        else:  # the rigid body: no f2, the torque of Euler's equation
            self.f2 = np.zeros_like(e_a)
            accel, s_a = attitude_accel(e_a, e_a_dot, accel_d, self.f2, *law, self.ka1, self.ka2,
                                        g.beta_attitude, g.width_attitude)  # fmt: skip
            rigid = rigid_body_torque(*accel.T, *meas.euler[:, :2].T, *meas.euler_rate.T,
                                      *self.inertia.T)  # fmt: skip
            torque = np.stack(rigid, axis=1)
        self.signal_position, self.signal_attitude = r * s, s_a
        tel.d_hat_position[:], tel.d_hat_attitude[:] = d_x, d_a
        tel.network_position[:], tel.network_attitude[:] = nn_x, nn_a
        return np.column_stack([u1, torque])

    def commit(self, applied_wrench: np.ndarray, meas: Measurement) -> None:
        """Advance observers and networks with the wrench the rotors actually produced; the
        thrust direction ``R e3`` is the measured one."""
        tel = self.tel
        accel_x = thrust_accel(applied_wrench[:, :1], meas.rotation[:, :, 2],
                               self.mass[:, None], self.lift, tel.network_position)  # fmt: skip
        self.obs_position.update(accel_x, self.dt)
        if self.gains.attitude_model == "paper":
            accel_a = torque_accel(applied_wrench[:, 1:], self.inertia, self.f2,
                                   tel.network_attitude)  # fmt: skip
        else:
            known = rigid_body_euler_accel(*applied_wrench[:, 1:].T, *meas.euler[:, :2].T,
                                           *meas.euler_rate.T, *self.inertia.T)  # fmt: skip
            accel_a = np.stack(known, axis=1) + tel.network_attitude
        self.obs_attitude.update(accel_a, self.dt)
        self.net_position.update(self.signal_position, self.dt)
        self.net_attitude.update(self.signal_attitude, self.dt)

    def telemetry(self) -> Mapping[str, np.ndarray]:
        return {f.name: getattr(self.tel, f.name) for f in fields(Telemetry)}

    @classmethod
    def compiled(cls) -> CompiledController:
        from ppfc_mj.control.ppfc.compiled import COMPILED

        return COMPILED
