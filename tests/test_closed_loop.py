"""Closed loop in MuJoCo: the paper's controller on the paper's platform and on a realistic one.

Every number here is measured on a real MuJoCo run of a shipped scenario (shared with the safety
gate through the session cache in conftest.py). Thresholds are the issue's, not tuned to the
measurement; the measured values are printed (``pytest -s``) and reported in the README.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ppfc_mj.analysis.metrics import summarize

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.mod(a + np.pi, 2 * np.pi) - np.pi


@pytest.fixture(scope="module")
def paper(scenario_run):
    return scenario_run(SCENARIOS / "paper.yaml")


@pytest.fixture(scope="module")
def paper_safe(scenario_run):
    return scenario_run(SCENARIOS / "paper_safe.yaml")


def test_paper_setting_stays_in_its_funnel(paper):
    """rho0 = 2.5, Table 2 start, paper gains: every |E|/rho < 1 for the whole 40 s."""
    ratio = np.abs(paper.iota).max()
    print(f"paper.yaml: max |E|/rho = {ratio:.4f}, status {paper.status}")
    assert paper.status == "completed"
    assert paper.t[-1] == pytest.approx(40.0)
    assert ratio < 1.0
    assert not [e for e in paper.events if e.kind == "funnel_breach"]


def test_paper_setting_tracks_after_5_s(paper):
    late = paper.t >= 5.0
    pos_err = np.linalg.norm(paper.position - paper.desired_position, axis=2)[late]
    att_err = _wrap(paper.euler - paper.euler_desired)[late]
    att_rms = np.sqrt(np.mean(att_err**2))
    print(
        f"paper.yaml after 5 s: max position error {pos_err.max():.4f} m, "
        f"attitude RMS {att_rms:.2e} rad"
    )
    assert pos_err.max() < 0.05  # every drone, every sample
    assert att_rms < 0.02


def test_position_observer_tracks_true_disturbance_after_3_s(paper):
    """D_hat beside the plant's true composite disturbance (uncertainty + disturbance, m/s^2)."""
    late = paper.t >= 3.0
    d_true = paper.d_true_position[late]
    err = np.abs(paper.d_hat_position[late] - d_true).max()
    amplitude = np.abs(d_true).max()
    print(
        f"position observer error after 3 s: {err:.2e} m/s^2 = "
        f"{100 * err / amplitude:.2f} % of the amplitude {amplitude:.3f} m/s^2"
    )
    assert amplitude > 0.05  # the disturbance is really there
    assert err < 0.05 * amplitude


def test_paper_setting_min_distance_is_measured_not_assumed(paper):
    """The paper claims 0.42 m; here the leader and follower 1 close below the 0.25 m line."""
    s = paper.summary
    print(
        f"paper.yaml: min distance {s['min_distance_m']:.4f} m, pair {s['min_distance_pair']}, "
        f"t = {s['min_distance_time_s']:.3f} s, contacts {s['collisions']}"
    )
    assert s["min_distance_pair"] == [0, 1]
    assert s["min_distance_m"] < s["safety_distance_m"] == 0.25
    assert s["collisions"] >= 1 and s["safe"] is False
    assert 0.5 < s["min_distance_time_s"] < 1.0
    # Recomputed from the logged poses (100 Hz) it can only be larger than the 1 kHz minimum.
    logged = np.linalg.norm(paper.position[:, 0] - paper.position[:, 1], axis=1).min()
    assert logged >= s["min_distance_m"] - 1e-12


def test_paper_safe_has_no_contact_and_keeps_the_safety_distance(paper_safe):
    s = paper_safe.summary
    print(
        f"paper_safe.yaml: min distance {s['min_distance_m']:.4f} m, "
        f"margin {s['min_distance_m'] - s['safety_distance_m']:.4f} m"
    )
    assert s["collisions"] == 0
    assert s["min_distance_m"] > s["safety_distance_m"]
    assert s["funnel_breaches"] == 0


