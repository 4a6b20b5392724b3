"""``truth.wind`` against theory: the Dryden turbulence's variance, spectrum and spatial
correlation, the 1-cosine gust, the airspeed drag through the plant, and the closed loop (still
air untouched, a mean wind that changes the run, bad input).

Statistics. The long samples are of the discretized filters themselves (no closed loop), from
independent realisations at points 1000 km apart. For a zero-mean Gaussian series of ``N``
samples with autocorrelation ``rho_k``, ``mean(y^2) / sigma^2`` has the standard deviation
``sqrt(2 sum_k rho_k^2 / N)`` (``k`` over all lags), and the sample correlation of two series
correlated by ``r`` at every lag (``R_ij(k) = r R(k)``, Bartlett) has ``(1 - r^2) sqrt(sum_k
rho_k^2 / N)``; ``rho_k`` is computed here from the discretized model, ``M`` independent points
divide ``N`` by ``M``. Each check allows 4 of its standard deviations (a correct model fails one
in 16000), and asserts that this is still "a few %" (the sample is long enough to mean
something). Welch's estimate with a Hann window and 50 % overlap averages ``K`` segments: each bin
is a chi-square estimate with relative standard deviation about ``1 / sqrt(0.95 K)``.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov
from scipy.signal import welch

from ppfc_mj import load_scenario, simulate
from ppfc_mj.errors import ScenarioError
from ppfc_mj.runspec import build
from ppfc_mj.world import dryden
from ppfc_mj.world.effects import RunFacts, Truth, build_effects
from ppfc_mj.world.effects.wind import WIND_STREAM, Wind
from ppfc_mj.world.plant import Plant
from ppfc_mj.world.platform import PAPER_PLATFORM
from ppfc_mj.world.scene import build_scene
from ppfc_mj.world.state import InitialState

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
FAR = 1.0e6  # m between independent points: exp(-1e6 / L) = 0
SIGMA, LENGTH = dryden.low_altitude_scales(0.0, "moderate")  # h clipped to 10 ft


def autocorrelation(component: int, airspeed: float, dt: float) -> np.ndarray:
    """``rho_k``, ``k >= 0``, of the sampled component (from the discretized model), to 1e-9."""
    a, b, c = dryden.state_space(component, 1.0, LENGTH[component], airspeed)
    ad, _ = dryden.van_loan(a, b, dt)
    x = solve_continuous_lyapunov(a, -b @ b.T) @ c.T  # P C^T
    out = []
    while True:
        out.append(float((c @ x)[0, 0]))
        if abs(out[-1]) < 1e-9 * out[0] and len(out) > 10:
            return np.array(out) / out[0]
        x = ad @ x


def sum_rho2(component: int, airspeed: float, dt: float) -> float:
    """``sum_k rho_k^2`` over all lags ``k`` (both signs)."""
    rho = autocorrelation(component, airspeed, dt)
    return float(2.0 * (rho**2).sum() - 1.0)


def independent_points(m: int) -> np.ndarray:
    return np.column_stack([np.arange(m) * FAR, np.zeros(m), np.zeros(m)])


def long_sample(airspeed: float, dt: float, steps: int, points: np.ndarray) -> np.ndarray:
    """``(steps, n, 3)`` turbulence, generated in blocks of 2^16 steps as a run does."""
    field = dryden.DrydenField(SIGMA, LENGTH, airspeed, dt, points, seed=[0, 1])
    out = np.empty((steps, len(points), 3))
    for start in range(0, steps, 1 << 16):
        count = min(1 << 16, steps - start)
        field.sample(start, count, out=out[start : start + count])
    return out


def mean_square(airspeed: float, dt: float, steps: int, m: int) -> np.ndarray:
    """``(3,)`` mean of ``y^2`` over ``steps`` at ``m`` independent points (streamed)."""
    field = dryden.DrydenField(SIGMA, LENGTH, airspeed, dt, independent_points(m), seed=[0, 2])
    total = np.zeros(3)
    for start in range(0, steps, 1 << 16):
        y = field.sample(start, min(1 << 16, steps - start))
        total += (y * y).sum(axis=(0, 1))
    return total / (steps * m)


@pytest.fixture(scope="module")
def sample_v10():
    """V = 10 m/s, dt = 0.05 s, 2^19 steps at 16 independent points (the variance and the
    Welch test)."""
    return long_sample(10.0, 0.05, 1 << 19, independent_points(16))


# --- the Dryden model ------------------------------------------------------------------------


def test_low_altitude_scales_are_the_handbooks():
    """moderate: W20 = 30 kt, sigma_w = 3 kt; at 10 ft L_w = 10 ft and L_u = 10 / 0.18523^1.2 ft;
    below 10 ft the altitude is clipped; explicit sigma is taken as given."""
    kt, ft = 1852.0 / 3600.0, 0.3048
    base = 0.177 + 0.000823 * 10.0
    np.testing.assert_allclose(SIGMA, [3 * kt / base**0.4] * 2 + [3 * kt], rtol=1e-12)
    np.testing.assert_allclose(LENGTH, [10 * ft / base**1.2] * 2 + [10 * ft], rtol=1e-12)
    h = 500.0  # ft
    base = 0.177 + 0.000823 * h
    sigma, length = dryden.low_altitude_scales(h * ft, "severe")
    np.testing.assert_allclose(sigma, [4.5 * kt / base**0.4] * 2 + [4.5 * kt], rtol=1e-12)
    np.testing.assert_allclose(length, [h * ft / base**1.2] * 2 + [h * ft], rtol=1e-12)
    assert np.array_equal(dryden.low_altitude_scales(1.0, "light")[1], LENGTH)  # clipped
    sigma, _ = dryden.low_altitude_scales(50.0, sigma=(1.0, 2.0, 3.0))
    assert sigma.tolist() == [1.0, 2.0, 3.0]


@pytest.mark.parametrize("component", [0, 1, 2], ids=["u", "v", "w"])
def test_spectrum_integrates_to_sigma_squared_and_is_the_filters(component):
    """The one-sided PSD over [0, inf) integrates to sigma^2; the state-space filter has that
    PSD (|C (j w - A)^-1 B|^2 / pi: the shaping noise has two-sided intensity pi)."""
    from scipy.integrate import quad

    s, length, v = SIGMA[component], LENGTH[component], 7.0
    total = quad(lambda w: dryden.psd(component, w, s, length, v), 0.0, np.inf, limit=400)[0]
    assert total == pytest.approx(s * s, rel=1e-9)
    a, b, c = dryden.state_space(component, s, length, v)
    for w in (0.0, 0.05, 0.3, 2.0, 40.0):
        h = c @ np.linalg.solve(1j * w * np.eye(len(a)) - a, b)
        assert abs(h[0, 0]) ** 2 / np.pi == pytest.approx(dryden.psd(component, w, s, length, v))


def test_van_loan_is_exact_for_the_first_order_filter():
    """u: x' = -x/tau + sqrt(pi) xi over dt: Ad = exp(-dt/tau), Qd = pi tau/2 (1 - Ad^2)."""
    a, b, _ = dryden.state_space(0, 1.0, 20.0, 5.0)
    tau = 4.0
    for dt in (1e-3, 0.3, 10.0):
        ad, qd = dryden.van_loan(a, b, dt)
        assert ad[0, 0] == pytest.approx(np.exp(-dt / tau), rel=1e-14)
        assert qd[0, 0] == pytest.approx(np.pi * tau / 2 * (1 - np.exp(-2 * dt / tau)), rel=1e-13)


