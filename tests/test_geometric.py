"""The geometric baseline (``controller.kind: geometric``): its laws, the rule's gains, both
backends, and closed-loop runs against the linear and nonlinear theory of Lee et al.'s law.

Theory used (``docs/baselines.md, geometric``): with ``Omega_d`` and ``Omega_d_dot`` the exact
derivatives of ``R_d`` the attitude error obeys ``J e_Omega_dot = -k_R e_R - k_Omega e_Omega``
(Lee et al., CDC 2010), which for an error about one axis is the damped pendulum
``psi_ddot + komega psi_dot + kr sin(psi) = 0``; each translational axis is the PD loop
``x_ddot = -kx x - kv x_dot``, with the command filter (``wn = 50 rad/s``) between the thrust
vector and the thrust direction on x and y.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ppfc_mj import load_scenario, simulate
from ppfc_mj.control.base import controller_class
from ppfc_mj.control.laws.geometric import attitude_errors, command_frame, desired_frame
from ppfc_mj.rotation import euler_zyx_to_matrix, quat_wxyz_to_matrix
from ppfc_mj.runspec import build
from ppfc_mj.scenario.schema import ControllerConfig

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
GEOMETRIC = "controller.kind=geometric"
QUIET = ["truth.force=[]", "truth.torque=[]", "truth.linear_drag=0", "truth.angular_drag=0"]
WN, ZETA = 50.0, 1.0  # the command filter of the shipped scenarios
RULE = {  # the rule on the paper's gains: l1 l2 and l1 + l2 of the PPF poles
    "kx": (22.0, 4.0, 1.4), "kv": (13.0, 4.0, 2.4),
    "kr": (42.0, 102.0, 62.0), "komega": (23.0, 53.0, 33.0),
}  # fmt: skip


LEE = [GEOMETRIC, "controller.geometric.defaults=ppf_poles", "controller.thrust_mapping=projected"]
"""Lee et al.'s law as written (``f = u . R e3``) with the rule's gains, whose closed-form poles
the theory checks below use; the shipped defaults (RotorPy's gains, the shared thrust mapping)
are checked in ``test_rotorpy_defaults`` and ``tests/test_baselines.py``."""


def run(name: str, *overrides: str):
    return simulate(load_scenario(SCENARIOS / f"{name}.yaml", [*LEE, *overrides]),
                    progress=False)  # fmt: skip


# --- linear and pendulum theory


def _expm(a: np.ndarray) -> np.ndarray:
    """``exp(a)`` by scaling and squaring of the Taylor series (small matrices)."""
    k = max(0, int(np.ceil(np.log2(max(np.abs(a).sum(axis=1).max(), 1e-300) / 0.1))))
    a = a / 2.0**k
    term, out = np.eye(len(a)), np.eye(len(a))
    for j in range(1, 20):
        term = term @ a / j
        out = out + term
    for _ in range(k):
        out = out @ out
    return out


def _response(a: np.ndarray, s0: np.ndarray, t: np.ndarray) -> np.ndarray:
    """First state of ``s_dot = a s`` from ``s0`` at the equally spaced times ``t``."""
    phi, s, out = _expm(a * (t[1] - t[0])), s0, [s0[0]]
    for _ in t[1:]:
        s = phi @ s
        out.append(s[0])
    return np.array(out)


def horizontal_error(kx, kv, kr, komega, x0, t):
    """Linearized x (or y) error of a drone started level and at rest ``x0`` off: state
    ``[x, x_dot, u_c, u_c_dot, a_e, a_e_dot]``; ``u_c`` the filtered demand ``-kx x - kv x_dot``
    (accelerations), ``a_e = g (tilt - tilt_c)`` the attitude error, which decays on its own
    (``a_e_ddot = -kr a_e - komega a_e_dot``, full feedforward) from ``-u_c(0)`` (level start)."""
    a = np.zeros((6, 6))
    a[0, 1] = a[1, 2] = a[1, 4] = a[2, 3] = a[4, 5] = 1.0
    a[3] = [-WN * WN * kx, -WN * WN * kv, -WN * WN, -2 * ZETA * WN, 0, 0]
    a[5, 4:] = [-kr, -komega]
    return _response(a, np.array([x0, 0, -kx * x0, 0, kx * x0, 0]), t)


def vertical_error(kx, kv, z0, t):
    return _response(np.array([[0.0, 1.0], [-kx, -kv]]), np.array([z0, 0.0]), t)


def settle_time(t: np.ndarray, err: np.ndarray, band: float) -> float:
    """Last time ``|err| > band``."""
    return float(t[np.flatnonzero(np.abs(err) > band)[-1]])


def pendulum_times(kr: float, komega: float, psi0: float, bounds, dt: float = 1e-4) -> list:
    """Last time ``|psi| > b`` for each bound of ``psi_ddot = -kr sin psi - komega psi_dot``."""
    psi, rate, t, last = psi0, 0.0, 0.0, [0.0] * len(bounds)
    while t < 12.0:
        rate += dt * (-kr * np.sin(psi) - komega * rate)
        psi += dt * rate
        t += dt
        last = [t if abs(psi) > b else lt for b, lt in zip(bounds, last, strict=True)]
    return last


def rotation_angle(rot_a: np.ndarray, rot_b: np.ndarray) -> np.ndarray:
    """Angle (rad) of ``rot_a^T rot_b`` for ``(T, 3, 3)`` rotations."""
    cos = (np.einsum("tij,tij->t", rot_a, rot_b) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))


# --- laws and gains


def test_desired_frame_rates_are_the_derivatives_of_the_frame():
    """``Omega_d``, ``Omega_d_dot`` of :func:`desired_frame` against central differences of
    ``R_d(t)`` built by :func:`command_frame` (no derivatives) along a smooth ``u(t)``,
    ``psi(t)``."""

    def u(t):
        return np.array([2 * np.sin(1.3 * t) + 0.5, -np.cos(0.7 * t), 9.8 + np.sin(2 * t)])

    def rot(t):
        return np.column_stack(command_frame(tuple(u(t)), np.sin(t) + 0.3))

    def omega(t, h=1e-5):
        s = rot(t).T @ (rot(t + h) - rot(t - h)) / (2 * h)
        return np.array([s[2, 1], s[0, 2], s[1, 0]])

    t, h = 0.4, 1e-4
    du, ddu = (u(t + h) - u(t - h)) / (2 * h), (u(t + h) - 2 * u(t) + u(t - h)) / h**2
    frame, w, w_dot = desired_frame(tuple(u(t)), tuple(du), tuple(ddu), np.sin(t) + 0.3,
                                    np.cos(t), -np.sin(t))  # fmt: skip
    rd = np.column_stack(frame)
    np.testing.assert_allclose(rd, rot(t), atol=1e-15)
    np.testing.assert_allclose(rd.T @ rd, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(w, omega(t), atol=1e-8)
    np.testing.assert_allclose(w_dot, (omega(t + h) - omega(t - h)) / (2 * h), atol=1e-6)


def test_attitude_error_is_sine_of_the_angle_about_its_axis():
    """Lee's ``e_R`` of a rotation by ``psi`` about ``a`` is ``sin(psi) a``; 170 degrees gives
    ``Psi = 1 - cos(psi) = 1.985 < 2``, inside the region the law attracts."""
    psi = np.radians(170.0)
    rot = euler_zyx_to_matrix(np.array([psi, 0.0, 0.0]))
    cols = tuple(tuple(rot[:, k]) for k in range(3))
    level = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    e_r, e_w, _ = attitude_errors(cols, level, (0.5, 0.0, 0.0), (0.0, 0.0, 0.0))
    np.testing.assert_allclose(e_r, (np.sin(psi), 0.0, 0.0), atol=1e-15)
    np.testing.assert_allclose(e_w, (0.5, 0.0, 0.0))
    assert 1.0 - np.cos(psi) < 2.0


def test_rotorpy_defaults():
    """``geometric.defaults: rotorpy`` (the default): RotorPy's SE(3) gains per unit mass and
    inertia, the attitude loop's natural frequency at least 3x the position loop's."""
    params = controller_class("geometric").params_from(
        ControllerConfig(kind="geometric").model_dump()
    )
    np.testing.assert_allclose(params.kx, (6.5, 6.5, 15.0))
    np.testing.assert_allclose(params.kv, (4.0, 4.0, 9.0))
    np.testing.assert_allclose(params.kr, (544.0,) * 3)
    np.testing.assert_allclose(params.komega, (46.64,) * 3)
    assert np.sqrt(min(params.kr)) >= 3 * np.sqrt(max(params.kx[:2]))
    assert params.thrust_mapping == "tilt_compensated" and not params.observer


def test_rule_gives_the_ppf_poles_and_explicit_gains_win():
    config = ControllerConfig(kind="geometric").model_dump()
    config["geometric"]["defaults"] = "ppf_poles"
    cls = controller_class("geometric")
    params = cls.params_from(config)
    for name, value in RULE.items():
        np.testing.assert_allclose(getattr(params, name), value, err_msg=name)
    config["geometric"]["kx"] = (3.7, 3.7, 3.7)
    assert cls.params_from(config).kx == (3.7, 3.7, 3.7)
    assert cls.params_from(config).kv == RULE["kv"]


def test_gains_in_physical_units_on_the_realistic_airframe():
    spec = build(load_scenario(SCENARIOS / "realistic.yaml", LEE))
    gains = controller_class("geometric")(spec.controller_context, spec.controller_params).gains()
    np.testing.assert_allclose(gains["k_x_N_per_m"], RULE["kx"])  # m = 1 kg
    np.testing.assert_allclose(gains["k_R_Nm_per_rad"], np.multiply((0.0075, 0.0075, 0.013),
                                                                    RULE["kr"]))  # fmt: skip


def test_without_the_frame_rates_the_rule_gains_would_be_unstable():
    """Why ``Omega_d``, ``Omega_d_dot`` are fed forward: with ``Omega_d`` from the yaw rate only
    and ``Omega_d_dot = 0`` the attitude loop is a PD on ``R_d``, ``kr / (s^2 + komega s +
    kr)``, whose slow pole (``l1 = 2/s``) is as slow as the position loop's: the x loop
    (pitch) has roots in the right half-plane. With the feedforward the attitude tracks the
    filtered ``R_d`` and only the filter's lag is left: stable."""
    kx, kv, kr, komega = RULE["kx"][0], RULE["kv"][0], RULE["kr"][1], RULE["komega"][1]
    pd_only = np.polyadd(np.polymul([1, 0, 0], [1, komega, kr]), kr * np.array([kv, kx]))
    filtered = np.polyadd(np.polymul([1, 0, 0], [1, 2 * ZETA * WN, WN * WN]),
                          WN * WN * np.array([kv, kx]))  # fmt: skip
    assert np.roots(pd_only).real.max() > 0
    assert np.roots(filtered).real.max() < -1.9  # the design's slow pole, 2/s, nearly kept


# --- the two backends


@pytest.mark.parametrize("name", ["paper_safe", "realistic"])
def test_backends_agree_to_rounding(name):
    """1 s, both backends: the same events, positions within 1e-9 m, every logged series within
    1e-9 of its scale (``paper_safe`` has drones 0 and 1 touch at 0.443 s; ``realistic`` its
    rotor limits and motor lag)."""
    args = ("duration=1", "controller.on_breach=continue")
    ref = run(name, *args, "controller.backend=numpy")
    fast = run(name, *args, "controller.backend=numba")
    assert ref.status == fast.status == "completed"
    assert [(e.kind, e.time_s, e.drones, e.axis) for e in fast.events] == [
        (e.kind, e.time_s, e.drones, e.axis) for e in ref.events
    ]
    err = np.abs(fast.position - ref.position).max()
    print(f"{name} (1 s), numba vs numpy: max position difference {err:.3g} m")
    assert err < 1e-9
    assert set(fast.series) == set(ref.series)
    for key, a in ref.series.items():
        scale = max(1.0, float(np.abs(a).max()))
        np.testing.assert_allclose(fast.series[key], a, rtol=0, atol=1e-9 * scale, err_msg=key)


# --- closed loop against theory


def test_hover_settles_as_the_poles_say():
    """Three drones on the paper's platform, each started 0.5 m off its hover point on one axis
    (x, y, z), no disturbance: each reaches 1 mm for good within 10 % of the settle time of its
    linear model (x: ``kx, kv = 22, 13`` through the command filter and the pitch loop's
    initial error; y: ``4, 4`` and roll; z: ``1.4, 2.4``, exactly linear), and every error of
    every drone is below 1 mm from 1.1 times the slowest (z's) on. The margin covers the x
    transient's 48 degree tilt (its linear model overstates the tilt's effect); y tilts 11
    degrees, z not at all."""
    r = run(
        "paper_safe", "duration=12", "logging.rate=1000", "reference.yaw={kind: constant}",
        "drones=[{position: [0.5, 0, 1]}, {position: [3, 0.5, 1], offset: [3, 0, 0]}, "
        "{position: [6, 0, 1.5], offset: [6, 0, 0]}]", "topology={pinning: [1, 1, 1]}",
        "reference.path={kind: hover, position: [0, 0, 1]}", *QUIET,
    )  # fmt: skip
    assert r.status == "completed" and not r.events
    t, g = r.t, RULE
    predicted = [
        horizontal_error(g["kx"][0], g["kv"][0], g["kr"][1], g["komega"][1], 0.5, t),
        horizontal_error(g["kx"][1], g["kv"][1], g["kr"][0], g["komega"][0], 0.5, t),
        vertical_error(g["kx"][2], g["kv"][2], 0.5, t),
    ]
    slowest = 0.0
    for axis, pred in enumerate(predicted):
        meas = r.position_error[:, axis, axis]
        t_pred, t_meas = settle_time(t, pred, 1e-3), settle_time(t, meas, 1e-3)
        print(f"axis {'xyz'[axis]}: 1 mm settle time {t_meas:.3f} s, linear theory {t_pred:.3f} s")
        assert 0.9 * t_pred < t_meas < 1.1 * t_pred
        slowest = max(slowest, t_pred)
    late = r.position_error[t >= 1.1 * slowest]  # the x drone's tilt also dips its z, which
    print(f"every error from {1.1 * slowest:.2f} s on: < {np.abs(late).max() * 1e3:.3f} mm")
    assert np.abs(late).max() < 1e-3  # decays at the z loop's rate


def test_attitude_recovers_from_170_degrees_on_the_realistic_airframe():
    """One drone of ``realistic.yaml``'s airframe (J = diag(0.0075, 0.0075, 0.013) kg m^2,
    rotors [0, 6] N, 30 ms motor lag) hovering 50 m up, started rolled 170 degrees (``Psi =
    1.985 < 2``, at rest): the angle between ``R`` and ``R_d`` follows the pendulum
    ``psi_ddot = -kr sin psi - komega psi_dot`` of the roll gains (42, 23): below 1 degree and
    0.1 degree within 10 % of the pendulum's times (the motor lag and the rotors' floor of 0 N
    are outside that model), and never below ground level. While the body points down, Lee's
    thrust ``u . R e3`` is negative and the rotors give 0 N: the drone falls until the angle is
    below 90 degrees (about 26 m in all, measured)."""
    r = run(
        "realistic", "duration=6", "logging.rate=1000", "controller.on_breach=continue",
        "drones=[{position: [0, 0, 50], attitude_deg: [170, 0, 0]}]", "topology={pinning: [1]}",
        "reference.path={kind: hover, position: [0, 0, 50]}", "reference.yaw={kind: constant}",
        *QUIET,
    )  # fmt: skip
    assert r.status == "completed"
    angle = rotation_angle(euler_zyx_to_matrix(r.euler_desired[:, 0]),
                           quat_wxyz_to_matrix(r.quat_wxyz[:, 0]))  # fmt: skip
    assert np.degrees(angle[0]) == pytest.approx(170.0)
    bounds = np.radians([1.0, 0.1])
    theory = pendulum_times(RULE["kr"][0], RULE["komega"][0], angle[0], bounds)
    for bound, t_pred in zip(bounds, theory, strict=True):
        t_meas = settle_time(r.t, angle, bound)
        print(f"angle < {np.degrees(bound):.1f} deg from {t_meas:.3f} s (pendulum: {t_pred:.3f} s)")
        assert 0.9 * t_pred < t_meas < 1.1 * t_pred
    e_r = np.linalg.norm(r.attitude_error[:, 0], axis=1)
    assert e_r[r.t >= 1.1 * theory[1]].max() < np.sin(bounds[1])
    assert r.position[:, 0, 2].min() > 0.0
    print(f"lowest altitude {r.position[:, 0, 2].min():.1f} m (started at 50 m)")


def _helix_steady_error(t: np.ndarray) -> np.ndarray:
    """Linear theory of paper_safe's periodic error ``(T, 3)`` once transients have died out:
    ``x (s^2 + F(s) (kv s + kx)) = (F(s) - 1) a_d + d`` on x, y (``F`` the command filter on the
    thrust direction), ``z (s^2 + kv s + kx) = d``, at 1 rad/s; ``a_d = (-2 sin t, -2 cos t)``,
    ``d = 0.1 sin t - 0.01 X_d_dot`` (Table 1's force and drag, per unit mass)."""
    s = 1j
    f = WN * WN / (s * s + 2 * ZETA * WN * s + WN * WN)
    accel, dist = (2j, -2.0), (-0.1j - 0.02, -0.12j)  # complex amplitudes of Re(c e^{jt})
    kx, kv = RULE["kx"], RULE["kv"]
    cols = [
        np.real(((f - 1) * accel[k] + dist[k]) / (s * s + f * (kv[k] * s + kx[k])) * np.exp(s * t))
        for k in (0, 1)
    ]
    cols.append(np.real(-0.1j / (s * s + kv[2] * s + kx[2]) * np.exp(s * t)) - 0.01 / kx[2])
    return np.stack(cols, axis=1)


@pytest.fixture(scope="module")
def paper_safe_run():
    """paper_safe's 40 s with ``on_breach: continue``: the baseline breaches drone 3's z funnel
    at 0.587 s (it starts 30 degrees tilted every way, about 100 degrees from the thrust
    direction it needs), which would stop the run."""
    return run("paper_safe", "controller.on_breach=continue")


def test_paper_safe_periodic_error_is_the_linear_theorys(paper_safe_run):
    """From 20 s on (transients below 2e-9 of their size at the z loop's slow pole, 1/s) the
    position error is the linear response to Table 1's disturbance, the drag and the filter's
    lag: its largest norm is within 10 % of the theory's 48.7 mm, and under 5 cm."""
    r = paper_safe_run
    late = r.t >= 20.0
    theory = np.linalg.norm(_helix_steady_error(r.t[late]), axis=1).max()
    measured = np.linalg.norm(r.position_error[late], axis=2).max()
    print(f"paper_safe periodic error: {measured * 1e3:.1f} mm (theory {theory * 1e3:.1f} mm)")
    assert measured == pytest.approx(theory, rel=0.1)
    assert measured < 0.05


def test_cli_runs_the_geometric_controller(tmp_path):
    """``ppfc-mj run ... --set controller.kind=geometric``: exit 0 exactly when the summary
    says safe (paper_safe is not, with the rule's gains: drones 0 and 1 touch at 0.443 s)."""
    import json

    from ppfc_mj.cli import EXIT_SAFE, EXIT_UNSAFE, main

    out = tmp_path / "geo"
    code = main(["run", str(SCENARIOS / "paper_safe.yaml"), "--set", GEOMETRIC, "--duration",
                 "1", "--out", str(out), "--no-record", "--quiet"])  # fmt: skip
    summary = json.loads((out / "summary.json").read_text())
    assert code == (EXIT_SAFE if summary["safe"] else EXIT_UNSAFE)
    assert GEOMETRIC in summary["overrides"]