def test_realistic_platform_no_breach_and_saturation_keeps_roll_pitch(scenario_run):
    """With rotors in [0, 6] N the funnel still holds, and wherever the mixer saturates it
    delivers the requested roll and pitch torques (when they fit the rotor range at all) and
    gives up collective thrust and yaw instead: the policy the realistic platform relies on."""
    from ppfc_mj.sim.parts import make_scene, mixer_for

    r = scenario_run(SCENARIOS / "realistic.yaml")
    assert r.status == "completed"
    assert np.abs(r.iota).max() < 1.0
    lo, hi = r.thrust_limits
    mixer = mixer_for(make_scene(r.spec))
    cmd, want = r.rotor_command[1:], r.wrench[1:]  # row 0 precedes the first command
    got = np.einsum("nij,tnj->tni", mixer.allocation, cmd)  # M F: the wrench the commands give
    at_limit = (np.isclose(cmd, lo[None, :, None]) | np.isclose(cmd, hi[None, :, None])).any(-1)
    rp = np.einsum("nkj,tnj->tnk", mixer.inverse[:, :, 1:3], want[..., 1:3])  # F_rp
    fits = (rp.max(-1) - rp.min(-1)) <= (hi - lo)[None, :] - 1e-9
    check = at_limit & fits
    print(
        f"realistic.yaml: max |E|/rho = {np.abs(r.iota).max():.4f}; {check.sum()} saturated "
        f"samples with feasible roll/pitch, max roll/pitch torque error "
        f"{np.abs(got - want)[check][:, 1:3].max():.2e} N m"
    )
    assert check.sum() >= 10  # saturation really happens on this platform
    np.testing.assert_allclose(got[check][:, 1:3], want[check][:, 1:3], atol=1e-9)
    assert np.all(np.abs(got[check][:, 3]) <= np.abs(want[check][:, 3]) + 1e-9)  # yaw given up


def test_estimators_reduce_position_error_at_least_3x(scenario_run, paper_safe):
    """Ablation: observers and networks off vs on, same setting (paper_safe)."""
    off = scenario_run(SCENARIOS / "ablation_no_estimators.yaml")

    def mse_after_5s(r):
        late = r.t >= 5.0
        return float(np.mean((r.position - r.desired_position)[late] ** 2))

    on_mse, off_mse = mse_after_5s(paper_safe), mse_after_5s(off)
    print(
        f"position MSE after 5 s: estimators on {on_mse:.3e} m^2, off {off_mse:.3e} m^2, "
        f"ratio {off_mse / on_mse:.1f}x"
    )
    assert off_mse >= 3.0 * on_mse


def test_network_contribution_is_measured(paper):
    """With the paper's scaling (L = 250) the network output is tiny: the observer does the work."""
    nn = np.abs(paper.network_position).max()
    d_hat = np.abs(paper.d_hat_position[paper.t >= 3.0]).max()
    nn_att = np.abs(paper.network_attitude).max()
    print(
        f"network output max {nn:.2e} m/s^2 (attitude {nn_att:.2e} rad/s^2), "
        f"observer estimate max {d_hat:.3f} m/s^2"
    )
    assert nn > 0.0  # the networks do learn
    assert nn < 0.01 * d_hat  # ... but contribute under 1 % of what the observer estimates


def test_summary_is_computed_from_the_arrays(paper_safe):
    """summary.json's MSE is the mean over drones, axes and samples of the logged arrays."""
    s = summarize(paper_safe)
    mse = np.mean((paper_safe.position - paper_safe.desired_position) ** 2)
    assert s["mse_position_m2"] == pytest.approx(mse, rel=1e-12)
    assert s["min_distance_m"] == pytest.approx(paper_safe.min_distance.min())


def test_a_slow_control_rate_runs_where_plain_euler_diverged():
    """paper_safe with the controller at 100 Hz (observer gain 250: K dt = 2.5, where plain
    Euler diverged at t = 0.12 s): the pole-matched observer keeps the run whole and safe."""
    from ppfc_mj import load_scenario, simulate

    s = load_scenario(SCENARIOS / "paper_safe.yaml", ["physics.control_rate=100"])
    r = simulate(s, progress=False)
    print(
        f"paper_safe at 100 Hz: {r.status}, max |E|/rho = {np.abs(r.iota).max():.3f}, "
        f"min distance {r.summary['min_distance_m']:.4f} m"
    )
    assert r.status == "completed" and r.summary["safe"] is True
    late = r.t >= 5.0
    assert np.linalg.norm(r.position - r.desired_position, axis=2)[late].max() < 0.1