@pytest.mark.parametrize("component", [1, 2], ids=["v", "w"])
def test_van_loan_is_exact_for_the_second_order_filters(component):
    """v, w: the double lag p = -V/L has Ad = exp(p dt) [[1, 0], [dt, 1]] exactly, and the noise
    covariance keeps the stationary covariance P stationary: P = Ad P Ad^T + Qd (to rounding,
    1e-13: P itself comes from a Lyapunov solver). Steps 0.1 ms to
    1 s, V 1 to 100 m/s; scipy.linalg.expm (which expm_small replaces) agrees to 1e-12 of the
    largest entry (scipy is the less exact of the two: 1e-13 off exp(p dt), and its structural
    zeros are 1e-15)."""
    from scipy.linalg import expm

    for v in (1.0, 10.0, 100.0):
        a, b, _ = dryden.state_space(component, 2.0, LENGTH[component], v)
        p = solve_continuous_lyapunov(a, -b @ b.T)
        pole = -v / LENGTH[component]
        for dt in (1e-4, 1e-3, 0.01, 0.1, 1.0):
            ad, qd = dryden.van_loan(a, b, dt)
            exact = np.exp(pole * dt) * np.array([[1.0, 0.0], [dt, 1.0]])
            np.testing.assert_allclose(ad, exact, rtol=1e-13, atol=1e-300)
            np.testing.assert_allclose(ad @ p @ ad.T + qd, p, rtol=0, atol=1e-13 * np.abs(p).max())
            if v * dt / LENGTH[component] > 5.0:  # exp(33) at 100 m/s: scipy is 6e-12 off
                continue
            m = np.block([[-a, b @ b.T], [np.zeros((2, 2)), a.T]]) * dt
            ref = expm(m)
            np.testing.assert_allclose(
                dryden.expm_small(m), ref, rtol=0, atol=1e-12 * abs(ref).max()
            )


