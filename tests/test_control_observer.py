"""Disturbance observer (ppfc_mj.control.ndo) against first-order tracking theory.

For ``q_ddot = a_model + D`` the observer gives ``D_hat_dot = K_o (D - D_hat)``: a step in ``D``
is tracked as ``1 - exp(-K_o t)``, and a sinusoid ``A sin(w t)`` leaves the steady error
``|D - D_hat| = A w / sqrt(K_o^2 + w^2)`` (the high-pass part of a first-order lag).
"""

from __future__ import annotations

import numpy as np
import pytest

from ppfc_mj.control.laws.observer import DisturbanceObserver


def _run(gain, d_of_t, t_end: float, dt: float, rate0: np.ndarray, seed: int = 0):
    """Feed the observer the plant ``q_ddot = a_model(t) + D(t)``, advanced with the same explicit
    Euler step the observer uses (so the only thing it does not know is ``D``); ``a_model`` is a
    known, time-varying part it is told about. Returns (t, D, D_hat)."""
    rng = np.random.default_rng(seed)
    amp = rng.uniform(0.5, 2.0, rate0.shape)
    freq = rng.uniform(1.0, 5.0, rate0.shape)
    obs = DisturbanceObserver(gain, rate0)
    steps = int(round(t_end / dt))
    times = np.arange(steps + 1) * dt
    d_hat = np.empty((steps + 1, *rate0.shape))
    d_true = np.empty_like(d_hat)
    rate = np.array(rate0, dtype=float)
    for k, t in enumerate(times):
        d_hat[k] = obs.estimate(rate)
        d_true[k] = d_of_t(t)
        a_model = amp * np.cos(freq * t)
        obs.update(a_model, dt)
        rate = rate + dt * (a_model + d_true[k])
    return times, d_true, d_hat


@pytest.mark.parametrize("gain", [50.0, 250.0])
def test_constant_disturbance_is_tracked_as_first_order_lag(gain: float) -> None:
    rng = np.random.default_rng(21)
    d = rng.uniform(-2.0, 2.0, (4, 3))
    d[0, 0] = 0.0  # an axis without disturbance stays at zero
    rate0 = rng.normal(size=(4, 3))
    dt = 1e-4
    t, d_true, d_hat = _run(gain, lambda t: d, 4.0 / gain, dt, rate0)
    np.testing.assert_array_equal(d_hat[0], 0.0)  # xi(0) = q_dot(0)
    for tau_multiple in (1.0, 3.0):
        k = int(round(tau_multiple / gain / dt))
        expected = d * (1.0 - np.exp(-gain * t[k]))
        np.testing.assert_allclose(d_hat[k], expected, rtol=0.02, atol=1e-12)
        # and clearly not yet converged at one time constant
        if tau_multiple == 1.0:
            assert np.all(np.abs(d_hat[k] - d)[d != 0] > 0.3 * np.abs(d[d != 0]))
    assert np.all(np.abs(d_hat[:, 0, 0]) < 1e-9)


def test_observer_converges_to_the_constant() -> None:
    d = np.array([[0.3, -0.7, 1.1]])
    t, _, d_hat = _run(250.0, lambda t: d, 0.2, 1e-4, np.zeros((1, 3)))
    np.testing.assert_allclose(d_hat[-1], d, rtol=1e-9)


