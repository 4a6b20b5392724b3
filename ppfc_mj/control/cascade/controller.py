"""The cascaded baselines' shared step on numpy (``pid``, ``smc``).

One control step (all arrays ``(n, 3)`` unless noted), the contract of ``docs/baselines.md``::

    X_tilde = X - X_d,  E = H X_tilde,  E_dot = H X_tilde_dot      formation error
    rho(t), iota = E / rho, breach = |iota| >= 1                   the funnel, a diagnostic
    E_ddot_des = position_law(E, E_dot)                            the baseline's law
    X_tilde_ddot_des = H^-1 E_ddot_des                             (controller.coupling)
    u = m (X_d_ddot + X_tilde_ddot_des - D_hat + g e3), limited to a flyable tilt and u_z
    U1 = u_z / (cos phi cos theta), u . R e3 or |u|                controller.thrust_mapping
    (phi_c, theta_c) from u and psi_d                              the command
    command filter -> Xi_d, Xi_d_dot, Xi_d_ddot (roll, pitch); psi_d and its rates (yaw)
    alpha = attitude_law(Xi - Xi_d wrapped, Xi_dot, Xi_d_dot, Xi_d_ddot)
    tau = J (W alpha + W_dot Xi_dot) + omega x J omega               rigid-body torque

The roll/pitch command goes through the same command filter as the PPF controller's
(``controller.command_filter``): it gives the attitude loop the command's rate and acceleration,
which the position loop cannot (it produces angles only). Without them the attitude loop would
be a low-pass at its slow pole (2 rad/s with the paper's gains) inside a position loop of up to
4.7 rad/s, which is unstable (``docs/baselines.md``). ``D_hat`` is the PPF controller's
position disturbance observer (the same law and gain, ``controller.observer.gain_position``),
used where the baseline's block says ``observer: true`` (off by default: then ``D_hat = 0``), so
that a comparison can tell the law from the observer. :attr:`CascadeController.limited` says, per
drone, that the thrust vector was cut to a flyable one (or changed by the safety filter) this
step: a PID's integrals hold then. Rotor saturation is not seen here: the controller knows the
thrust the rotors report, which lags the command behind a motor lag anyway.
With ``controller.coupling: distributed`` the formation error and ``X_tilde_ddot_des`` are each
drone's own, from what it received, as for the PPF controller
(:class:`~ppfc_mj.control.laws.coupling.FormationCoupling`).
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppfc_mj.control.base import Controller, ControllerContext, Desired, Measurement, NominalModel
from ppfc_mj.control.laws.attitude import attitude_error, rigid_body_torque
from ppfc_mj.control.laws.cascade import THRUST_MAPPINGS, cascade_thrust
from ppfc_mj.control.laws.command_filter import CommandFilter
from ppfc_mj.control.laws.funnel import funnel_value
from ppfc_mj.control.laws.observer import DisturbanceObserver, thrust_accel
from ppfc_mj.control.laws.position import (
    desired_roll_pitch,
    limit_thrust_vector,
    virtual_input,
)

__all__ = ["CascadeSettings", "CascadeController", "CASCADE_TELEMETRY", "per_drone"]

CASCADE_TELEMETRY: dict[str, int] = {
    "formation_error": 3,  # E, m
    "funnel": 3,  # rho, m
    "iota": 3,  # E / rho, unclamped
    "euler_desired": 3,  # the filtered roll, pitch and the yaw reference the attitude loop tracks
    "euler_command": 3,  # roll, pitch as the position loop asks, yaw reference; rad
}
"""The telemetry every cascaded baseline logs (each adds its own series)."""


@dataclass(frozen=True)
class CascadeSettings:
    """The keys of the ``controller`` block every cascaded baseline uses.

    Attributes:
        max_tilt_deg, min_vertical_thrust: the flyable thrust vector (``limit_thrust_vector``).
        filter_frequency, filter_damping: the roll/pitch command filter (rad/s, 1).
        coupling: ``inverse`` or ``distributed`` (``controller.coupling``, resolved by build).
        thrust_mapping: ``controller.thrust_mapping`` (:data:`THRUST_MAPPINGS`).
        observer: the position disturbance observer on (``controller.<kind>.observer``).
        observer_gain: its gain ``K_o``, 1/s (``controller.observer.gain_position``).
    """

    max_tilt_deg: float = 75.0
    min_vertical_thrust: float = 0.1
    filter_frequency: float = 50.0
    filter_damping: float = 1.0
    coupling: str = "inverse"
    thrust_mapping: str = "tilt_compensated"
    observer: bool = False
    observer_gain: float = 250.0

    @property
    def thrust_code(self) -> int:
        """The index of :attr:`thrust_mapping` in :data:`THRUST_MAPPINGS`."""
        return THRUST_MAPPINGS.index(self.thrust_mapping)

    @classmethod
    def from_config(cls, c: Mapping[str, Any], kind: str | None = None) -> CascadeSettings:
        """The shared keys of a ``controller`` block; ``kind`` names the baseline's own block
        (its ``observer`` switch; ``None``, a controller of one's own: no observer)."""
        f = c["command_filter"]
        return cls(c["max_tilt_deg"], c["min_vertical_thrust"], f["natural_frequency"],
                   f["damping"], c.get("coupling") or "inverse",
                   c.get("thrust_mapping", "tilt_compensated"),
                   bool(kind and (c.get(kind) or {}).get("observer", False)),
                   float(c["observer"]["gain_position"]))  # fmt: skip


def per_drone(value: Any, n: int) -> np.ndarray:
    """A per-axis gain ``(3,)`` or per-drone ``(n, 3)`` as an ``(n, 3)`` float array (a copy)."""
    return np.array(np.broadcast_to(np.asarray(value, dtype=float), (n, 3)))


class CascadeController(NominalModel, Controller):
    """Base of the cascaded baselines: :meth:`compute` and :meth:`commit` of the cascade.

    A subclass gives :meth:`position_law` (``E_ddot_des``), :meth:`attitude_law` (``alpha``),
    :meth:`reset_state` and :meth:`advance` (its states, advanced after the rotors acted), and
    :meth:`gains`.

    Args:
        context: topology, funnel, nominal mass ``(n,)`` and inertia ``(n, 3)``, gravity, dt.
        settings: the shared keys (:class:`CascadeSettings`).
    """

    def __init__(self, context: ControllerContext, settings: CascadeSettings) -> None:
        self.settings = s = settings
        self.adopt(context, s.coupling, s.min_vertical_thrust, s.max_tilt_deg)
        self.reset()

    def reset(self) -> None:
        n = self.n_drones
        self.tel = {name: np.zeros((n, w)) for name, w in type(self).telemetry_widths.items()}
        self.breach = np.zeros((n, 3), dtype=bool)
        self.cmd_filter: CommandFilter | None = None  # starts at rest on the first command
        self.coupled_accel = np.zeros((n, 3))  # X_tilde_ddot_des, what the drones send as a_i
        self.observer: DisturbanceObserver | None = None  # starts on the first measurement
        self.limited = np.zeros((n, 1), dtype=bool)  # the thrust vector was cut this step
        self.reset_state()

    @abstractmethod
    def reset_state(self) -> None:
        """Forget the law's own states (integrals)."""

    @abstractmethod
    def position_law(self, err: np.ndarray, err_dot: np.ndarray) -> np.ndarray:
        """``E_ddot_des`` ``(n, 3)`` from the formation error and its rate."""

    @abstractmethod
    def attitude_law(
        self, err: np.ndarray, rate: np.ndarray, rate_d: np.ndarray, accel_d: np.ndarray
    ) -> np.ndarray:
        """``alpha`` ``(n, 3)`` (Euler-angle acceleration) from the wrapped attitude error, the
        measured Euler rates and the desired Euler rates and accelerations."""

    @abstractmethod
    def advance(self) -> None:
        """Advance the law's states by one control period (after the rotors acted;
        :attr:`limited` says where the thrust vector was cut)."""

    @abstractmethod
    def gains(self) -> dict[str, dict[str, list[float]]]:
        """The gains in use: ``{"per_unit": {...}, "drone0": {...}}``, per-axis lists, per
        unit mass / inertia and in force / torque units for drone 0 (``docs/baselines.md``)."""

    def compute(self, t: float, meas: Measurement, desired: Desired) -> np.ndarray:
        """Wrench ``[U1, tau_x, tau_y, tau_z]`` ``(n, 4)``; sets :attr:`breach`."""
        tel, fun = self.tel, self.funnel
        err, err_dot = self.formation.errors(
            meas.position - desired.position, meas.velocity - desired.velocity, meas.received
        )
        rho = funnel_value(fun.rho0, fun.rho_inf, fun.decay, t)[0]
        tel["formation_error"][:], tel["funnel"][:] = err, rho
        tel["iota"][:] = err / rho
        self.breach = np.abs(tel["iota"]) >= 1.0
        coupled = self.formation.accel(self.position_law(err, err_dot), meas.received)
        self.coupled_accel = coupled
        s = self.settings
        if self.observer is None:  # xi(0) = v(0), D_hat(0) = 0
            self.observer = DisturbanceObserver(s.observer_gain, meas.velocity, s.observer,
                                                self.dt)  # fmt: skip
        d_hat = self.observer.estimate(meas.velocity)
        u = virtual_input(desired.accel, coupled, 0.0, d_hat, self.lift, self.mass[:, None])
        ux, uy, uz = limit_thrust_vector(u[:, 0], u[:, 1], u[:, 2], self.min_uz, self.max_tan)
        ux, uy, uz, _ = self.safe_thrust_vector(ux, uy, uz, meas)
        self.limited = (np.column_stack([ux, uy, uz]) != u).any(axis=1, keepdims=True)
        if "thrust_limited" in tel:
            tel["thrust_limited"][:] = self.limited
        z_axis = meas.rotation[:, :, 2]
        u1 = cascade_thrust(ux, uy, uz, z_axis[:, 0], z_axis[:, 1], z_axis[:, 2], s.thrust_code)
        roll_pitch = np.stack(desired_roll_pitch(ux, uy, uz, desired.yaw), axis=1)
        if self.cmd_filter is None:
            self.cmd_filter = CommandFilter(roll_pitch, s.filter_frequency, s.filter_damping,
                                            self.dt)  # fmt: skip
        self.cmd_filter.update(roll_pitch)
        command, euler_d = tel["euler_command"], tel["euler_desired"]
        command[:, :2], command[:, 2] = roll_pitch, desired.yaw
        euler_d[:, :2], euler_d[:, 2] = self.cmd_filter.value, desired.yaw
        rate_d = np.column_stack([self.cmd_filter.rate, desired.yaw_rate])
        accel_d = np.column_stack([self.cmd_filter.accel, desired.yaw_accel])
        alpha = self.attitude_law(attitude_error(meas.euler, euler_d), meas.euler_rate, rate_d,
                                  accel_d)  # fmt: skip
        torque = rigid_body_torque(*alpha.T, *meas.euler[:, :2].T, *meas.euler_rate.T,
                                   *self.inertia.T)  # fmt: skip
        return np.column_stack([u1, *torque])

    def commit(self, applied_wrench: np.ndarray, meas: Measurement) -> None:
        """The observer advances with the thrust the rotors produced along the measured ``R
        e3``; the law's states advance (:attr:`limited` marks the drones whose thrust vector
        was cut this step)."""
        accel = thrust_accel(applied_wrench[:, :1], meas.rotation[:, :, 2], self.mass[:, None],
                             self.lift, 0.0)  # fmt: skip
        self.observer.update(accel, self.dt)
        self.advance()

    def telemetry(self) -> Mapping[str, np.ndarray]:
        return self.tel