@pytest.mark.parametrize(("airspeed", "dt", "steps"),
                         [(10.0, 0.05, 1 << 19), (100.0, 1e-3, 1 << 20), (10.0, 0.5, 1 << 16)],
                         ids=["dt=0.05", "dt=0.001", "dt=0.5"])  # fmt: skip
def test_sampled_variance_is_sigma_squared_at_any_step(airspeed, dt, steps, sample_v10):
    """mean(y^2) / sigma^2 = 1 within 4 standard deviations of the estimate, at the physics
    step (V = 100 m/s for a sample of 4500 time constants L_u / V), at 0.05 s and at 0.5 s
    (longer than w's time constant L_w / V = 0.3 s: an Euler discretization would be far off
    there, the exact one is not). 16 independent points each."""
    m = 16
    if dt == 0.05:
        ms = (sample_v10**2).mean(axis=(0, 1))
    else:
        ms = mean_square(airspeed, dt, steps, m)
    for k in range(3):
        ratio = float(ms[k]) / SIGMA[k] ** 2
        tol = 4.0 * np.sqrt(2.0 * sum_rho2(k, airspeed, dt) / (steps * m))
        assert tol <= 0.03, f"component {'uvw'[k]}: the sample is too short ({tol:.3f})"
        print(f"dt={dt} {'uvw'[k]}: variance / sigma^2 = {ratio:.4f} (tolerance {tol:.4f})")
        assert abs(ratio - 1.0) <= tol, f"{'uvw'[k]}: variance / sigma^2 = {ratio:.4f}"


def test_welch_spectrum_matches_the_model(sample_v10):
    """V = 10 m/s, dt = 0.05 s (fs = 20 Hz), 2^19 steps at 16 independent points; Welch with
    4096-sample Hann segments (bins of 4.9 mHz, 4080 segments: 1.6 % per bin). The band 0.02 to
    1 Hz (200 bins): from 4 bins up (resolved: the corners, 0.069 Hz for u and v and 0.52 Hz for
    w, are 14 and 106 bins in) to fs/20, where aliasing adds under 1 % to the w spectrum's
    1/f^2 tail. Every bin within 10 % (6 standard deviations) of 2 pi Phi(2 pi f)."""
    fs, v, y = 20.0, 10.0, sample_v10
    worst = []
    for k in range(3):
        f, pxx = welch(y[:, :, k], fs=fs, nperseg=4096, axis=0)
        band = (f >= 0.02) & (f <= 1.0)
        model = 2.0 * np.pi * dryden.psd(k, 2.0 * np.pi * f[band], SIGMA[k], LENGTH[k], v)
        err = pxx[band].mean(axis=1) / model - 1.0
        worst.append(float(np.abs(err).max()))
        print(f"{'uvw'[k]}: {band.sum()} bins, max |PSD error| {worst[-1]:.3f}, "
              f"mean {err.mean():+.4f}")  # fmt: skip
    assert max(worst) <= 0.10, f"Welch vs model: worst bin errors {worst}"