def test_sinusoidal_disturbance_leaves_the_lag_error() -> None:
    """``D = 0.1 sin t``: steady error amplitude ``0.1 w / sqrt(K_o^2 + w^2)`` (about 0.1 / K_o).

    One run carries both gains (the gain may be an (n, 3) array)."""
    amp_d, w = 0.1, 1.0
    gains = np.array([[50.0] * 3, [250.0] * 3])
    dt = 1e-4
    t, d_true, d_hat = _run(
        gains,
        lambda t: np.full((2, 3), amp_d * np.sin(w * t)),
        1.0 + 2 * np.pi,
        dt,
        np.zeros((2, 3)),
    )
    steady = t >= 1.0  # >= 50 time constants for both gains
    err = np.abs(d_true[steady] - d_hat[steady]).max(axis=0)  # (2, 3)
    for row, k_o in enumerate((50.0, 250.0)):
        theory = amp_d * w / np.sqrt(k_o**2 + w**2)
        np.testing.assert_allclose(err[row], theory, rtol=0.03)
    # The observer removes the disturbance: error well below its amplitude, and smaller with
    # the larger gain (about 5x).
    assert err[1, 0] < 0.005 * amp_d
    assert 4.5 < err[0, 0] / err[1, 0] < 5.5


def test_disabled_observer_returns_zeros_and_does_not_integrate() -> None:
    rate0 = np.ones((3, 3))
    obs = DisturbanceObserver(250.0, rate0, enabled=False)
    xi0 = obs.xi.copy()
    for k in range(100):
        est = obs.estimate(rate0 + 0.01 * k)
        np.testing.assert_array_equal(est, 0.0)
        obs.update(np.full((3, 3), 5.0), 1e-3)
    np.testing.assert_array_equal(obs.xi, xi0)


def test_gain_broadcast_and_estimate_formula() -> None:
    rate0 = np.zeros((2, 3))
    gain = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    obs = DisturbanceObserver(gain, rate0)
    np.testing.assert_array_equal(obs.gain, gain)
    rate = np.full((2, 3), 0.5)
    np.testing.assert_allclose(obs.estimate(rate), gain * 0.5, rtol=1e-15)
    obs.update(np.ones((2, 3)), 0.1)  # xi += dt (a_model + D_hat)
    np.testing.assert_allclose(obs.xi, 0.1 * (1.0 + gain * 0.5), rtol=1e-15)
    scalar = DisturbanceObserver(7.0, rate0)
    np.testing.assert_array_equal(scalar.gain, np.full((2, 3), 7.0))


@pytest.mark.parametrize("gain_dt", [0.25, 1.5, 2.5, 10.0])
def test_sampled_observer_has_the_continuous_pole_at_any_rate(gain_dt: float) -> None:
    """On a plant sampled every ``dt`` (``v += dt (a + D)``, exact for constant ``a``, ``D``) the
    estimation error shrinks by ``exp(-K dt)`` per step, the continuous observer's pole, and
    the estimate converges to ``D`` without bias, also where explicit Euler with ``K`` itself
    diverges (``K dt >= 2``)."""
    dt = 1e-3
    gain = gain_dt / dt
    d_true, a = np.array([[0.3, -0.2, 0.1]]), np.array([[1.7, 0.4, -9.8]])
    v = np.zeros((1, 3))
    obs = DisturbanceObserver(gain, v, dt=dt)
    errors = []
    for _ in range(200):
        d_hat = obs.estimate(v).copy()
        errors.append(np.abs(d_hat - d_true).max())
        obs.update(a, dt)
        v = v + dt * (a + d_true)
    e = np.array(errors)
    above = np.flatnonzero(e[1:] > 1e-9 * e[0])  # before rounding takes over
    assert above.size >= 1
    np.testing.assert_allclose(e[above + 1] / e[above], np.exp(-gain_dt), rtol=1e-5)
    assert e[-1] < 1e-9


def test_plain_euler_with_the_continuous_gain_diverges_beyond_two() -> None:
    """Why the discrete gain: the same sampled loop with ``K`` as given (no ``dt``) diverges."""
    dt, gain = 1e-3, 2500.0
    v = np.zeros((1, 3))
    obs = DisturbanceObserver(gain, v)
    with np.errstate(all="ignore"):
        for _ in range(200):
            obs.estimate(v)
            obs.update(np.zeros((1, 3)), dt)
            v = v + dt * 0.3
    assert not np.all(np.abs(obs.d_hat) < 10.0)
