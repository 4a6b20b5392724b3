"""The filter's default parameters, each from a stated physical rule (``docs/safety_filter.md``,
"Where the defaults come from"). Explicit ``safety_filter`` keys override them.

* :func:`brake_rule`: ``alpha_i`` is :data:`BRAKE_FRACTION` of the smallest acceleration drone
  ``i``'s limits allow from hover in any direction (up, down, sideways at the tilt limit).
* :func:`actuation_lag`: ``tau`` the mean delay (the DC group delay) of the chain from the
  commanded acceleration to the thrust: the command filter ``2 zeta / omega_n`` plus the motor
  time constant.
* :func:`lag_margin`: ``D_s`` lies ``2 A tau^2`` beyond the line the gate asserts: a closing
  speed the barrier admits there, braked ``tau`` late, closes no more than that margin.
* :func:`gamma_rule`: ``gamma = 1 / (12 A^2 tau^3)``: at the speed the barrier admits at the
  margin, ``h_dot = -gamma h^3`` lets ``h`` decay with the time constant ``tau``.
* :func:`engagement_gap`: how far beyond ``D_s`` a pair at rest must be for its rows to leave
  every flyable command alone; the formation's starts and slots must lie beyond
  ``D_s + engagement_gap`` (:func:`ppfc_mj.runspec.safety.safety_params`), else the filter fights
  the formation.
"""

from __future__ import annotations

import math

__all__ = [
    "BRAKE_FRACTION",
    "brake_rule",
    "actuation_lag",
    "lag_margin",
    "gamma_rule",
    "engagement_gap",
]

BRAKE_FRACTION = 0.5
"""The share of a drone's smallest acceleration authority the barrier assumes it brakes with;
the other half stays with the controller's own law and the attitude transient of turning the
thrust."""


def brake_rule(
    mass: float,
    gravity: float,
    thrust_min: float | None,
    thrust_max: float | None,
    max_tilt_deg: float,
    min_vertical_thrust: float,
) -> float:
    """``alpha_i = BRAKE_FRACTION min(a_up, a_down, a_side)`` (m/s^2), each from hover:

    ``a_up = 4 thrust_max / m - g`` (unbounded for ideal rotors), ``a_down = g (1 -
    min_vertical_thrust)`` (the controller's floor of ``u_z``; with ``thrust_min`` also at most
    ``g - 4 thrust_min / m``), ``a_side = g tan(max_tilt)`` (holding the weight at the tilt
    limit; with ``thrust_max`` also at most ``sqrt((4 thrust_max / m)^2 - g^2)``). These are the
    filter's own thrust-limit rows evaluated at hover."""
    up, down = math.inf, gravity * (1.0 - min_vertical_thrust)
    side = gravity * math.tan(math.radians(max_tilt_deg))
    if thrust_max is not None:
        full = 4.0 * thrust_max / mass
        up, side = full - gravity, min(side, math.sqrt(max(full * full - gravity**2, 0.0)))
    if thrust_min is not None:
        down = min(down, gravity - 4.0 * thrust_min / mass)
    return BRAKE_FRACTION * max(min(up, down, side), 0.0)


def actuation_lag(natural_frequency: float, damping: float, motor_time_constant: float) -> float:
    """``tau = 2 zeta / omega_n + tau_m`` (s): the DC group delay of the command filter
    ``omega_n^2 / (s^2 + 2 zeta omega_n s + omega_n^2)`` plus that of a first-order motor."""
    return 2.0 * damping / natural_frequency + motor_time_constant


def lag_margin(brake: float, lag: float) -> float:
    """``delta = 2 A tau^2`` (m): at a gap ``delta`` beyond ``D_s`` the barrier admits closing at
    ``v = sqrt(2 A delta)``; braking that starts ``tau`` late closes ``v tau`` more, which is
    at most ``delta`` for ``delta >= 2 A tau^2``."""
    return 2.0 * brake * lag * lag


def gamma_rule(brake: float, lag: float) -> float:
    """``gamma = 1 / (3 tau h_ref^2)`` with ``h_ref = sqrt(2 A delta) = 2 A tau`` (s/m^2):
    ``h_dot = -gamma h^3`` decays with the local time constant ``1 / (3 gamma h^2)``, which
    equals the actuation lag ``tau`` at ``h_ref``."""
    return 1.0 / (12.0 * brake * brake * lag**3)


def engagement_gap(authority: float, share: float, brake: float, gamma: float) -> float:
    """``delta_e = (a / (s gamma))^(2/3) / (2 A)`` (m): the gap ``d - D_s`` beyond which a pair
    at rest never restricts a drone's acceleration below its authority ``a`` (m/s^2).

    At rest (``d_dot = 0``, ``kappa = 0``) drone ``i``'s row reads ``-n . a_i <= s gamma h^3``
    with ``h = sqrt(2 A (d - D_s))`` and ``s = alpha_i / A`` its share; it admits every
    acceleration up to ``a`` towards the other drone when ``s gamma (2 A delta)^(3/2) >= a``.
    Nearer than that, the decentralised rows hold back even a motion the pair makes together
    (each drone bounds its own acceleration, not the pair's relative one): a formation whose
    drones start or sit nearer than ``D_s + delta_e`` is one the filter pulls out of its slots.
    Paper drone (``a = 2 alpha = 8.82``, ``s = 1/2``, ``A = 8.82``, ``gamma = 16.7``): 0.059 m."""
    return (authority / (share * gamma)) ** (2.0 / 3.0) / (2.0 * brake)