def test_two_drones_are_correlated_by_exp_minus_d_over_l():
    """Pairs 3 m apart (pairs 1000 km from each other): the sample correlation of each component
    is exp(-3 / L_c) (0.878 for u and v, 0.374 for w) within 4 standard deviations."""
    d, pairs, steps, dt, v = 3.0, 8, 1 << 18, 0.05, 10.0
    points = np.zeros((2 * pairs, 3))
    points[0::2, 0] = np.arange(pairs) * FAR
    points[1::2, 0] = np.arange(pairs) * FAR + d
    y = long_sample(v, dt, steps, points)
    for k in range(3):
        a, b = y[:, 0::2, k], y[:, 1::2, k]
        r = float((a * b).mean() / np.sqrt((a * a).mean() * (b * b).mean()))
        expected = np.exp(-d / LENGTH[k])
        tol = 4.0 * (1 - expected**2) * np.sqrt(sum_rho2(k, v, dt) / (steps * pairs))
        print(f"{'uvw'[k]}: correlation {r:.4f}, exp(-d/L) = {expected:.4f} (tolerance {tol:.4f})")
        assert tol <= 0.03
        assert abs(r - expected) <= tol


def test_spatial_mixing_gives_the_correlation_matrix():
    rng = np.random.default_rng(3)
    p = rng.uniform(-5, 5, size=(9, 3))
    p[8] = p[7]  # two drones at one point: rho is singular, the jitter handles it
    m = dryden.spatial_mixing(p, 4.0)
    rho = np.exp(-np.linalg.norm(p[:, None] - p[None], axis=-1) / 4.0)
    np.testing.assert_allclose(m @ m.T, rho, atol=1e-9)
    np.testing.assert_allclose((m * m).sum(axis=1), 1.0, rtol=1e-14)


def test_turbulence_is_a_function_of_the_step_alone():
    """Any split into blocks gives the same series; a block out of order restarts cleanly."""
    field = dryden.DrydenField(SIGMA, LENGTH, 3.0, 1e-3, independent_points(3), seed=[5, 6])
    whole = field.sample(0, 1000)
    parts = np.concatenate([field.sample(0, 1), field.sample(1, 299), field.sample(300, 700)])
    assert np.array_equal(parts, whole)
    assert np.array_equal(field.sample(640, 17), whole[640:657])
    other = dryden.DrydenField(SIGMA, LENGTH, 3.0, 1e-3, independent_points(3), seed=[5, 7])
    assert not np.array_equal(other.sample(0, 1000), whole)


# --- gusts and the airspeed drag -------------------------------------------------------------


def wind_effect(config: dict, n: int = 2, dt: float = 1e-3, positions=None) -> Wind:
    truth = {"linear_drag": 0.01, "angular_drag": 0.0, "force": (), "torque": (), "wind": config}
    facts = RunFacts(dt, 0, np.zeros((n, 3)) if positions is None else np.asarray(positions))
    (effect,) = [e for e in build_effects(truth, np.ones(n), np.ones((n, 3)), facts)
                 if isinstance(e, Wind)]  # fmt: skip
    return effect


def test_a_gust_peaks_at_its_amplitude_mid_window_and_is_zero_outside():
    amplitude = np.array([1.5, -2.0, 0.5])
    time, duration = 1.2, 0.8
    effect = wind_effect(
        {
            "mean": (0.3, 0.0, 0.0),
            "gusts": [{"time": time, "duration": duration, "amplitude": amplitude}],
        }
    )
    t = np.arange(3001) * 1e-3
    w = effect.wind(t) - np.array([0.3, 0.0, 0.0])
    assert w.shape == (t.size, 1, 3)  # no turbulence: one row for every drone
    peak = int(np.argmax(np.linalg.norm(w[:, 0], axis=1)))
    assert t[peak] == pytest.approx(time + duration / 2)
    np.testing.assert_allclose(w[peak, 0], amplitude, rtol=1e-12)
    quarter = int(round((time + duration / 4) / 1e-3))
    np.testing.assert_allclose(w[quarter, 0], amplitude / 2, rtol=1e-9)
    outside = (t < time - 1e-9) | (t > time + duration + 1e-9)
    assert np.all(w[outside] == 0.0)
    assert np.all(np.abs(w[~outside]) <= np.abs(amplitude) + 1e-15)


MASS = 1.7  # kg: the drag scales with it


