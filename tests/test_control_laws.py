"""Position law, attitude law, command filter and the composed controller against theory.

Modules: ppfc_mj.control.laws (command_filter, position, attitude) and ppfc_mj.control.ppfc.
Reading of the laws:
shared/notes/control-law.md. Every closed loop here is integrated by the test itself (no MuJoCo).
"""

from __future__ import annotations

import numpy as np
import pytest

from ppfc_mj.control.base import ControllerContext, Desired, Measurement
from ppfc_mj.control.laws.attitude import attitude_error, attitude_torque, gyroscopic_terms
from ppfc_mj.control.laws.command_filter import CommandFilter
from ppfc_mj.control.laws.funnel import Funnel, error_transform
from ppfc_mj.control.laws.position import (
    MIN_TILT_COS,
    collective_thrust,
    desired_roll_pitch,
    formation_accel_demand,
    sliding_variable,
    virtual_input,
)
from ppfc_mj.control.ppfc import NetworkParams, PPFCGains, PPFController
from ppfc_mj.control.topology import Topology
from ppfc_mj.world.comm import Channel, ChannelSpec

G = 9.8
E3 = np.array([0.0, 0.0, 1.0])


def rotation_zyx(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """``R = Rz(psi) Ry(theta) Rx(phi)`` (body to world), shape ``(n, 3, 3)``, built explicitly."""
    out = np.empty((len(phi), 3, 3))
    for k, (a, b, c) in enumerate(zip(phi, theta, psi, strict=True)):
        rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
        ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
        rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
        out[k] = rz @ ry @ rx
    return out


def thrust_magnitude(u: np.ndarray, euler: np.ndarray, mode: str) -> np.ndarray:
    return collective_thrust(u[:, 0], u[:, 1], u[:, 2], euler[:, 0], euler[:, 1], mode == "norm")


def make_ppfc(topo, funnel, gains, mass, inertia, gravity=G, dt=1e-3) -> PPFController:
    return PPFController(ControllerContext(topo, funnel, mass, inertia, gravity, dt), gains)


def measurement(x, v, euler, rate) -> Measurement:
    return Measurement(x, v, euler, rate, rotation_zyx(euler[:, 0], euler[:, 1], euler[:, 2]))


def desired(x_d, v_d, a_d, yaw, yaw_rate, yaw_accel) -> Desired:
    return Desired(x_d, v_d, a_d, yaw, yaw_rate, yaw_accel)


def paper_topology() -> Topology:
    return Topology.from_edges(
        4, pinning={0: 1.0, 1: 1.0, 3: 1.0}, edges=[(1, 2, 1.0), (2, 1, 1.0)]
    )


# ----------------------------------------------------------------------------- command filter


def _step_response(wn: float, dt: float, t_end: float, zeta: float = 1.0):
    f = CommandFilter(np.zeros(1), wn, zeta, dt)
    n = int(round(t_end / dt))
    hist = np.zeros((n + 1, 3))
    for k in range(n):
        f.update(np.ones(1))
        hist[k + 1] = f.value[0], f.rate[0], f.accel[0]
    return np.arange(n + 1) * dt, hist


def test_command_filter_step_response_matches_critically_damped_solution() -> None:
    wn = 50.0
    errors = []
    for dt in (2e-4, 1e-4):
        t, hist = _step_response(wn, dt, 0.3)
        x = 1.0 - (1.0 + wn * t) * np.exp(-wn * t)
        x_dot = wn**2 * t * np.exp(-wn * t)
        x_ddot = wn**2 * (1.0 - wn * t) * np.exp(-wn * t)
        err = np.abs(hist[:, 0] - x).max()
        errors.append(err)
        assert err < wn * dt  # discretisation error O(wn dt)
        assert np.abs(hist[:, 1] - x_dot).max() < wn * dt * x_dot.max()
        # ``accel`` is evaluated at the state before the step: it is x_ddot one step earlier.
        assert np.abs(hist[1:, 2] - x_ddot[:-1]).max() < wn * dt * wn**2
        assert hist[-1, 0] == pytest.approx(1.0, abs=1e-4)
        assert hist[:, 0].max() <= 1.0 + 1e-12  # critically damped: no overshoot
    # First-order method: halving dt halves the error.
    assert 1.8 < errors[0] / errors[1] < 2.2


def test_command_filter_rate_and_accel_are_derivatives_of_value() -> None:
    wn, dt = 60.0, 1e-4
    f = CommandFilter(np.array([0.1, -0.2]), wn, 1.0, dt)
    n = 3000
    values, rates, accels = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
    for k in range(n):
        t = k * dt  # a smooth command that starts where the filter rests
        f.update(np.array([0.1 + 0.3 * np.sin(7 * t), -0.2 + 0.1 * (1 - np.cos(5 * t))]))
        values[k], rates[k], accels[k] = f.value, f.rate, f.accel
    # The documented scheme (semi-implicit Euler) exactly: the new rate moves the value and the
    # reported accel moves the rate.
    np.testing.assert_allclose(np.diff(values, axis=0), dt * rates[1:], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(np.diff(rates, axis=0), dt * accels[1:], rtol=1e-9, atol=1e-12)
    rate_fd = (values[2:] - values[:-2]) / (2 * dt)
    np.testing.assert_allclose(rates[1:-1], rate_fd, atol=0.01 * np.abs(rates).max())
    accel_fd = (rates[2:] - rates[:-2]) / (2 * dt)
    np.testing.assert_allclose(accels[1:-1], accel_fd, atol=0.02 * np.abs(accels).max())


@pytest.mark.parametrize("wn_dt", [1.0, 1.5, 10.0])
def test_command_filter_rejects_too_fast_settings(wn_dt: float) -> None:
    with pytest.raises(ValueError, match="wn\\*dt"):
        CommandFilter(np.zeros(2), wn_dt / 1e-3, 1.0, 1e-3)


JURY_LIMIT = 2.0 * (np.sqrt(2.0) - 1.0)  # 0.828 for zeta = 1


def _filter_response(wn_dt: float, steps: int = 2000) -> float:
    """The semi-implicit scheme itself (the filter law, no constructor check) on a unit step:
    the largest ``|value - 1|`` over the last 100 steps."""
    from ppfc_mj.control.laws.command_filter import filter_step

    dt, value, rate, tail = 1e-3, 0.0, 0.0, []
    with np.errstate(all="ignore"):
        for k in range(steps):
            value, rate, _ = filter_step(value, rate, 1.0, wn_dt / dt, 1.0, dt)
            if k >= steps - 100:
                tail.append(abs(value - 1.0))
    return float(np.nanmax(tail)) if np.all(np.isfinite(tail)) else np.inf


@pytest.mark.parametrize("wn_dt", [0.5, 0.8, 0.82])
def test_command_filter_accepted_settings_are_stable(wn_dt: float) -> None:
    """Semi-implicit Euler for this filter has the step matrix ``[[1 - a^2, h (1 - 2 z a)],
    [-wn a, 1 - 2 z a]]`` (``a = wn dt``); Jury's test gives stability iff
    ``a < 2 (sqrt(1 + z^2) - z)``: 0.828 for ``z = 1``, not 1. Below it the constructor
    accepts and the filter settles."""
    dt = 1e-3
    f = CommandFilter(np.zeros(1), wn_dt / dt, 1.0, dt)
    for _ in range(2000):
        f.update(np.ones(1))
    assert abs(f.value[0] - 1.0) < 1e-6
    assert _filter_response(wn_dt) < 1e-6


@pytest.mark.parametrize("wn_dt", [0.84, 0.9, 0.95])
def test_command_filter_is_refused_where_the_scheme_diverges(wn_dt: float) -> None:
    """Just above Jury's limit the scheme itself diverges, and the constructor refuses it."""
    assert wn_dt > JURY_LIMIT
    assert _filter_response(wn_dt) > 1.0
    with pytest.raises(ValueError, match="wn\\*dt"):
        CommandFilter(np.zeros(1), wn_dt / 1e-3, 1.0, 1e-3)


# ----------------------------------------------------------------------------- position law


def test_desired_roll_pitch_inverts_zyx_thrust_direction() -> None:
    rng = np.random.default_rng(41)
    n = 300
    lim = np.deg2rad(60.0)
    phi = rng.uniform(-lim, lim, n)
    theta = rng.uniform(-lim, lim, n)
    psi = rng.uniform(-np.pi, np.pi, n)
    u1 = rng.uniform(0.5, 30.0, n)
    u = u1[:, None] * rotation_zyx(phi, theta, psi)[:, :, 2]  # U1 R e3
    phi_d, theta_d = desired_roll_pitch(u[:, 0], u[:, 1], u[:, 2], psi)
    np.testing.assert_allclose(phi_d, phi, rtol=0, atol=1e-9)
    np.testing.assert_allclose(theta_d, theta, rtol=0, atol=1e-9)
    euler = np.column_stack([phi_d, theta_d, psi])
    np.testing.assert_allclose(thrust_magnitude(u, euler, "paper"), u1, rtol=1e-9)
    np.testing.assert_allclose(thrust_magnitude(u, euler, "norm"), np.linalg.norm(u, axis=1))
    np.testing.assert_allclose(thrust_magnitude(u, euler, "norm"), u1, rtol=1e-12)
    # Reassembling the rotation from the returned angles gives back the demanded force.
    back = u1[:, None] * rotation_zyx(phi_d, theta_d, psi)[:, :, 2]
    np.testing.assert_allclose(back, u, atol=1e-9 * u1.max())


def test_paper_thrust_uses_measured_angles() -> None:
    u = np.array([[0.0, 0.0, 10.0], [0.0, 0.0, 10.0], [0.0, 0.0, 10.0]])
    euler = np.array([[0.0, 0.0, 0.0], [np.pi / 3, 0.0, 0.0], [1.55, 1.55, 0.0]])
    u1 = thrust_magnitude(u, euler, "paper")
    np.testing.assert_allclose(u1[:2], [10.0, 20.0], rtol=1e-12)
    assert MIN_TILT_COS == 0.1
    assert u1[2] == pytest.approx(10.0 / 0.1)  # cos phi cos theta floored at 0.1


def test_virtual_input_makes_the_model_plant_accelerate_as_demanded() -> None:
    """Plugged into the position model ``X_ddot = u_s / m + f1 + nn + D`` with the estimates
    exact (``nn + D`` what the networks and the observer say), the virtual input gives
    ``X_ddot = X_d_ddot + X_tilde_ddot_des``; at rest with no estimates it is ``m g`` upward."""
    rng = np.random.default_rng(42)
    n = 4
    mass = rng.uniform(0.5, 2.0, n)
    zeros = np.zeros((n, 3))
    hover = virtual_input(zeros, zeros, zeros, zeros, G * E3, mass[:, None])
    np.testing.assert_allclose(hover, mass[:, None] * G * E3, rtol=1e-15)  # thrust up, +g
    a_ref, acc, nn, dh = (rng.normal(size=(n, 3)) for _ in range(4))
    before = [a.copy() for a in (a_ref, acc, nn, dh)]
    u = virtual_input(a_ref, acc, nn, dh, G * E3, mass[:, None])
    plant_accel = u / mass[:, None] + np.array([0.0, 0.0, -G]) + nn + dh
    np.testing.assert_allclose(plant_accel, a_ref + acc, rtol=1e-12, atol=1e-12)
    for a, b in zip((a_ref, acc, nn, dh), before, strict=True):
        np.testing.assert_array_equal(a, b)  # inputs untouched


def test_formation_accel_demand_gives_the_target_sliding_dynamics() -> None:
    """``S_dot = Kp1 eps_dot + r E_ddot + mu`` must equal ``-Kp2 S - beta tanh(S / o)``."""
    rng = np.random.default_rng(43)
    shape = (6, 3)
    s, eps_dot, mu = (rng.normal(0.0, 2.0, shape) for _ in range(3))
    r = rng.uniform(0.5, 50.0, shape)
    kp1, kp2 = rng.uniform(0.5, 3.0, 3), rng.uniform(0.4, 10.0, 3)
    beta, width = 0.7, 0.4
    e_ddot = formation_accel_demand(s, eps_dot, r, mu, kp1, kp2, beta, width)
    s_dot = kp1 * eps_dot + r * e_ddot + mu
    np.testing.assert_allclose(s_dot, -kp2 * s - beta * np.tanh(s / width), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(sliding_variable(kp1, s, eps_dot), kp1 * s + eps_dot, rtol=1e-15)


def _closed_loop_error(
    e0, e_dot0, funnel, kp1, kp2, beta, width, t_end, dt, dist=0.0, stop_at=0.999
):
    """RK4 on ``E_ddot = E_ddot_des(E, E_dot, t) + dist`` (dist: a constant E-space disturbance),
    stopped early once ``|iota|`` reaches ``stop_at`` (the controller's breach clamp).

    Returns times, S along the run, and max |iota|."""

    def deriv(t, e, ed):
        tr = error_transform(e, ed, funnel.at(t))
        s = sliding_variable(kp1, tr.eps, tr.eps_dot)
        return ed, formation_accel_demand(s, tr.eps_dot, tr.r, tr.mu, kp1, kp2, beta, width) + dist

    def sliding(t, e, ed):
        tr = error_transform(e, ed, funnel.at(t))
        return sliding_variable(kp1, tr.eps, tr.eps_dot), np.abs(tr.iota).max()

    e, ed = np.array(e0, float), np.array(e_dot0, float)
    n = int(round(t_end / dt))
    s_hist, iota_max = np.zeros((n + 1, *e.shape)), 0.0
    for k in range(n + 1):
        t = k * dt
        s_hist[k], im = sliding(t, e, ed)
        iota_max = max(iota_max, im)
        if im >= stop_at or k == n:
            return np.arange(k + 1) * dt, s_hist[: k + 1], iota_max
        k1 = deriv(t, e, ed)
        k2 = deriv(t + dt / 2, e + dt / 2 * k1[0], ed + dt / 2 * k1[1])
        k3 = deriv(t + dt / 2, e + dt / 2 * k2[0], ed + dt / 2 * k2[1])
        k4 = deriv(t + dt, e + dt * k3[0], ed + dt * k3[1])
        e = e + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        ed = ed + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    raise AssertionError("unreachable")


def _sliding_ode(s0, kp2, beta, width, times):
    """The target ``S_dot = -Kp2 S - beta tanh(S / o)`` by RK4 on the same grid."""

    def f(s):
        return -kp2 * s - beta * np.tanh(s / width)

    out = np.zeros((len(times), *s0.shape))
    out[0] = s0
    dt = times[1] - times[0]
    for k in range(len(times) - 1):
        s = out[k]
        k1 = f(s)
        k2 = f(s + dt / 2 * k1)
        k3 = f(s + dt / 2 * k2)
        k4 = f(s + dt * k3)
        out[k + 1] = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return out


def test_position_law_closes_the_loop_in_error_space() -> None:
    """Integrating ``E_ddot = E_ddot_des`` reproduces the target sliding dynamics, and the
    error stays in the funnel while it converges."""
    rng = np.random.default_rng(44)
    shape = (4, 3)
    funnel = Funnel(np.full(shape, 1.0), np.full(shape, 0.1), np.full(shape, 1.5))
    e0 = rng.uniform(-0.7, 0.7, shape)
    e_dot0 = rng.normal(0.0, 1.0, shape)
    kp1, kp2 = np.array([2.0, 2.0, 1.0]), np.array([10.0, 1.0, 0.4])
    beta, width = 0.5, 0.5
    t, s, iota_max = _closed_loop_error(e0, e_dot0, funnel, kp1, kp2, beta, width, 4.0, 2e-3)
    assert t[-1] == pytest.approx(4.0) and iota_max < 1.0
    target = _sliding_ode(s[0], kp2, beta, width, t)
    np.testing.assert_allclose(s, target, atol=1e-7 * np.abs(s[0]).max())
    assert np.abs(s[-1]).max() < 0.25 * np.abs(s[0]).max()


def _steady_iota(q: float, kp1: float, kp2: float, beta: float, width: float, rho_inf: float):
    """Stable equilibrium of the loop under an uncompensated constant E-space disturbance ``q``:
    ``E_ddot_des = -q`` with eps_dot = mu = 0, i.e.
    ``rho_inf (1 - iota^2) (Kp2 Kp1 atanh(iota) + beta tanh(Kp1 atanh(iota) / o)) = q``.
    The left side rises from 0 to a peak and falls back to 0 at |iota| = 1: the smaller root is
    the stable one; beyond the peak there is none (returns None)."""

    def g(i):
        a = np.arctanh(i)
        return rho_inf * (1 - i * i) * (kp2 * kp1 * a + beta * np.tanh(kp1 * a / width))

    grid = np.linspace(0.0, 0.99999, 100001)
    peak = grid[np.argmax(g(grid))]
    if abs(q) >= g(peak):
        return None
    lo, hi = 0.0, peak
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(mid) < abs(q) else (lo, mid)
    return np.sign(q) * 0.5 * (lo + hi), g(peak)


def test_uncompensated_disturbance_margin_of_the_position_law() -> None:
    """Under this reading of the law the restoring E-space acceleration is proportional to
    ``1 / r = rho (1 - iota^2)`` and vanishes at the funnel boundary, so an uncompensated
    constant disturbance is held only below a finite margin (the peak of the curve above).
    Below it the error settles where theory says; above it the error runs into the funnel
    boundary (eps blows up: r grows like cosh^2 eps)."""
    kp1, kp2, beta, width, rho_inf = 2.0, 5.0, 0.5, 0.5, 0.2
    shape = (1, 3)
    funnel = Funnel(np.full(shape, 0.5), np.full(shape, rho_inf), np.full(shape, 3.0))
    _, margin = _steady_iota(0.1, kp1, kp2, beta, width, rho_inf)
    assert margin == pytest.approx(0.954, abs=2e-3)
    q = np.array([[0.3, -0.6, 0.8]]) * margin
    t, s, iota_max = _closed_loop_error(
        np.zeros(shape), np.zeros(shape), funnel, kp1, kp2, beta, width, 10.0, 5e-3, dist=q
    )
    assert t[-1] == pytest.approx(10.0) and iota_max < 1.0
    iota_theory = np.array([_steady_iota(v, kp1, kp2, beta, width, rho_inf)[0] for v in q[0]])
    eps = np.arctanh(iota_theory)
    np.testing.assert_allclose(s[-1, 0], kp1 * eps, rtol=1e-5)  # S = Kp1 eps at rest
    q_over = np.full(shape, 1.05 * margin)
    t, _, iota_max = _closed_loop_error(
        np.zeros(shape), np.zeros(shape), funnel, kp1, kp2, beta, width, 10.0, 5e-3, dist=q_over
    )
    assert iota_max >= 0.999 and t[-1] < 10.0  # runs into the breach clamp


# ----------------------------------------------------------------------------- composed controller


def _hover_scene(seed: int, observer: bool):
    rng = np.random.default_rng(seed)
    n = 4
    topo = paper_topology()
    shape = (n, 3)
    funnel = Funnel(np.full(shape, 1.0), np.full(shape, 0.2), np.full(shape, 2.0))
    gains = PPFCGains(
        kp1=(2.0, 2.0, 2.0),
        kp2=(5.0, 5.0, 5.0),
        observer_enabled=observer,
        network=NetworkParams(enabled=False),
        filter_frequency=200.0,
    )
    mass = np.array([1.0, 1.2, 0.8, 1.1])
    inertia = np.tile([0.0075, 0.0075, 0.013], (n, 1))
    dt = 2e-3
    ctrl = make_ppfc(topo, funnel, gains, mass, inertia, G, dt)
    offsets = np.array([[0.0, 0, 0], [-0.4, 0, 0], [-0.8, 0, 0], [-1.2, 0, 0]])
    x_d = np.array([0.5, -0.3, 1.0]) + offsets
    x0 = x_d + rng.uniform(-0.15, 0.15, shape)
    return ctrl, topo, x_d, x0, dt


def _fly(ctrl, x_d, x0, dt, t_end, disturbance, yaw=0.3):
    """Point masses ``X_ddot = U1 R e3 / m - g e3 + D`` with perfect attitude: the measured
    attitude is the controller's (filtered) desired attitude from the previous step. ``D`` goes
    to the plant only."""
    n = x0.shape[0]
    x, v = x0.copy(), np.zeros_like(x0)
    euler = np.zeros((n, 3))
    euler[:, 2] = yaw
    zeros, yaw_v = np.zeros((n, 3)), np.full(n, yaw)
    steps = int(round(t_end / dt))
    log = {"t": [], "E": [], "rho": [], "x_tilde": [], "d_hat": [], "d": [], "iota": []}
    for k in range(steps):
        t = k * dt
        meas = measurement(x, v, euler, zeros)
        wrench = ctrl.compute(
            t, meas, desired(x_d, zeros, zeros, yaw_v, np.zeros(n), np.zeros(n))
        ).copy()
        rot = meas.rotation
        ctrl.commit(wrench, meas)
        d = disturbance(t)
        tel = ctrl.tel
        log["t"].append(t)
        log["E"].append(tel.formation_error.copy())
        log["rho"].append(tel.funnel.copy())
        log["iota"].append(np.abs(tel.iota).max())
        log["x_tilde"].append(x - x_d)
        log["d_hat"].append(tel.d_hat_position.copy())
        log["d"].append(d)
        accel = wrench[:, :1] * rot[:, :, 2] / ctrl.mass[:, None] - G * E3 + d
        v = v + dt * accel
        x = x + dt * v
        euler = tel.euler_desired.copy()
    return {k: np.asarray(val) for k, val in log.items()}


D_CONST = np.array([[0.2, -0.1, 0.15], [-0.15, 0.2, -0.1], [0.1, 0.1, 0.2], [0.05, -0.2, -0.1]])


def test_controller_with_observer_rejects_the_disturbance() -> None:
    ctrl, topo, x_d, x0, dt = _hover_scene(45, observer=True)
    amp = 0.1

    def dist(t):
        return D_CONST + amp * np.sin(t)

    log = _fly(ctrl, x_d, x0, dt, 7.0, dist)
    assert log["iota"].max() < 1.0 and not ctrl.breach.any()
    # E = H X~ throughout (telemetry is the formation error of the measured states).
    np.testing.assert_allclose(log["E"], topo.formation_error(log["x_tilde"]), atol=1e-12)
    late = log["t"] >= 2.0
    # The sampled observer follows the disturbance as the discrete first-order filter
    # d_{k+1} = a d_k + (1 - a) D(t_k), a = exp(-K dt): on D = amp sin(t) its error amplitude
    # is amp |(1 - a) z^-1 / (1 - a z^-1) - 1| at z = exp(j dt), about amp dt / (1 - a).
    a = np.exp(-250.0 * dt)
    z_inv = np.exp(-1j * dt)
    theory = amp * abs((1 - a) * z_inv / (1 - a * z_inv) - 1)
    obs_err = np.abs(log["d"][late] - log["d_hat"][late]).max()
    print(f"observer error {obs_err:.4e}, theory {theory:.4e}")
    assert obs_err < 1.05 * theory
    # With the disturbance compensated the formation converges far inside the funnel.
    assert np.abs(log["x_tilde"][-1]).max() < 1e-3
    assert np.abs(log["E"][late]).max() < 0.05 * log["rho"][-1].min()


def test_controller_without_observer_settles_where_theory_says() -> None:
    """No observer, no network: ``E_ddot_des = -H D`` at rest, so each element settles at the
    stable root of ``rho_inf (1 - iota^2)(Kp2 Kp1 atanh iota + beta tanh(Kp1 atanh iota / o))
    = (H D)``."""
    ctrl, topo, x_d, x0, dt = _hover_scene(46, observer=False)
    log = _fly(ctrl, x_d, x0, dt, 8.0, lambda t: D_CONST)
    assert log["iota"].max() < 1.0
    np.testing.assert_array_equal(log["d_hat"], 0.0)
    q = topo.coupling @ D_CONST
    iota_theory = np.vectorize(lambda v: _steady_iota(v, 2.0, 5.0, 0.5, 0.5, 0.2)[0])(q)
    np.testing.assert_allclose(log["E"][-1] / 0.2, iota_theory, atol=2e-5)
    # The offset is real (the check above is not trivially satisfied by E = 0).
    assert np.abs(log["E"][-1]).max() > 0.005


def test_distributed_coupling_converges_to_the_inverse() -> None:
    """At a frozen state the distributed variant (h_ii and the neighbours' last accelerations
    over a perfect channel, a Jacobi iteration) reaches the same thrust as ``H^-1``."""
    rng = np.random.default_rng(47)
    n = 4
    shape = (n, 3)
    funnel = Funnel(np.full(shape, 1.0), np.full(shape, 0.2), np.full(shape, 1.0))
    args = dict(mass=np.ones(n), inertia=np.ones(shape), gravity=G, dt=1e-3)
    inv = make_ppfc(paper_topology(), funnel, PPFCGains(coupling="inverse"), **args)
    dist = make_ppfc(paper_topology(), funnel, PPFCGains(coupling="distributed"), **args)
    channel = Channel(ChannelSpec.of(paper_topology().coupling, 1e-3))
    x, v = rng.uniform(-0.1, 0.1, shape), rng.uniform(-0.1, 0.1, shape)
    euler = rng.uniform(-0.1, 0.1, shape)
    zeros = np.zeros(shape)
    meas = measurement(x, v, euler, zeros)
    want = desired(zeros, zeros, zeros, np.zeros(n), np.zeros(n), np.zeros(n))
    ref = inv.compute(0.5, meas, want)[:, 0].copy()
    for c in range(80):
        meas.received = channel.exchange(c, np.hstack([x, v, dist.coupled_accel]))
        u1 = dist.compute(0.5, meas, want)[:, 0].copy()
    np.testing.assert_allclose(u1, ref, rtol=1e-9)


def test_controller_flags_a_breach_and_stays_finite() -> None:
    n = 4
    shape = (n, 3)
    funnel = Funnel(np.full(shape, 0.5), np.full(shape, 0.2), np.full(shape, 1.0))
    ctrl = make_ppfc(paper_topology(), funnel, PPFCGains(), np.ones(n), np.ones(shape), G, 1e-3)
    x = np.zeros(shape)
    x[3, 1] = 0.6  # drone 3 (pinned, no neighbours): E_3y = 0.6 > rho = 0.5
    zeros = np.zeros(shape)
    wrench = ctrl.compute(
        0.0, measurement(x, zeros, zeros, zeros), desired(zeros, zeros, zeros, *np.zeros((3, n)))
    )
    expected = np.zeros(shape, bool)
    expected[3, 1] = True
    np.testing.assert_array_equal(ctrl.breach, expected)
    assert np.all(np.isfinite(wrench))
    assert ctrl.tel.iota[3, 1] == pytest.approx(1.2)  # reported unclamped


# ----------------------------------------------------------------------------- attitude law


def test_attitude_torque_gives_the_target_sliding_dynamics() -> None:
    """Plant model ``Xi_ddot = u_r / I + f2 + nn + D_hat`` (what the law compensates) gives
    ``S_a_dot = Ka1 e_dot + e_ddot = -Ka2 S_a - beta tanh(S_a / o)``; first with zero network
    and observer, then with random ones."""
    rng = np.random.default_rng(48)
    n = 5
    inertia = rng.uniform(0.005, 1.5, (n, 3))
    ka1, ka2 = np.array([2.0, 2.0, 2.0]), np.array([20.0, 50.0, 30.0])
    beta, width = 0.5, 0.5
    for with_estimates in (False, True):
        e = rng.uniform(-0.5, 0.5, (n, 3))
        e_dot = rng.normal(0.0, 1.0, (n, 3))
        xi_d_ddot = rng.normal(0.0, 3.0, (n, 3))
        xi_dot = rng.normal(0.0, 2.0, (n, 3))
        f2 = gyroscopic_terms(xi_dot, inertia)
        nn = rng.normal(size=(n, 3)) if with_estimates else np.zeros((n, 3))
        d_hat = rng.normal(size=(n, 3)) if with_estimates else np.zeros((n, 3))
        u_r, s_a = attitude_torque(
            e, e_dot, xi_d_ddot, f2, nn, d_hat, inertia, ka1, ka2, beta, width
        )
        np.testing.assert_allclose(s_a, ka1 * e + e_dot, rtol=1e-15)
        xi_ddot = u_r / inertia + f2 + nn + d_hat
        e_ddot = xi_ddot - xi_d_ddot
        s_a_dot = ka1 * e_dot + e_ddot
        target = -ka2 * s_a - beta * np.tanh(s_a / width)
        np.testing.assert_allclose(s_a_dot, target, rtol=1e-10, atol=1e-10)


def test_gyroscopic_terms_are_the_rigid_bodys_at_level_attitude() -> None:
    """At level attitude Euler rates are body rates, and Euler's equation without torque gives
    ``omega_dot = -J^-1 (omega x J omega)``: the paper's ``f2`` must be exactly that there."""
    rng = np.random.default_rng(49)
    n = 6
    rates = rng.normal(size=(n, 3))
    inertia = rng.uniform(0.01, 2.0, (n, 3))
    f2 = gyroscopic_terms(rates, inertia)
    for i in range(n):
        j = np.diag(inertia[i])
        expected = -np.linalg.solve(j, np.cross(rates[i], j @ rates[i]))
        np.testing.assert_allclose(f2[i], expected, rtol=1e-12, atol=1e-14)
    # A spherical body has no gyroscopic coupling.
    np.testing.assert_array_equal(gyroscopic_terms(rates, np.ones((n, 3))), 0.0)
    # Hand-checked: pure roll and yaw rates on a flat body.
    f2 = gyroscopic_terms(np.array([[1.0, 0.0, 2.0]]), np.array([[1.0, 2.0, 4.0]]))
    np.testing.assert_allclose(f2, [[0.0, 1.0 * 2.0 * (4.0 - 1.0) / 2.0, 0.0]])


def test_attitude_error_wraps_angles() -> None:
    deg = np.deg2rad
    euler = deg(np.array([[179.0, -179.0, 10.0]]))
    euler_d = deg(np.array([[-179.0, 179.0, 5.0]]))
    # 179 - (-179) = 358 deg, i.e. -2 deg the short way; -179 - 179 = -358 deg, i.e. +2 deg.
    np.testing.assert_allclose(attitude_error(euler, euler_d), deg([[-2.0, 2.0, 5.0]]), atol=1e-12)
    rng = np.random.default_rng(50)
    a, b = rng.uniform(-10, 10, (100, 3)), rng.uniform(-10, 10, (100, 3))
    e = attitude_error(a, b)
    assert np.all(e >= -np.pi) and np.all(e <= np.pi)
    k = (a - b - e) / (2 * np.pi)
    np.testing.assert_allclose(k, np.round(k), atol=1e-9)  # same angle modulo 2 pi


def test_a_strong_downward_demand_keeps_the_attitude_flyable() -> None:
    """Demanding 30 m/s^2 downward and a sideways pull: the desired attitude is taken from the
    vertical thrust floored at the documented fraction of m g and tilts at the maximum, where
    the raw inversion asked for a drone on its side; U1 stays the paper's u_z / (c_phi c_theta)
    (downward for these ideal rotors)."""
    n, shape = 4, (4, 3)
    funnel = Funnel(np.full(shape, 3.0), np.full(shape, 0.2), np.full(shape, 1.0))
    gains = PPFCGains(max_tilt_deg=60.0, min_vertical_thrust=0.2)
    mass = np.array([1.0, 1.5, 0.8, 1.2])
    ctrl = make_ppfc(paper_topology(), funnel, gains, mass, np.ones(shape))
    zeros = np.zeros(shape)
    accel = np.tile([4.0, 0.0, -30.0], (n, 1))
    u1 = ctrl.compute(
        0.0, measurement(zeros, zeros, zeros, zeros),
        desired(zeros, zeros, accel, *np.zeros((3, n))),
    )[:, 0]  # fmt: skip
    command = ctrl.tel.euler_command
    tilt = np.degrees(np.arccos(np.cos(command[:, 0]) * np.cos(command[:, 1])))
    np.testing.assert_allclose(tilt, 60.0, atol=1e-9)
    np.testing.assert_allclose(u1, mass * (G - 30.0), rtol=1e-12)  # paper thrust, level drones
    np.testing.assert_allclose(command[:, 0], 0.0, atol=1e-12)  # the pull is along x: pitch
    assert np.all(command[:, 1] > 0)


def test_a_feasible_demand_is_left_alone() -> None:
    from ppfc_mj.control.laws.position import limit_thrust_vector

    rng = np.random.default_rng(51)
    ux, uy = rng.normal(0, 2, 100), rng.normal(0, 2, 100)
    uz = rng.uniform(5, 20, 100)
    tan = np.tan(np.radians(75))
    inside = np.hypot(ux, uy) < uz * tan
    out = limit_thrust_vector(ux, uy, uz, 0.98, tan)
    for a, b in zip(out, (ux, uy, uz), strict=True):
        np.testing.assert_array_equal(np.asarray(a)[inside], b[inside])


@pytest.mark.parametrize("option", ["reference", "measured"])
def test_roll_pitch_inversion_with_the_measured_or_the_reference_yaw(option) -> None:
    """A drone 30 deg off its yaw reference and a horizontal demand: inverted with the measured
    yaw, the desired roll and pitch point the thrust ``R(phi_d, theta_d, psi) e3`` along the
    demanded force for the yaw the drone really has; with the reference yaw (the paper's form)
    they point it elsewhere."""
    n, shape = 4, (4, 3)
    funnel = Funnel(np.full(shape, 3.0), np.full(shape, 0.2), np.full(shape, 1.0))
    gains = PPFCGains(roll_pitch_yaw=option)
    ctrl = make_ppfc(paper_topology(), funnel, gains, np.ones(n), np.ones(shape))
    euler = np.zeros(shape)
    euler[:, 2] = np.radians(30.0)  # measured yaw; the reference yaw is 0
    zeros = np.zeros(shape)
    accel = np.tile([2.0, -1.0, 0.0], (n, 1))
    ctrl.compute(0.0, measurement(zeros, zeros, euler, zeros),
                 desired(zeros, zeros, accel, *np.zeros((3, n))))  # fmt: skip
    cmd = ctrl.tel.euler_command
    thrust_dir = rotation_zyx(cmd[:, 0], cmd[:, 1], euler[:, 2])[:, :, 2]
    demand = np.array([2.0, -1.0, G]) / np.linalg.norm([2.0, -1.0, G])
    misalignment = np.degrees(np.arcsin(np.linalg.norm(np.cross(thrust_dir, demand), axis=1)))
    if option == "measured":
        np.testing.assert_allclose(misalignment, 0.0, atol=1e-9)
    else:
        assert np.all(misalignment > 3.0)


def test_rigid_body_torque_gives_the_demanded_euler_acceleration() -> None:
    """Independent rigid-body dynamics (omega = T^-1 Xi_dot, Euler's equation with np.cross,
    Xi_ddot = T omega_dot + T_dot omega with T_dot by central differences): the torque of the
    rigid-body form produces exactly the demanded Euler-angle acceleration, and
    rigid_body_euler_accel inverts it; the paper's I a does not, away from level attitude."""
    from ppfc_mj.control.laws.attitude import rigid_body_euler_accel, rigid_body_torque
    from ppfc_mj.rotation import euler_rate_matrix

    rng = np.random.default_rng(52)
    for _ in range(20):
        xi = rng.uniform(-0.6, 0.6, 3)
        xi_dot = rng.normal(0, 1.5, 3)
        a = rng.normal(0, 5, 3)
        inertia = rng.uniform(0.005, 2.0, 3)
        tau = np.array(rigid_body_torque(*a, xi[0], xi[1], *xi_dot, *inertia))
        t = euler_rate_matrix(xi)
        omega = np.linalg.solve(t, xi_dot)
        j = np.diag(inertia)
        omega_dot = np.linalg.solve(j, tau - np.cross(omega, j @ omega))
        h = 1e-6
        t_dot = (euler_rate_matrix(xi + h * xi_dot) - euler_rate_matrix(xi - h * xi_dot)) / (2 * h)
        xi_ddot = t @ omega_dot + t_dot @ omega
        np.testing.assert_allclose(xi_ddot, a, rtol=1e-6, atol=1e-6)
        back = rigid_body_euler_accel(*tau, xi[0], xi[1], *xi_dot, *inertia)
        np.testing.assert_allclose(back, a, rtol=1e-10, atol=1e-10)
        paper = inertia * a  # the paper's torque for the same demand
        paper_dot = t @ np.linalg.solve(j, paper - np.cross(omega, j @ omega)) + t_dot @ omega
        assert np.abs(paper_dot - a).max() > 1e-3
