"""What an agent commands (``control=``), its bounds, and the wrench it becomes.

Three action kinds, per agent drone, each turned into the body wrench ``[U1, tau_x, tau_y,
tau_z]`` the closed loop logs and the mixer allocates (``docs/env.md``):

- ``thrusts``: the four rotor thrusts ``F`` (N), within the platform's rotor limits
  ``[thrust_min, thrust_max]`` (``+-inf`` for ideal rotors). They go to the rotors as they are
  (no mixer); the logged wrench is ``M F``.
- ``collective_rates``: ``[U1 (N), p, q, r (rad/s, body)]``; ``U1`` within ``4 thrust_min ..
  4 thrust_max``, the rates within ``+-max_body_rate``. An inner body-rate loop (P, the rate
  part of :func:`~ppfc_mj.control.laws.pid.attitude_rate_loop` with no angle error) asks for
  ``omega_dot = k_rate (omega_cmd - omega)`` and Euler's equation gives the torque
  ``tau = J omega_dot + omega x J omega`` (:func:`body_rate_torque`), with the nominal inertia.
- ``acceleration``: the desired world acceleration ``a`` (m/s^2). The position laws of
  :mod:`ppfc_mj.control.laws.position` make it a thrust vector ``u = m (a + g e3)``
  (:func:`~ppfc_mj.control.laws.position.virtual_input`), limited as the controllers limit it
  (``controller.min_vertical_thrust``, ``controller.max_tilt_deg``), the paper's collective
  thrust ``U1 = u_z / (cos phi cos theta)`` and the roll and pitch that point it, the yaw from
  the scenario's reference; then the PID baseline's attitude loop (angle P to an Euler-rate
  setpoint, rate P: ``e_ddot + k_rate e_dot + k_rate k_angle e = 0``) and the rigid-body
  torque. Bounds: ``|a_x|, |a_y| <= 4 thrust_max / m``, ``a_z`` in
  ``[(min_vertical_thrust - 1) g, 4 thrust_max / m - g]`` (``inf`` for ideal rotors).

Every mass and inertia here is the controller's nominal model (``ControllerContext``), never
the truth; every angle and rate the measured one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ppfc_mj.control.base import ControllerContext, Desired, Measurement
from ppfc_mj.control.laws.attitude import euler_rates_to_body, rigid_body_torque, wrap_angle
from ppfc_mj.control.laws.pid import attitude_rate_loop
from ppfc_mj.control.laws.position import (
    collective_thrust,
    desired_roll_pitch,
    limit_thrust_vector,
    thrust_vector_bounds,
    virtual_input,
)
from ppfc_mj.control.mixer import Mixer, body_wrench

__all__ = ["CONTROLS", "ActionLaw", "InnerLoop", "body_rate_torque", "action_law"]

CONTROLS = ("thrusts", "collective_rates", "acceleration")
"""The action kinds of ``make(control=...)``."""


@dataclass(frozen=True)
class InnerLoop:
    """Gains of the inner loops of ``collective_rates`` and ``acceleration`` (1/s, every axis)
    and the body-rate bound of ``collective_rates`` (rad/s). Defaults: ``k_rate = 20``,
    ``k_angle = 5`` (a critically damped 10 rad/s attitude loop), 10 rad/s."""

    rate_gain: float = 20.0
    angle_gain: float = 5.0
    max_body_rate: float = 10.0


def body_rate_torque(omega_dot, omega, inertia):
    """Euler's equation ``tau = J omega_dot + omega x (J omega)`` (N m, body axes) for
    principal inertias ``J`` ``(n, 3)``; ``omega_dot``, ``omega`` ``(n, 3)`` rad/s^2, rad/s."""
    return inertia * omega_dot + np.cross(omega, inertia * omega)


def _rows(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    return np.asarray(a)[idx]


class ActionLaw:
    """An action kind for the agent drones ``agents`` (indices into the formation).

    Attributes:
        control: the kind (:data:`CONTROLS`); width: values per agent.
        low, high: ``(A, width)`` the bounds (``+-inf`` where the platform has none).
        names: what each value is, with its unit.
    """

    def __init__(
        self,
        control: str,
        agents: np.ndarray,
        context: ControllerContext,
        mixer: Mixer,
        min_vertical_thrust: float,
        max_tilt_deg: float,
        inner: InnerLoop,
    ) -> None:
        if control not in CONTROLS:
            raise ValueError(f"control must be one of {', '.join(CONTROLS)}, got {control!r}")
        self.control, self.agents, self.inner, self.mixer = control, agents, inner, mixer
        mass = np.asarray(context.mass, dtype=float).reshape(-1)[agents]
        self.mass = mass[:, None]
        self.inertia = np.asarray(context.inertia, dtype=float).reshape(-1, 3)[agents]
        self.gravity = float(context.gravity)
        self.lift = np.array([0.0, 0.0, self.gravity])
        self.min_uz, self.max_tan = thrust_vector_bounds(
            min_vertical_thrust, max_tilt_deg, mass, self.gravity
        )
        self.alloc = np.asarray(mixer.allocation, dtype=float)[agents]
        lo = np.asarray(mixer.thrust_min, dtype=float)[agents]
        hi = np.asarray(mixer.thrust_max, dtype=float)[agents]
        a = len(agents)
        if control == "thrusts":
            self.names = ("F1 (N)", "F2 (N)", "F3 (N)", "F4 (N)")
            self.low, self.high = np.repeat(lo[:, None], 4, 1), np.repeat(hi[:, None], 4, 1)
        elif control == "collective_rates":
            self.names = ("U1 (N)", "p (rad/s)", "q (rad/s)", "r (rad/s)")
            w = inner.max_body_rate
            self.low = np.column_stack([4.0 * lo, np.full((a, 3), -w)])
            self.high = np.column_stack([4.0 * hi, np.full((a, 3), w)])
        else:
            self.names = ("a_x (m/s^2)", "a_y (m/s^2)", "a_z (m/s^2)")
            reach = 4.0 * hi / mass
            floor = (min_vertical_thrust - 1.0) * self.gravity
            self.low = np.column_stack([-reach, -reach, np.full(a, floor)])
            self.high = np.column_stack([reach, reach, reach - self.gravity])
        self.width = self.low.shape[1]

    @classmethod
    def stack(cls, laws: list[ActionLaw]) -> ActionLaw:
        """One law over the agents of several worlds (``laws`` of one kind), in order: its
        :meth:`wrench` takes the worlds' agents' rows stacked (``agents`` is ``arange``)."""
        first = laws[0]
        if any(law.control != first.control or law.gravity != first.gravity for law in laws):
            raise ValueError("stacked action laws need one control kind and one gravity")
        out = cls.__new__(cls)
        out.control, out.inner, out.names, out.width = (first.control, first.inner, first.names,
                                                        first.width)  # fmt: skip
        out.gravity, out.lift, out.mixer, out.max_tan = first.gravity, first.lift, None, 0.0
        for name in ("mass", "inertia", "alloc", "low", "high", "min_uz"):
            setattr(out, name, np.concatenate([getattr(law, name) for law in laws]))
        out.max_tan = np.concatenate([np.full(len(law.agents), law.max_tan) for law in laws])
        out.agents = np.arange(len(out.mass))
        return out

    def clip(self, action: np.ndarray) -> np.ndarray:
        """``(A, width)`` float copy of ``action`` within the bounds; a wrong shape raises."""
        a = np.array(action, dtype=float)
        if a.size != self.low.size:
            raise ValueError(
                f"action for {len(self.agents)} agent(s) and control '{self.control}' needs "
                f"{self.low.size} values ({', '.join(self.names)} each), got shape "
                f"{np.shape(action)}"
            )
        return np.minimum(np.maximum(a.reshape(self.low.shape), self.low), self.high)

    def thrusts(self, action: np.ndarray) -> np.ndarray | None:
        """``(A, 4)`` the rotor commands themselves (``thrusts``), else ``None`` (the mixer
        allocates the wrench)."""
        return action if self.control == "thrusts" else None

    def wrench(self, action: np.ndarray, meas: Measurement, desired: Desired) -> np.ndarray:
        """``(A, 4)`` the agents' wrench ``[U1, tau]`` for their ``action``; ``meas`` and
        ``desired`` hold every drone (the agents' rows are used)."""
        idx, inner = self.agents, self.inner
        if self.control == "thrusts":  # M F (Mixer.thrusts_to_wrench on the agents' rows)
            f = action
            return np.stack(body_wrench(f[:, 0], f[:, 1], f[:, 2], f[:, 3], self.alloc), axis=1)
        euler, rate = _rows(meas.euler, idx), _rows(meas.euler_rate, idx)
        phi, theta = euler[:, 0], euler[:, 1]
        zero = np.zeros_like(euler)
        if self.control == "collective_rates":
            omega = np.column_stack(euler_rates_to_body(phi, theta, rate[:, 0], rate[:, 1],
                                                        rate[:, 2]))  # fmt: skip
            omega_dot, _ = attitude_rate_loop(zero, omega, action[:, 1:4], zero, zero, 0.0,
                                              inner.rate_gain, 0.0)  # fmt: skip
            torque = body_rate_torque(omega_dot, omega, self.inertia)
            return np.column_stack([action[:, 0], torque])
        u = virtual_input(action, zero, zero, zero, self.lift, self.mass)
        ux, uy, uz = limit_thrust_vector(u[:, 0], u[:, 1], u[:, 2], self.min_uz, self.max_tan)
        u1 = collective_thrust(ux, uy, uz, phi, theta, False)
        yaw = _rows(desired.yaw, idx)
        phi_d, theta_d = desired_roll_pitch(ux, uy, uz, yaw)
        err = wrap_angle(euler - np.column_stack([phi_d, theta_d, yaw]))
        rate_ff = np.column_stack([np.zeros_like(yaw), np.zeros_like(yaw),
                                   _rows(desired.yaw_rate, idx)])  # fmt: skip
        alpha, _ = attitude_rate_loop(err, rate, rate_ff, zero, zero, inner.angle_gain,
                                      inner.rate_gain, 0.0)  # fmt: skip
        j = self.inertia
        torque = rigid_body_torque(
            alpha[:, 0], alpha[:, 1], alpha[:, 2], phi, theta, rate[:, 0], rate[:, 1],
            rate[:, 2], j[:, 0], j[:, 1], j[:, 2],
        )  # fmt: skip
        return np.column_stack([u1, *torque])


def action_law(
    control: str,
    agents: np.ndarray,
    context: ControllerContext,
    mixer: Mixer,
    controller_block: object,
    inner: InnerLoop,
) -> ActionLaw:
    """The :class:`ActionLaw` of ``control`` with the thrust-vector limits of the scenario's
    ``controller`` block (``min_vertical_thrust``, ``max_tilt_deg``)."""
    return ActionLaw(
        control, agents, context, mixer,
        float(controller_block.min_vertical_thrust), float(controller_block.max_tilt_deg),
        inner,
    )  # fmt: skip