def make_plant(states, config: dict) -> Plant:
    """A plant in the wind ``config``, with a still-air linear drag of 0.05 that must not act."""
    scene = build_scene([replace(PAPER_PLATFORM, mass=MASS)] * len(states), states)
    truth = {"linear_drag": 0.05, "angular_drag": 0.0, "force": (), "torque": (), "wind": config}
    positions = np.array([s.position for s in states])
    effects = build_effects(truth, scene.mass, scene.inertia, RunFacts(1e-3, 0, positions))
    return Plant(scene, Truth(effects, scene.n_drones))


@pytest.mark.parametrize("mean", [(0.0, 0.0, 0.0), (3.0, -1.0, 0.5), (-4.0, 2.0, -1.0)])
def test_airspeed_drag_through_the_plant(mean):
    """F = -m (c_lin + c_quad |v - w|) (v - w) at drones of different velocities, for winds
    with and without turbulence; truth.linear_drag (0.05 here) applies no force in a wind."""
    states = [
        InitialState((0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0)),
        InitialState((1.0, 0.0, 1.0), velocity=(2.0, -1.0, 0.3)),
        InitialState((0.0, 1.0, 1.0), velocity=tuple(mean)),  # at rest in the air: no force
    ]
    v = np.array([s.velocity for s in states])
    c_lin, c_quad = 0.02, 0.3
    for turbulence in (None, {"intensity": "severe"}):
        plant = make_plant(states, {"mean": mean, "linear_drag": c_lin, "quadratic_drag": c_quad,
                                    "turbulence": turbulence})  # fmt: skip
        plant.apply_truth(0.0)
        w = plant.world["wind"]
        if turbulence is None:
            np.testing.assert_array_equal(w, np.tile(mean, (3, 1)))
        else:
            assert np.abs(w - np.asarray(mean)).min() > 0.0
        va = v - w
        expected = -MASS * (c_lin + c_quad * np.linalg.norm(va, axis=1))[:, None] * va
        np.testing.assert_allclose(plant.force_world, expected, rtol=1e-14, atol=1e-15)
        np.testing.assert_array_equal(plant.data.xfrc_applied[plant.scene.body_ids, :3],
                                      plant.force_world)  # fmt: skip
        if turbulence is None:
            assert np.all(plant.force_world[2] == 0.0)


# --- the closed loop -------------------------------------------------------------------------


def run(name: str, *overrides: str):
    return simulate(load_scenario(SCENARIOS / f"{name}.yaml", list(overrides)), progress=False)


def test_without_truth_wind_nothing_of_the_wind_is_built():
    spec = build(load_scenario(SCENARIOS / "paper_safe.yaml"))
    assert spec.scenario.truth.wind is None and spec.world_series == ()
    assert not any(isinstance(e, Wind) for e in spec.effects)
    truth = Truth(spec.effects, spec.n_drones)
    assert not truth.windy
    np.testing.assert_array_equal(truth.damping_force, -0.01 * np.ones((4, 3)))


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_still_air_through_the_wind_path_is_the_still_air_run_bit_for_bit(backend):
    """noisy_sensors (sensor noise on): a wind of mean 0 with zero intensity turbulence and no
    quadratic drag is the still-air force -m linear_drag X_dot, computed through the airspeed
    drag law, the wind tables and a running turbulence generator. Every series equals the
    still-air run's bit for bit: the wind path reduces exactly to the still-air one, and the
    turbulence's random numbers do not come from the sensors' generator (a shared generator
    would shift the noise). (Against the code before truth.wind existed, seven shipped-scenario
    runs on both backends were compared bit for bit when the feature was added.)"""
    args = ("duration=1", f"controller.backend={backend}")
    still = run("noisy_sensors", *args)
    windy = run("noisy_sensors", *args, "truth.wind={quadratic_drag: 0, turbulence: {sigma: 0}}")
    assert any(isinstance(e, Wind) and e.field is not None for e in windy.spec.effects)
    assert set(windy.series) == set(still.series) | {"wind"}
    assert windy.wind.shape == windy.position.shape and np.all(windy.wind == 0.0)
    for name, a in still.series.items():
        assert np.array_equal(windy.series[name], a, equal_nan=True), name
    assert (windy.status, windy.steps) == (still.status, still.steps)


