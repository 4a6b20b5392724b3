"""The pid and smc baselines against their theory, on real MuJoCo runs, and on both backends.

Every bound here comes from the law (``docs/baselines.md``): the closed-loop poles the gain rule
gives, the PID's steady error ``d / kp`` without integral action, sliding mode's reaching-time
bound and its residual inside the boundary layer. The runs are single drones on a hover
reference without drag or disturbance unless stated, so that the plant is the law's double
integrator; they use the compiled backend, which the agreement tests tie to the numpy one.
Measured values are printed (``pytest -s``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ppfc_mj import load_scenario, parse_scenario, simulate
from ppfc_mj.control.gain_rule import ppf_poles
from ppfc_mj.control.laws.sliding import layer_residual, reaching_time_bound
from ppfc_mj.runspec import build
from ppfc_mj.sim.parts import make_parts

ROOT = Path(__file__).resolve().parents[1]
PAPER_SAFE = ROOT / "scenarios" / "paper_safe.yaml"
KINDS = ("pid", "smc")
CONSTANT = np.pi / 2  # a sinusoid of frequency 0 and phase pi/2 is its amplitude, constant


def single_drone(
    kind: str, duration: float, start, controller=None, force=(), funnel=None, **top: Any
):
    """One drone, hover reference at (0, 0, 1) with yaw 0, no drag, ``force`` (N) constant;
    ``top``: more top-level keys."""
    forces = [{"amplitude": list(force), "frequency": 0.0, "phase": CONSTANT}] if len(force) else []
    return parse_scenario(
        {
            "name": f"{kind}_single",
            "duration": duration,
            "truth": {"linear_drag": 0.0, "angular_drag": 0.0, "force": forces, "torque": []},
            "reference": {
                "path": {"kind": "hover", "position": [0.0, 0.0, 1.0]},
                "yaw": {"kind": "constant", "value": 0.0},
            },
            "drones": [{"position": list(start)}],
            "topology": {"pinning": [1.0]},
            "funnel": funnel or {"rho0": 1.0, "rho_inf": 0.2, "decay": 1.0},
            # the funnel is a diagnostic for the baselines: a slow mode may leave it, keep flying
            "controller": {"kind": kind, "on_breach": "continue", **(controller or {})},
            **top,
        }
    )


def controller_of(scenario):
    return make_parts(build(scenario)).controller


DEFAULTS = load_scenario(PAPER_SAFE).controller.model_dump()


def pid_slowest_pole(kp, kd, ki) -> float:
    """Slowest decay rate (1/s) of ``s^3 + kd s^2 + kp s + ki`` over the axes."""
    return min(-np.roots([1.0, d, p, i]).real.max() for p, d, i in zip(kp, kd, ki, strict=True))


# --- the rule ----------------------------------------------------------------------------------


PPF_RULE = {"pid": {"pid": {"defaults": "ppf_poles"}}, "smc": {"smc": {"defaults": "ppf_poles"}}}
"""The earlier rule (the PPF law's linearized poles), kept as an option: the theory tests below
use it for its closed-form poles (the practice defaults' integral pole is 0.04/s)."""


def test_pid_defaults_are_the_crazyflie_pid_per_unit_mass_and_px4_attitude():
    """DSLPIDControl's force gains over the Crazyflie's 0.027 kg; PX4's angle P, the rate P at
    4x (a critically damped angle loop), the rate I at PX4's I/P ratio; the attitude loop's
    natural frequency at least 3x the horizontal position loop's."""
    g = controller_of(single_drone("pid", 1.0, (0, 0, 1))).gains()["per_unit"]
    np.testing.assert_allclose(g["kp"], np.array([0.4, 0.4, 1.25]) / 0.027)
    np.testing.assert_allclose(g["kd"], np.array([0.2, 0.2, 0.5]) / 0.027)
    np.testing.assert_allclose(g["ki"], np.full(3, 0.05 / 0.027))
    np.testing.assert_allclose(g["angle_gain"], [6.5, 6.5, 2.8])
    np.testing.assert_allclose(g["rate_gain"], [26.0, 26.0, 11.2])
    np.testing.assert_allclose(g["rate_integral"], [26 * 0.2 / 0.15, 26 * 0.2 / 0.15, 5.6])
    attitude = np.sqrt(np.array(g["rate_gain"]) * g["angle_gain"])[:2]
    assert (attitude >= 3 * np.sqrt(g["kp"][:2])).all()


def test_pid_rule_places_the_ppf_poles_and_the_integral_pole():
    """``s^3 + kd s^2 + kp s + ki = (s + p)(s^2 + 2 zeta w s + w^2)``, and the attitude PD has
    the PPF attitude poles; the numbers of docs/baselines.md."""
    position, attitude = ppf_poles(DEFAULTS)
    g = controller_of(single_drone("pid", 1.0, (0, 0, 1), PPF_RULE["pid"])).gains()["per_unit"]
    p = 0.2 * position.natural_frequency
    for k in range(3):
        cubic = np.polymul([1.0, p[k]], [1.0, position.damping_gain[k], position.stiffness[k]])
        np.testing.assert_allclose([1.0, g["kd"][k], g["kp"][k], g["ki"][k]], cubic, rtol=1e-12)
        pd = [1.0, g["rate_gain"][k], g["rate_gain"][k] * g["angle_gain"][k]]
        np.testing.assert_allclose(sorted(-np.roots(pd)), [attitude.slow[k], attitude.fast[k]])
    np.testing.assert_allclose(g["kp"], [34.195081, 5.6, 1.967944], rtol=1e-6)
    np.testing.assert_allclose(g["kd"], [13.938083, 4.4, 2.636643], rtol=1e-6)
    np.testing.assert_allclose(g["ki"], [20.637829, 1.6, 0.331303], rtol=1e-5)
    np.testing.assert_allclose(g["rate_gain"], [23.0, 53.0, 33.0])
    np.testing.assert_allclose(g["angle_gain"], [42 / 23, 102 / 53, 62 / 33])


def test_smc_rule_is_the_ppf_law_at_its_settled_funnel():
    """``lambda = Kp1, k = Kp2, K = rho_inf beta, phi = rho_inf o``; inside the layer the loop
    has the PPF poles ``Kp1`` and ``Kp2 + beta / o``."""
    position, attitude = ppf_poles(DEFAULTS)
    ctrl = controller_of(single_drone("smc", 1.0, (0, 0, 1), PPF_RULE["smc"],
                                      funnel={"rho_inf": [0.2, 0.3, 0.4]}))  # fmt: skip
    g = ctrl.gains()["per_unit"]
    rho_inf = np.array([0.2, 0.3, 0.4])
    np.testing.assert_allclose(g["surface"], DEFAULTS["kp1"])
    np.testing.assert_allclose(g["linear_gain"], DEFAULTS["kp2"])
    np.testing.assert_allclose(g["switching_gain"], rho_inf * DEFAULTS["beta_position"])
    np.testing.assert_allclose(g["boundary_layer"], rho_inf * DEFAULTS["width_position"])
    inside = np.array(g["linear_gain"]) + np.array(g["switching_gain"]) / g["boundary_layer"]
    np.testing.assert_allclose(g["surface"], position.slow)
    np.testing.assert_allclose(inside, position.fast)
    inside_a = np.array(g["attitude_linear_gain"]) + np.divide(
        g["attitude_switching_gain"], g["attitude_boundary_layer"]
    )
    np.testing.assert_allclose(g["attitude_surface"], attitude.slow)
    np.testing.assert_allclose(inside_a, attitude.fast)


@pytest.mark.parametrize("kind", KINDS)
def test_gains_in_force_units_are_the_per_unit_gains_times_mass_and_inertia(kind):
    platform = {"mass": 2.0, "inertia": [0.5, 0.6, 0.7]}
    ctrl = controller_of(single_drone(kind, 1.0, (0, 0, 1), platform=platform))
    g = ctrl.gains()
    unit, drone0 = g["per_unit"], g["drone0"]
    if kind == "pid":
        np.testing.assert_allclose(drone0["kp_N_per_m"], 2.0 * np.array(unit["kp"]))
        np.testing.assert_allclose(drone0["kd_Ns_per_m"], 2.0 * np.array(unit["kd"]))
        rate = np.array(unit["rate_gain"])
        np.testing.assert_allclose(drone0["attitude_damping_Nms_per_rad"], [0.5, 0.6, 0.7] * rate)
    else:
        lam, k = np.array(unit["surface"]), np.array(unit["linear_gain"])
        np.testing.assert_allclose(drone0["stiffness_N_per_m"], 2.0 * k * lam)
        np.testing.assert_allclose(drone0["switching_N"], 2.0 * np.array(unit["switching_gain"]))


# --- both backends -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kind", "extra"),
    [
        ("pid", ()),
        ("smc", ()),
        ("pid", ("controller.pid.observer=true", "controller.thrust_mapping=norm")),
        ("smc", ("controller.smc.observer=true", "controller.smc.integral_surface=true")),
        ("geometric", ("controller.geometric.observer=true",)),
    ],
)
def test_numba_reproduces_numpy(kind, extra):
    """paper_safe.yaml, 1 s: same events, positions and every logged series equal to rounding
    (measured 1e-15 m; the sums of H X and the LU solve of H^-1 round differently from the
    dense products); with the observer, the integral surface and another thrust mapping too."""
    args = [f"controller.kind={kind}", "duration=1", "controller.on_breach=continue", *extra]
    ref = simulate(load_scenario(PAPER_SAFE, [*args, "controller.backend=numpy"]), progress=False)
    fast = simulate(load_scenario(PAPER_SAFE, args), progress=False)
    assert fast.scenario.controller.backend == "numba"
    assert (fast.status, fast.steps) == (ref.status, ref.steps) == ("completed", 1000)
    keys = [[(e.kind, e.time_s, e.drones, e.axis) for e in r.events] for r in (ref, fast)]
    assert keys[0] == keys[1], keys
    err = np.abs(fast.position - ref.position).max()
    print(f"{kind}: numba vs numpy after 1 s: {err:.3g} m, events {keys[0]}")
    assert err <= 1e-9
    assert list(fast.series) == list(ref.series)
    for name, a in ref.series.items():
        scale = max(1.0, float(np.nanmax(np.abs(a))))
        np.testing.assert_allclose(fast.series[name], a, rtol=0, atol=1e-9 * scale, err_msg=name)


# --- theory --------------------------------------------------------------------------------------


def slowest_pole(kind: str, ctrl, offset: float) -> tuple[float, float]:
    """``(sigma, reach)``: the slowest closed-loop decay rate of the position loop, 1/s (PID's
    cubic; SMC's linear loop inside its layer, poles ``lambda`` and ``k + K / phi``), and the
    time before it applies (0 for PID; SMC's reaching-time bound from ``s0 = lambda offset``)."""
    g = ctrl.gains()["per_unit"]
    if kind == "pid":
        return pid_slowest_pole(g["kp"], g["kd"], g["ki"]), 0.0
    lam, k = np.array(g["surface"]), np.array(g["linear_gain"])
    big_k, phi = np.array(g["switching_gain"]), np.array(g["boundary_layer"])
    reach = reaching_time_bound(lam * offset, k, big_k, phi, 0.0).max()
    return float(np.minimum(lam, k + big_k / phi).min()), float(reach)


@pytest.mark.parametrize("kind", KINDS)
def test_hover_within_1_mm(kind):
    """A drone 0.5 m off on every axis settles to < 1 mm. Settling time from the poles: the
    slowest mode, started from the whole 0.5 m, is at 0.05 mm (20x below the bound, the
    margin for the nonlinear start-up: it amplifies PID's slow mode 1.4x, measured) after
    ``T = t_reach + ln(0.5 m / 0.05 mm) / sigma``: PID, sigma = 0.237/s (the integral pole on
    z), T = 38.9 s; SMC, sigma = 1/s (lambda on z) after the reaching-time bound 1.9 s (z: s0 =
    0.5, k = 0.4, K = phi = 0.1), T = 11.1 s. The tail decays at sigma (within 5 %)."""
    offset = 0.5
    probe = single_drone(kind, 1.0, (offset, -offset, 1.0 + offset), PPF_RULE[kind])
    sigma, reach = slowest_pole(kind, controller_of(probe), offset)
    settle = reach + np.log(offset / 5e-5) / sigma
    run = simulate(probe.with_overrides(duration=float(np.ceil(settle)) + 1.0), progress=False)
    err = np.abs(run.formation_error[:, 0])
    late = run.t >= settle
    t1, t2 = settle - 2.0 / sigma, settle
    e1, e2 = (err[np.searchsorted(run.t, t), 2] for t in (t1, t2))
    rate = np.log(e1 / e2) / (t2 - t1)
    print(
        f"{kind}: sigma = {sigma:.4f}/s, settling time {settle:.1f} s; max |E| after it "
        f"{err[late].max() * 1e3:.4f} mm per axis {err[late].max(axis=0)}; tail decay "
        f"{rate:.4f}/s"
    )
    assert run.status == "completed"
    assert err[late].max() < 1e-3
    assert rate == pytest.approx(sigma, rel=0.05)


def test_pid_integral_removes_a_constant_disturbance():
    """A constant force d (N, m = 1 kg): without integral action the steady error is d / kp
    exactly (``E_ddot = -kp E - kd E_dot + d``; measured to 1e-5); with the rule's ki it goes
    to zero with the slowest pole, below 1 mm after ``T = ln(max |d / kp| / 0.05 mm) / sigma``
    (36.1 s; the anti-windup limit 2 m/s^2 exceeds |d|)."""
    force = np.array([0.3, -0.2, 0.5])
    no_i = simulate(single_drone("pid", 10.0, (0, 0, 1), {"pid": {"ki": 0}}, force),
                    progress=False)  # fmt: skip
    kp = np.array(controller_of(no_i.scenario).gains()["per_unit"]["kp"])
    steady = no_i.formation_error[-1, 0]
    print(f"pid, ki = 0: steady E = {steady} m, d / kp = {force / kp} m")
    np.testing.assert_allclose(steady, force / kp, rtol=1e-3)

    probe = single_drone("pid", 1.0, (0, 0, 1), PPF_RULE["pid"], force=force)
    ctrl = controller_of(probe)
    g = ctrl.gains()["per_unit"]
    sigma = pid_slowest_pole(g["kp"], g["kd"], g["ki"])
    settle = np.log(np.abs(force / np.array(g["kp"])).max() / 5e-5) / sigma  # the rule's kp
    run = simulate(probe.with_overrides(duration=float(np.ceil(settle)) + 1.0), progress=False)
    late = run.t >= settle
    err = np.abs(run.formation_error[late, 0]).max()
    held = np.array(g["ki"]) * run.integral[-1, 0]
    print(f"pid, rule's ki: max |E| after {settle:.1f} s = {err * 1e3:.4f} mm; ki I = {held}")
    assert err < 1e-3
    np.testing.assert_allclose(held, force, rtol=1e-3)  # the integral holds the disturbance


def test_smc_reaches_its_boundary_layer_within_the_bound():
    """Single drone 2 m above its hover point, a constant 0.3 N upward force opposing the
    reaching (D = 0.3 m/s^2 < K + k phi = 0.7 on z with rho_inf = 1: K = phi = 0.5, k = 0.4,
    lambda = 1). Theory: |s| enters the layer within ``(1/k) ln((k s0 + K - D) / (k phi + K -
    D))`` = 2.291 s (tight for a constant opposing D), stays inside, and settles at the residual
    ``D / (k + K / phi)`` = 0.2143 m/s. The crossing is interpolated between logged samples; the
    1 ms control period is the discrete tolerance."""
    d, start = 0.3, 2.0
    scenario = single_drone("smc", 8.0, (0, 0, 1 + start), PPF_RULE["smc"], force=(0, 0, d),
                            funnel={"rho0": 3.0, "rho_inf": 1.0, "decay": 1.0})  # fmt: skip
    run = simulate(scenario, progress=False)
    g = controller_of(scenario).gains()["per_unit"]
    lam, k, big_k, phi = (g[key][2] for key in ("surface", "linear_gain", "switching_gain",
                                                "boundary_layer"))  # fmt: skip
    bound = float(reaching_time_bound(lam * start, k, big_k, phi, d))
    s = run.sliding[:, 0, 2]
    j = int(np.flatnonzero(np.abs(s) <= phi)[0])
    crossing = run.t[j - 1] + (s[j - 1] - phi) / (s[j - 1] - s[j]) * (run.t[j] - run.t[j - 1])
    residual = float(layer_residual(k, big_k, phi, d))
    print(
        f"smc: s0 = {s[0]:.3f}, layer entered at {crossing:.4f} s (bound {bound:.4f} s); "
        f"max |s| after {np.abs(s[j:]).max():.4f} (phi {phi}); final s {s[-1]:.5f} "
        f"(residual {residual:.5f})"
    )
    assert s[0] == pytest.approx(lam * start)
    assert crossing <= bound + 1.0 / scenario.physics.control_rate
    assert crossing >= 0.9 * bound  # the opposing constant disturbance makes the bound tight
    assert np.abs(s[j:]).max() <= phi
    assert s[-1] == pytest.approx(residual, rel=0.01)


@pytest.mark.parametrize("kind", (*KINDS, "geometric"))
def test_paper_safe_without_breach_and_steady_rms_under_3_cm(kind):
    """paper_safe.yaml, full 40 s, flown with ``on_breach: continue`` so that the numbers exist:
    no funnel breach and a steady RMS position error (from 10 s on) under 3 cm with the
    practice defaults (docs/baselines.md gives the measured values)."""
    args = [f"controller.kind={kind}", "controller.on_breach=continue"]
    run = simulate(load_scenario(PAPER_SAFE, args), progress=False)
    s = run.summary
    print(
        f"{kind}: {run.status}, breaches {s['funnel_breaches']}, max |E|/rho "
        f"{s['max_funnel_ratio']:.3f}, rms_position_steady_m {s['rms_position_steady_m']:.4f}"
    )
    assert run.status == "completed"
    assert s["funnel_breaches"] == 0
    assert s["rms_position_steady_m"] < 0.03


# --- the command ---------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_run_names_the_controller_in_the_summary(kind, tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "ppfc_mj.cli", "run", str(PAPER_SAFE), "--set",
         f"controller.kind={kind}", "--duration", "1", "--no-record", "--out", str(tmp_path / "o")],
        cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True,
        text=True, timeout=300,
    )  # fmt: skip
    summary: dict[str, Any] = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["controller"] == kind, proc.stderr
    assert summary["status"] in ("completed", "stopped_on_breach")
    assert proc.returncode == (0 if summary["safe"] else 1), proc.stdout + proc.stderr
