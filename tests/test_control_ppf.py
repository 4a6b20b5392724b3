"""Prescribed-performance funnel and error transform (ppfc_mj.control.ppf) against theory.

Closed forms (control-law note, "Prescribed performance")::

    rho(t) = (rho0 - rho_inf) exp(-k t) + rho_inf
    iota = E / rho,  eps = atanh(iota),  r = 1 / (rho (1 - iota^2)),  eta = -rho_dot / rho
    eps_dot = d eps / dt,  eps_ddot = r E_ddot + mu

The derivatives are checked against central finite differences along a smooth trajectory.
"""

from __future__ import annotations

import numpy as np
import pytest

from ppfc_mj.control.laws.funnel import Funnel, FunnelValues, error_transform

N_DRONES = 4


def _random_funnel(seed: int) -> Funnel:
    rng = np.random.default_rng(seed)
    rho_inf = rng.uniform(0.1, 0.4, (N_DRONES, 3))
    rho0 = rho_inf + rng.uniform(0.5, 2.5, (N_DRONES, 3))
    decay = rng.uniform(0.3, 3.0, (N_DRONES, 3))
    return Funnel(rho0=rho0, rho_inf=rho_inf, decay=decay)


def _rho_closed_form(f: Funnel, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The funnel and its analytic derivatives, written out independently of the module."""
    a = f.rho0 - f.rho_inf
    k = f.decay
    e = np.exp(-k * t)
    return a * e + f.rho_inf, -k * a * e, k * k * a * e


@pytest.mark.parametrize("t", [0.0, 0.37, 1.0, 2.5, 10.0])
def test_funnel_matches_closed_form(t: float) -> None:
    f = _random_funnel(1)
    fv = f.at(t)
    rho, rho_dot, rho_ddot = _rho_closed_form(f, t)
    np.testing.assert_allclose(fv.rho, rho, rtol=1e-14)
    np.testing.assert_allclose(fv.rho_dot, rho_dot, rtol=1e-14)
    np.testing.assert_allclose(fv.rho_ddot, rho_ddot, rtol=1e-14)
    # The funnel is decreasing and convex, and lies in [rho_inf, rho0].
    assert np.all(fv.rho_dot < 0) and np.all(fv.rho_ddot > 0)
    assert np.all(fv.rho >= f.rho_inf) and np.all(fv.rho <= f.rho0 + 1e-15)


def test_funnel_start_and_limit() -> None:
    f = _random_funnel(2)
    np.testing.assert_allclose(f.at(0.0).rho, f.rho0, rtol=1e-15)
    np.testing.assert_allclose(f.at(0.0).rho_dot, -f.decay * (f.rho0 - f.rho_inf), rtol=1e-15)
    np.testing.assert_allclose(f.at(200.0).rho, f.rho_inf, rtol=1e-12)


def test_funnel_vectorised_rho_matches_at() -> None:
    f = _random_funnel(3)
    times = np.array([0.0, 0.2, 1.3, 4.0])
    many = f.rho(times)
    assert many.shape == (len(times), N_DRONES, 3)
    for k, t in enumerate(times):
        np.testing.assert_allclose(many[k], f.at(t).rho, rtol=1e-14)


@pytest.mark.parametrize("t", [0.0, 0.5, 1.7, 4.0])
def test_funnel_derivatives_match_finite_differences(t: float) -> None:
    f = _random_funnel(4)
    h = 1e-5
    fp, fm, f0 = f.at(t + h), f.at(t - h), f.at(t)
    np.testing.assert_allclose((fp.rho - fm.rho) / (2 * h), f0.rho_dot, rtol=1e-7)
    np.testing.assert_allclose((fp.rho_dot - fm.rho_dot) / (2 * h), f0.rho_ddot, rtol=1e-7)
    # Second difference of rho itself gives rho_ddot too (looser: round-off / h^2).
    h2 = 1e-3
    second = (f.at(t + h2).rho - 2 * f0.rho + f.at(t - h2).rho) / h2**2
    np.testing.assert_allclose(second, f0.rho_ddot, rtol=1e-5)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"rho0": 1.0, "rho_inf": 2.0, "decay": 1.0},  # rho_inf > rho0
        {"rho0": 1.0, "rho_inf": 0.2, "decay": 0.0},  # no decay
        {"rho0": 1.0, "rho_inf": 0.0, "decay": 1.0},  # zero steady bound
        {"rho0": np.nan, "rho_inf": 0.2, "decay": 1.0},
        {"rho0": np.inf, "rho_inf": 0.2, "decay": 1.0},
        {"rho0": -1.0, "rho_inf": 0.2, "decay": 1.0},
    ],
)
def test_funnel_rejects_invalid_parameters(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        Funnel(**{k: np.full((2, 3), v) for k, v in kwargs.items()})


def test_error_transform_static_values() -> None:
    rng = np.random.default_rng(5)
    f = _random_funnel(5)
    fv = f.at(0.8)
    iota = rng.uniform(-0.95, 0.95, (N_DRONES, 3))
    err = iota * fv.rho
    err_dot = rng.normal(0.0, 1.0, (N_DRONES, 3))
    tr = error_transform(err, err_dot, fv)
    np.testing.assert_allclose(tr.iota, iota, rtol=1e-14)
    np.testing.assert_allclose(tr.eps, 0.5 * np.log((1 + iota) / (1 - iota)), rtol=1e-12)
    np.testing.assert_allclose(tr.r, 1.0 / (fv.rho * (1 - iota**2)), rtol=1e-13)
    np.testing.assert_allclose(tr.eta, -fv.rho_dot / fv.rho, rtol=1e-14)
    np.testing.assert_allclose(tr.eps_dot, tr.r * (err_dot + tr.eta * err), rtol=1e-13)
    # r is d eps / d E at fixed rho (the Jacobian of the transform).
    h = 1e-7 * fv.rho
    dedE = (
        error_transform(err + h, err_dot, fv).eps - error_transform(err - h, err_dot, fv).eps
    ) / (2 * h)
    np.testing.assert_allclose(dedE, tr.r, rtol=1e-6)


def test_error_transform_zero_error_and_odd_symmetry() -> None:
    f = _random_funnel(6)
    fv = f.at(0.3)
    zero = np.zeros((N_DRONES, 3))
    tr = error_transform(zero, zero, fv)
    assert np.all(tr.eps == 0) and np.all(tr.eps_dot == 0) and np.all(tr.mu == 0)
    np.testing.assert_allclose(tr.r, 1.0 / fv.rho, rtol=1e-15)
    rng = np.random.default_rng(6)
    err = rng.uniform(-0.9, 0.9, (N_DRONES, 3)) * fv.rho
    err_dot = rng.normal(size=(N_DRONES, 3))
    plus, minus = error_transform(err, err_dot, fv), error_transform(-err, -err_dot, fv)
    np.testing.assert_allclose(minus.eps, -plus.eps, rtol=1e-14)
    np.testing.assert_allclose(minus.eps_dot, -plus.eps_dot, rtol=1e-13)
    np.testing.assert_allclose(minus.mu, -plus.mu, rtol=1e-12)
    np.testing.assert_allclose(minus.r, plus.r, rtol=1e-14)


class _Trajectory:
    """``E(t) = a(t) rho(t)`` with ``a = 0.9 sin(w t + phase)``: smooth and strictly inside."""

    def __init__(self, funnel: Funnel, seed: int) -> None:
        rng = np.random.default_rng(seed)
        self.funnel = funnel
        self.w = rng.uniform(0.5, 3.0, (N_DRONES, 3))
        self.phase = rng.uniform(0, 2 * np.pi, (N_DRONES, 3))

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        rho, rho_dot, rho_ddot = _rho_closed_form(self.funnel, t)
        arg = self.w * t + self.phase
        a = 0.9 * np.sin(arg)
        a_dot = 0.9 * self.w * np.cos(arg)
        a_ddot = -0.9 * self.w**2 * np.sin(arg)
        err = a * rho
        err_dot = a_dot * rho + a * rho_dot
        err_ddot = a_ddot * rho + 2 * a_dot * rho_dot + a * rho_ddot
        return err, err_dot, err_ddot

    def transform(self, t: float):
        err, err_dot, err_ddot = self(t)
        return error_transform(err, err_dot, self.funnel.at(t)), err_ddot


@pytest.mark.parametrize("t", [0.0, 0.25, 0.9, 2.0, 5.0])
def test_eps_dot_and_mu_match_finite_differences(t: float) -> None:
    traj = _Trajectory(_random_funnel(7), seed=7)
    h = 1e-5
    t = max(t, h)  # central differences need t - h inside the run
    tr, err_ddot = traj.transform(t)
    trp, _ = traj.transform(t + h)
    trm, _ = traj.transform(t - h)
    assert np.all(np.abs(tr.iota) < 0.9 + 1e-12)
    # eps_dot = d eps / dt.
    eps_dot_fd = (trp.eps - trm.eps) / (2 * h)
    scale = np.max(np.abs(tr.eps_dot))
    np.testing.assert_allclose(tr.eps_dot, eps_dot_fd, rtol=1e-6, atol=1e-6 * scale)
    # eps_ddot = d eps_dot / dt = r E_ddot + mu.
    eps_ddot_fd = (trp.eps_dot - trm.eps_dot) / (2 * h)
    eps_ddot = tr.r * err_ddot + tr.mu
    scale = np.max(np.abs(eps_ddot_fd))
    np.testing.assert_allclose(eps_ddot, eps_ddot_fd, rtol=1e-6, atol=1e-6 * scale)
    # mu is not a negligible term on this trajectory (the check above has teeth).
    assert np.max(np.abs(tr.mu)) > 0.05 * scale


def test_mu_vanishes_for_a_steady_funnel_and_frozen_error() -> None:
    """After the funnel has settled (rho_dot -> 0), a constant error gives eps_dot = mu = 0."""
    f = _random_funnel(8)
    fv = f.at(100.0)
    err = 0.5 * fv.rho
    tr = error_transform(err, np.zeros_like(err), fv)
    assert np.max(np.abs(tr.eps_dot)) < 1e-12 and np.max(np.abs(tr.mu)) < 1e-12


def test_clamp_keeps_values_finite_past_a_breach() -> None:
    f = _random_funnel(9)
    fv = f.at(0.5)
    factor = np.array([1.0, 1.5, -2.0])  # on, past and far past the boundary
    err = factor * fv.rho
    err_dot = np.ones_like(err)
    iota_max = 0.999
    tr = error_transform(err, err_dot, fv, iota_max=iota_max)
    for name in ("iota", "eps", "eps_dot", "r", "eta", "mu"):
        assert np.all(np.isfinite(getattr(tr, name))), name
    expected_iota = np.broadcast_to(np.sign(factor) * iota_max, err.shape)
    np.testing.assert_allclose(tr.iota, expected_iota, rtol=1e-15)
    np.testing.assert_allclose(tr.eps, np.arctanh(expected_iota), rtol=1e-12)
    np.testing.assert_allclose(tr.r, 1.0 / (fv.rho * (1 - iota_max**2)), rtol=1e-10)
    # Without the clamp the transform does not exist there.
    with np.errstate(all="ignore"):
        raw = error_transform(err, err_dot, fv)
    assert not np.any(np.isfinite(raw.eps[:, 1:]))


def test_clamp_is_inactive_inside_the_funnel() -> None:
    rng = np.random.default_rng(10)
    f = _random_funnel(10)
    fv = f.at(1.1)
    err = rng.uniform(-0.99, 0.99, (N_DRONES, 3)) * fv.rho
    err_dot = rng.normal(size=(N_DRONES, 3))
    a = error_transform(err, err_dot, fv)
    b = error_transform(err, err_dot, fv, iota_max=0.995)
    for name in ("iota", "eps", "eps_dot", "r", "eta", "mu"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_error_transform_accepts_a_hand_built_funnel_value() -> None:
    fv = FunnelValues(rho=np.array([2.0]), rho_dot=np.array([-1.0]), rho_ddot=np.array([0.5]))
    tr = error_transform(np.array([1.0]), np.array([0.0]), fv)
    # iota = 1/2, r = 1 / (2 * 3/4) = 2/3, eta = 1/2, eps_dot = r * eta * E = 1/3.
    np.testing.assert_allclose(tr.r, [2.0 / 3.0], rtol=1e-15)
    np.testing.assert_allclose(tr.eta, [0.5], rtol=1e-15)
    np.testing.assert_allclose(tr.eps_dot, [1.0 / 3.0], rtol=1e-15)
    np.testing.assert_allclose(tr.eps, [np.log(3.0) / 2.0], rtol=1e-15)