def test_a_mean_wind_on_paper_safe_changes_the_run_through_its_drag():
    """``--set truth.wind.mean=[2,0,0]``: the run completes, logs the wind, and its d_true_position
    is -(c_lin + c_quad |v_a|) v_a + the paper's 0.1 sin t at every logged row (m = 1)."""
    still = run("paper_safe", "duration=3")
    windy = run("paper_safe", "duration=3", "truth.wind.mean=[2,0,0]")
    assert windy.status == "completed"
    np.testing.assert_array_equal(windy.wind, np.broadcast_to([2.0, 0.0, 0.0], windy.wind.shape))
    moved = np.abs(windy.position - still.position).max()
    assert moved > 1e-3, f"the wind moved the drones by {moved:.3g} m only"
    va = windy.velocity - windy.wind
    drag = -(0.01 + 0.01 * np.linalg.norm(va, axis=-1, keepdims=True)) * va
    expected = drag + 0.1 * np.sin(windy.t)[:, None, None]
    np.testing.assert_allclose(windy.d_true_position, expected, rtol=0, atol=1e-12)
    # The wind pushes along +x: the mean x error over the run's second half is positive.
    half = windy.t >= 1.5
    ex = (windy.position - windy.desired_position)[half, :, 0].mean()
    ex0 = (still.position - still.desired_position)[half, :, 0].mean()
    assert ex > ex0


def test_turbulence_and_a_gust_in_the_closed_loop_are_the_model():
    """The logged wind (numpy backend) is mean + the turbulence field + the gust at each row."""
    gust = "{time: 0.4, duration: 0.5, amplitude: [0, 2, 0]}"
    r = run(
        "paper_safe",
        "duration=1",
        "controller.backend=numpy",
        f"truth.wind={{mean: [1, 1, 0], turbulence: {{intensity: light}}, gusts: [{gust}]}}",
    )
    spec = r.spec
    (effect,) = [e for e in spec.effects if isinstance(e, Wind)]
    assert effect.field is not None and effect.airspeed == pytest.approx(np.sqrt(2.0))
    assert effect.altitude == 0.0  # the drones' mean initial altitude
    steps = np.arange(spec.timing.n_steps + 1)
    uvw = dryden.DrydenField(effect.sigma, effect.length, np.sqrt(2.0), 1e-3,
                             [d.position for d in spec.scenario.drones],
                             [spec.scenario.seed, WIND_STREAM]).sample(0, steps.size)  # fmt: skip
    c = 1.0 / np.sqrt(2.0)  # u along the mean wind (45 deg), v at 135 deg
    world = uvw @ np.array([[c, c, 0.0], [-c, c, 0.0], [0.0, 0.0, 1.0]])
    t = steps * 1e-3
    g = np.where((t >= 0.4) & (t <= 0.9), 1.0 - np.cos(2 * np.pi * (t - 0.4) / 0.5), 0.0)
    expected = np.array([1.0, 1.0, 0.0]) + world + (g[:, None] * [0.0, 1.0, 0.0])[:, None]
    rows = steps[:: spec.timing.every_log]
    np.testing.assert_allclose(r.wind, expected[rows], rtol=0, atol=1e-12)
    corr = np.corrcoef(r.wind[:, 0, 2], r.wind[:, 1, 2])[0, 1]
    assert corr > 0.5  # drones 0.4 to 1.6 m apart, L_w = 3 m: strongly correlated


@pytest.mark.parametrize(
    ("override", "key", "words"),
    [
        ("truth.wind.turbulence={intensity: moderate, sigma: [1, 1, 1]}",
         "truth.wind.turbulence.sigma", "not both"),
        ("truth.wind.gusts=[{time: 1, duration: 0, amplitude: [1, 0, 0]}]",
         "truth.wind.gusts[0].duration", "greater than 0"),
        ("truth.wind.turbulence={altitude: 3}", "truth.wind.turbulence.sigma", "intensity"),
        ("truth.wind.turbulence={intensity: light, altitude: 400}",
         "truth.wind.turbulence.altitude", "304.8"),
    ],
    ids=["sigma and intensity", "gust of duration 0", "neither", "altitude"],
)  # fmt: skip
def test_bad_wind_input_is_one_line_naming_the_key(override, key, words):
    with pytest.raises(ScenarioError) as err:
        load_scenario(SCENARIOS / "paper_safe.yaml", [override])
    assert err.value.key_path == key and words in err.value.reason
    assert "\n" not in str(err.value)
