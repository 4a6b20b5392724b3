"""Sliding-mode control's parameters and the rules that give its default gains.

``smc.defaults: crazyflie`` (the default). The linear part, ``E_ddot = -(lambda + k) E_dot -
lambda k E`` outside the layer, gets the stiffness of the ``pid`` defaults (the Crazyflie PID,
:mod:`ppfc_mj.control.pid.params`): ``lambda k = kp`` and ``lambda + k = kd`` where those roots
are real (z: 3.00 and 15.52 1/s), ``lambda = k = sqrt(kp)`` (critically damped, 3.85 1/s) where
they are not (x, y); so the two cascades share their linear loop and differ in the integral
against the switching term. Attitude: the ``pid`` defaults' poles, ``lambda_a = k_a = 2 x`` PX4's
angle P (13, 13, 5.6 1/s). Switching gain and layer (Slotine and Li ch. 7): the switching term
must dominate the disturbance, ``K > sup |d|``. With ``D`` the stated bound (``smc.bound``;
``null``: from the scenario's documented disturbance, :mod:`ppfc_mj.runspec.design`)::

    K = switching_margin * D,   phi = K / layer_gain

so that inside the layer the loop is linear with gain ``k + layer_gain``. The formation error's
disturbance is ``H d``; where every drone feels the same ``d`` it is ``b_i d`` (the Laplacian's
rows sum to zero), bounded by ``D``. ``smc.defaults: ppf_poles``, the earlier rule, is the PPF
law itself, linearized at its settled funnel (below). Near
``E = 0`` with ``rho = rho_inf`` the PPF surface is ``S = Kp1 eps + eps_dot ~ (E_dot + Kp1 E) /
rho_inf`` and its reaching law ``S_dot = -Kp2 S - beta tanh(S / o)`` is, in ``E`` units
(``s = rho_inf S``), ``s_dot = -Kp2 s - rho_inf beta tanh(s / (rho_inf o))``. So::

    lambda = Kp1,  k = Kp2,  K = rho_inf beta_position,  phi = rho_inf width_position

(``rho_inf`` of the scenario's funnel, per drone and axis), with ``sat`` for ``tanh``: inside the
layer the same linear loop, ``s_dot = -(Kp2 + beta / o) s``, poles ``Kp1`` and ``Kp2 + beta/o``
as :func:`~ppfc_mj.control.gain_rule.ppf_poles` says. Attitude (its error in rad, no funnel):
``lambda_a = Ka1``, ``k_a = Ka2``, ``K_a = beta_attitude``, ``phi_a = width_attitude``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppfc_mj.control.cascade import CascadeSettings
from ppfc_mj.control.pid.params import CRAZYFLIE_MASS, PX4_ANGLE_P

__all__ = ["SMCGains", "practice_surfaces"]

Vec = tuple[float, float, float]
KEYS = ("bound", "surface", "linear_gain", "switching_gain", "boundary_layer", "attitude_surface",
        "attitude_linear_gain", "attitude_switching_gain", "attitude_boundary_layer")  # fmt: skip


def practice_surfaces() -> dict[str, tuple[float, float, float]]:
    """``smc.defaults: crazyflie``'s surface and linear gains, position and attitude (module
    docstring)."""
    kp = np.array([0.4, 0.4, 1.25]) / CRAZYFLIE_MASS
    kd = np.array([0.2, 0.2, 0.5]) / CRAZYFLIE_MASS
    disc = kd * kd - 4.0 * kp
    root = np.sqrt(np.maximum(disc, 0.0))
    lam = np.where(disc >= 0.0, 0.5 * (kd - root), np.sqrt(kp))
    k = np.where(disc >= 0.0, 0.5 * (kd + root), np.sqrt(kp))
    att = 2.0 * PX4_ANGLE_P

    def vec(a: np.ndarray) -> tuple[float, float, float]:
        return tuple(float(v) for v in a)  # type: ignore[return-value]

    return {"surface": vec(lam), "linear_gain": vec(k), "attitude_surface": vec(att),
            "attitude_linear_gain": vec(att)}  # fmt: skip


@dataclass(frozen=True)
class SMCGains:
    """The gains of ``controller.smc``, per unit mass / inertia, per axis; ``None`` for
    ``switching_gain`` and ``boundary_layer`` means from the rule, which needs the funnel's
    ``rho_inf`` (the controller resolves it from its context).

    Attributes:
        surface: lambda, 1/s; linear_gain: k, 1/s; switching_gain: K, m/s^2;
        boundary_layer: phi, m/s (position, on ``E``).
        bound: D, m/s^2, the disturbance the rule sizes ``K`` for (``None``: not needed).
        attitude_surface, attitude_linear_gain: 1/s; attitude_switching_gain: rad/s^2;
        attitude_boundary_layer: rad/s.
        beta_position, width_position: the PPF keys the rule scales by ``rho_inf``.
        cascade: the keys every cascade shares.
    """

    bound: Vec | None
    surface: Vec
    linear_gain: Vec
    switching_gain: Vec | None
    boundary_layer: Vec | None
    attitude_surface: Vec
    attitude_linear_gain: Vec
    attitude_switching_gain: Vec
    attitude_boundary_layer: Vec
    beta_position: float
    width_position: float
    cascade: CascadeSettings
    switching_rule: str = "bound"
    switching_margin: float = 1.5
    layer_gain: float = 10.0
    integral_surface: bool = False
    integral_limit: float = 2.0

    def __post_init__(self) -> None:
        for name in KEYS:
            value = getattr(self, name)
            if value is None:
                continue
            zero_ok = "switching" in name or name == "bound"
            low_ok = (lambda g: g >= 0) if zero_ok else (lambda g: g > 0)
            if not all(low_ok(g) for g in value):
                bound = ">= 0" if zero_ok else "> 0"
                raise ValueError(f"smc.{name} must be {bound} on every axis, got {value}")

    @classmethod
    def from_config(cls, c: Mapping[str, Any]) -> SMCGains:
        """The ``controller`` block (a plain mapping) -> gains; ``null`` gains from the rule."""
        smc = c["smc"]
        source = smc.get("defaults", "crazyflie")
        rule = {
            "bound": c.get("disturbance_bound"), "surface": c["kp1"], "linear_gain": c["kp2"],
            "switching_gain": None,
            "boundary_layer": None, "attitude_surface": c["ka1"],
            "attitude_linear_gain": c["ka2"], "attitude_switching_gain": (c["beta_attitude"],) * 3,
            "attitude_boundary_layer": (c["width_attitude"],) * 3,
        }  # fmt: skip
        if source == "crazyflie":
            rule.update(practice_surfaces())

        def pick(name: str) -> Vec | None:
            value = smc[name] if smc[name] is not None else rule[name]
            return None if value is None else tuple(float(v) for v in value)  # type: ignore

        return cls(**{name: pick(name) for name in KEYS}, beta_position=c["beta_position"],
                   width_position=c["width_position"],
                   cascade=CascadeSettings.from_config(c, "smc"),
                   switching_rule="bound" if source == "crazyflie" else "ppf",
                   switching_margin=smc.get("switching_margin", 1.5),
                   layer_gain=smc.get("layer_gain", 10.0),
                   integral_surface=smc.get("integral_surface", False),
                   integral_limit=smc.get("integral_limit", 2.0))  # fmt: skip

    def switching(self, rho_inf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(K, phi)`` per axis or per drone and axis: the given ones, else the rule's (module
        docstring); ``rho_inf`` is the funnel's, for the ``ppf`` rule."""
        if self.switching_rule == "ppf" or self.bound is None:
            big_k = rho_inf * self.beta_position
            phi = rho_inf * self.width_position
        else:
            big_k = self.switching_margin * np.asarray(self.bound, dtype=float) + 0.0 * rho_inf
            phi = big_k / self.layer_gain
        if self.switching_gain is not None:
            big_k = np.asarray(self.switching_gain, dtype=float) + 0.0 * rho_inf
            if self.boundary_layer is None and self.switching_rule == "bound":
                phi = big_k / self.layer_gain
        if self.boundary_layer is not None:
            phi = np.asarray(self.boundary_layer, dtype=float) + 0.0 * rho_inf
        return big_k, np.maximum(phi, 1e-9)
