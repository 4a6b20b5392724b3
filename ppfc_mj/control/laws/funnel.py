"""Prescribed-performance funnel and the paper's error transform.

Funnel (per drone and axis)::

    rho(t) = (rho0 - rho_inf) exp(-k t) + rho_inf

Error transform, for a formation error ``E`` with ``|E| < rho``::

    iota = E / rho,   eps = atanh(iota) = 1/2 ln((1 + iota) / (1 - iota))
    r    = 1 / (rho (1 - iota^2)),   eta = -rho_dot / rho
    eps_dot  = r (E_dot + eta E)
    eps_ddot = r E_ddot + mu,   mu = r_dot (E_dot + eta E) + r (eta_dot E + eta E_dot)
    r_dot    = (-rho_dot (rho^2 + E^2) + 2 rho E E_dot) / (rho^2 - E^2)^2
    eta_dot  = -(rho_ddot rho - rho_dot^2) / rho^2
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ppfc_mj.lawkit import law

__all__ = [
    "funnel_value",
    "funnel_rates",
    "transform_error",
    "Funnel",
    "FunnelValues",
    "ErrorTransform",
    "error_transform",
]


@law
def funnel_value(rho0, rho_inf, decay, t):
    """Paper, prescribed performance function: ``rho(t)``, ``rho_dot``, ``rho_ddot``."""
    span = (rho0 - rho_inf) * np.exp(-decay * t)
    return span + rho_inf, -decay * span, decay * decay * span


@law
def funnel_rates(rho, rho_dot, rho_ddot):
    """``eta = -rho_dot / rho`` and ``eta_dot = -(rho_ddot rho - rho_dot^2) / rho^2``."""
    return -rho_dot / rho, -(rho_ddot * rho - rho_dot * rho_dot) / (rho * rho)


@law
def transform_error(e, e_dot, rho, rho_dot, eta, eta_dot, iota_max):
    """Paper, error transform: ``(iota, eps, eps_dot, r, mu)`` of ``E``, ``E_dot`` in the funnel
    ``rho`` (with ``rho_dot`` and :func:`funnel_rates`).

    ``iota_max < 1`` clamps ``iota`` to ``[-iota_max, iota_max]`` (and ``E`` with it) so that a
    breach gives large but finite values; detecting it is the caller's job.
    """
    iota = e / rho
    if iota_max < 1.0:
        iota = np.minimum(np.maximum(iota, -iota_max), iota_max)
        e = iota * rho
    r = 1.0 / (rho * (1.0 - iota * iota))
    e_eta = e_dot + eta * e
    eps_dot = r * e_eta
    rho2 = rho * rho
    den = rho2 - e * e
    r_dot = (-rho_dot * (rho2 + e * e) + 2.0 * rho * e * e_dot) / (den * den)
    mu = r_dot * e_eta + r * (eta_dot * e + eta * e_dot)
    return iota, np.arctanh(iota), eps_dot, r, mu


@dataclass(frozen=True)
class FunnelValues:
    """``rho`` and its first two time derivatives at one instant."""

    rho: np.ndarray
    rho_dot: np.ndarray
    rho_ddot: np.ndarray


@dataclass(frozen=True)
class Funnel:
    """The prescribed performance function ``rho(t)`` per drone and axis.

    Attributes:
        rho0: initial bound, m, ``(n, 3)``.
        rho_inf: steady-state bound, m, ``(n, 3)``, ``0 < rho_inf <= rho0``.
        decay: convergence rate ``k``, 1/s, ``(n, 3)``.
    """

    rho0: np.ndarray
    rho_inf: np.ndarray
    decay: np.ndarray

    def __post_init__(self) -> None:
        for name in ("rho0", "rho_inf", "decay"):
            value = np.asarray(getattr(self, name), dtype=float)
            object.__setattr__(self, name, value)
            if not np.all(np.isfinite(value)) or np.any(value <= 0):
                raise ValueError(f"funnel {name} must be finite and > 0")
        if np.any(self.rho_inf > self.rho0):
            raise ValueError("funnel rho_inf must not exceed rho0")

    def at(self, t: float) -> FunnelValues:
        """Analytic ``rho``, ``rho_dot``, ``rho_ddot`` at time ``t`` (s)."""
        return FunnelValues(*funnel_value(self.rho0, self.rho_inf, self.decay, t))

    def rho(self, t: np.ndarray | float) -> np.ndarray:
        """``rho`` at one or many times: ``t`` of shape ``(T,)`` gives ``(T, n, 3)``."""
        t = np.asarray(t, dtype=float)[..., None, None]
        return funnel_value(self.rho0, self.rho_inf, self.decay, t)[0]


@dataclass(frozen=True)
class ErrorTransform:
    """The transformed error and what the position law needs (paper: eps, r, eta, mu)."""

    iota: np.ndarray  # E / rho (clamped), dimensionless
    eps: np.ndarray  # transformed error
    eps_dot: np.ndarray
    r: np.ndarray  # d eps / d E, 1/m
    eta: np.ndarray  # -rho_dot / rho, 1/s
    mu: np.ndarray  # eps_ddot - r E_ddot, 1/s^2


def error_transform(
    err: np.ndarray, err_dot: np.ndarray, funnel: FunnelValues, iota_max: float = 1.0
) -> ErrorTransform:
    """:func:`transform_error` on arrays, with the funnel values as one record."""
    eta, eta_dot = funnel_rates(funnel.rho, funnel.rho_dot, funnel.rho_ddot)
    iota, eps, eps_dot, r, mu = transform_error(
        err, err_dot, funnel.rho, funnel.rho_dot, eta, eta_dot, iota_max
    )
    return ErrorTransform(iota, eps, eps_dot, r, eta, mu)
