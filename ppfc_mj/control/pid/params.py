"""The cascaded PID's parameters and the published practice its default gains come from.

``controller.pid.defaults`` picks where the gains the scenario leaves ``null`` come from (all per
unit mass / inertia, so the closed-loop frequencies are those of the source on any airframe;
``docs/baselines.md`` gives the derivations):

* ``crazyflie`` (the default): the position PID of gym-pybullet-drones' ``DSLPIDControl``
  (Crazyflie 2.x, 0.027 kg), its force gains ``P (0.4, 0.4, 1.25) N/m``, ``I 0.05 N/(m s)``,
  ``D (0.2, 0.2, 0.5) N s/m`` divided by 0.027 kg;
* ``px4``: PX4's multicopter position cascade (``MPC_XY_P 0.95``, ``MPC_XY_VEL_P/I/D_ACC 1.8 /
  0.4 / 0.2``, ``MPC_Z_P 1``, ``MPC_Z_VEL_P/I_ACC 4 / 2``) as one PID on position:
  ``kp = Pv Pp + Iv``, ``kd = Pv + Dv Pp``, ``ki = Iv Pp``;
* ``ppf_poles``: the PPF law's linearized poles (:mod:`ppfc_mj.control.gain_rule`) plus an
  integral pole ``p = integral_pole_ratio * omega_n``: ``kp = omega_n^2 + 2 zeta omega_n p``,
  ``kd = 2 zeta omega_n + p``, ``ki = p omega_n^2``; attitude ``rate_gain = l1 + l2``,
  ``angle_gain = l1 l2 / (l1 + l2)``, no rate integral.

For ``crazyflie`` and ``px4`` the attitude loop is PX4's: angle P ``MC_ROLL_P = MC_PITCH_P = 6.5``,
``MC_YAW_P = 2.8`` (1/s), the rate P at 4 times the angle P (a critically damped angle loop,
double pole at twice the angle P: 13 rad/s on roll and pitch, 3.4 times the Crazyflie gains'
horizontal natural frequency of 3.85 rad/s) and the rate I at PX4's I/P ratio
(``MC_ROLLRATE_I / MC_ROLLRATE_P = 0.2 / 0.15``, ``MC_YAWRATE_I / MC_YAWRATE_P = 0.1 / 0.2``).
PX4's rate P itself is in normalised torque per rad/s, which depends on the airframe's motors
and cannot be carried over; the ratio to the angle P is this module's choice.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppfc_mj.control.cascade import CascadeSettings
from ppfc_mj.control.gain_rule import ppf_poles

__all__ = ["PIDGains", "pid_rule", "CRAZYFLIE_MASS", "PX4_ANGLE_P", "PX4_RATE_I_OVER_P"]

Vec = tuple[float, float, float]


@dataclass(frozen=True)
class PIDGains:
    """The gains a PID flies with, per unit mass / inertia, per axis (``controller.pid``).

    Attributes:
        kp, kd, ki: 1/s^2, 1/s, 1/s^3 on the formation error ``E``.
        integral_limit: m/s^2, ``|ki I| <= integral_limit``.
        angle_gain: 1/s (rad/s of rate setpoint per rad); rate_gain: 1/s.
        rate_integral: 1/s^2; rate_integral_limit: rad/s^2.
        cascade: the keys every cascade shares.
    """

    kp: Vec
    kd: Vec
    ki: Vec
    integral_limit: float
    angle_gain: Vec
    rate_gain: Vec
    rate_integral: Vec
    rate_integral_limit: float
    cascade: CascadeSettings

    def __post_init__(self) -> None:
        signs = {"kp": True, "kd": True, "angle_gain": True, "rate_gain": True, "ki": False}
        for name, positive in {**signs, "rate_integral": False}.items():
            value = getattr(self, name)
            if not all(g > 0 if positive else g >= 0 for g in value):
                bound = "> 0" if positive else ">= 0"
                raise ValueError(f"pid.{name} must be {bound} on every axis, got {value}")

    @classmethod
    def from_config(cls, c: Mapping[str, Any]) -> PIDGains:
        """The ``controller`` block (a plain mapping) -> gains; ``null`` gains from the rule."""
        rule = pid_rule(c)
        pid = c["pid"]

        def pick(name: str) -> Vec:
            value = pid[name] if pid[name] is not None else rule[name]
            return tuple(float(v) for v in value)  # type: ignore[return-value]

        return cls(
            kp=pick("kp"), kd=pick("kd"), ki=pick("ki"), integral_limit=pid["integral_limit"],
            angle_gain=pick("angle_gain"), rate_gain=pick("rate_gain"),
            rate_integral=pick("rate_integral"),
            rate_integral_limit=pid["rate_integral_limit"],
            cascade=CascadeSettings.from_config(c, "pid"),
        )  # fmt: skip


CRAZYFLIE_MASS = 0.027
"""kg, the Crazyflie 2.x of gym-pybullet-drones' ``DSLPIDControl``."""
PX4_ANGLE_P = np.array([6.5, 6.5, 2.8])
"""1/s, ``MC_ROLL_P``, ``MC_PITCH_P``, ``MC_YAW_P``."""
PX4_RATE_I_OVER_P = np.array([0.2 / 0.15, 0.2 / 0.15, 0.1 / 0.2])
"""1/s, ``MC_*RATE_I / MC_*RATE_P``."""
RATE_OVER_ANGLE = 4.0
"""``rate_gain / angle_gain``: a critically damped angle loop."""


def _attitude_px4() -> dict[str, np.ndarray]:
    rate_gain = RATE_OVER_ANGLE * PX4_ANGLE_P
    return {"angle_gain": PX4_ANGLE_P.copy(), "rate_gain": rate_gain,
            "rate_integral": PX4_RATE_I_OVER_P * rate_gain}  # fmt: skip


def _px4_position() -> dict[str, np.ndarray]:
    pp, pv = np.array([0.95, 0.95, 1.0]), np.array([1.8, 1.8, 4.0])
    iv, dv = np.array([0.4, 0.4, 2.0]), np.array([0.2, 0.2, 0.0])
    return {"kp": pv * pp + iv, "kd": pv + dv * pp, "ki": iv * pp}


def pid_rule(c: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The default ``kp``, ``kd``, ``ki``, ``angle_gain``, ``rate_gain``, ``rate_integral``
    ``(3,)`` of ``controller.pid.defaults`` for a ``controller`` block (module docstring)."""
    source = c["pid"].get("defaults", "crazyflie")
    if source == "crazyflie":
        return {"kp": np.array([0.4, 0.4, 1.25]) / CRAZYFLIE_MASS,
                "kd": np.array([0.2, 0.2, 0.5]) / CRAZYFLIE_MASS,
                "ki": np.full(3, 0.05) / CRAZYFLIE_MASS, **_attitude_px4()}  # fmt: skip
    if source == "px4":
        return {**_px4_position(), **_attitude_px4()}
    position, attitude = ppf_poles(c)
    p = c["pid"]["integral_pole_ratio"] * position.natural_frequency
    return {
        "kp": position.stiffness + position.damping_gain * p,
        "kd": position.damping_gain + p,
        "ki": p * position.stiffness,
        "angle_gain": attitude.stiffness / attitude.damping_gain,
        "rate_gain": attitude.damping_gain,
        "rate_integral": np.zeros(3),
    }
