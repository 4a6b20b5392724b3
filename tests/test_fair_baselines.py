"""The baselines as practitioners build them, against theory (docs/baselines.md).

Single drones on a hover reference (no drag unless said), so that each check has a closed-form
prediction: PID's residual against a sinusoidal force is its linear closed loop's frequency
response; conditional integration holds the integral while the thrust vector is cut; SMC with
``K > D`` reaches its layer within the reaching-law bound; the PPF law's observer on a baseline
cancels a constant force.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from ppfc_mj import parse_scenario, simulate
from ppfc_mj.control.laws.pid import pid_residual_gain
from ppfc_mj.control.laws.sliding import reaching_time_bound
from ppfc_mj.runspec import build
from ppfc_mj.sim.parts import make_parts

CONSTANT = np.pi / 2  # sin(0 t + pi/2) = 1: a constant force of the amplitude


def drone(kind: str, duration: float, start, controller=None, force=(), **top: Any):
    """One drone hovering at (0, 0, 1), yaw 0, no drag; ``force`` a list of truth sinusoids."""
    return parse_scenario(
        {
            "name": f"{kind}_fair",
            "duration": duration,
            "truth": {"linear_drag": 0.0, "angular_drag": 0.0, "force": list(force),
                      "torque": []},
            "reference": {
                "path": {"kind": "hover", "position": [0.0, 0.0, 1.0]},
                "yaw": {"kind": "constant", "value": 0.0},
            },
            "drones": [{"position": list(start)}],
            "topology": {"pinning": [1.0]},
            "funnel": {"rho0": 3.0, "rho_inf": 1.0, "decay": 1.0},
            "controller": {"kind": kind, "on_breach": "continue", **(controller or {})},
            **top,
        }
    )  # fmt: skip


def gains(scenario) -> dict[str, list[float]]:
    return make_parts(build(scenario)).controller.gains()["per_unit"]


def test_pid_residual_is_the_linear_closed_loops_frequency_response():
    """A force 0.1 sin t (N, 1 kg) on z: the steady error's amplitude is ``0.1 |E/d|(j 1)`` of
    ``(s^3 + kd s^2 + kp s + ki) E = s d`` (the z loop sees the thrust directly, the tilt
    compensation keeps it linear). Measured over the last two periods, within 10 %."""
    w, amp = 1.0, 0.1
    force = [{"amplitude": [0.0, 0.0, amp], "frequency": w}]
    scenario = drone("pid", 16.0, (0, 0, 1), force=force)
    g = gains(scenario)
    predicted = amp * float(pid_residual_gain(g["kp"][2], g["kd"][2], g["ki"][2], w))
    run = simulate(scenario, progress=False)
    late = run.t >= run.t[-1] - 2 * (2 * np.pi / w)
    z = run.formation_error[late, 0, 2]
    measured = 0.5 * (z.max() - z.min())
    print(f"pid z residual: measured {measured * 1e3:.4f} mm, predicted {predicted * 1e3:.4f} mm")
    assert run.status == "completed"
    assert measured == pytest.approx(predicted, rel=0.10)


def test_conditional_integration_holds_while_the_thrust_vector_is_cut():
    """A 5 degree tilt limit and a drone 0.5 m off in x: the horizontal demand is cut for the
    first second or so. Logged every control step (row k: the state after step k and that
    step's flag), the integral never changes in a step that was limited, and changes in the
    steps that were not (the loop is integrating again)."""
    scenario = drone("pid", 4.0, (0.5, 0, 1), {"max_tilt_deg": 5.0, "backend": "numpy"},
                     physics={"control_rate": 200, "timestep": 0.005},
                     logging={"rate": 200})  # fmt: skip
    run = simulate(scenario, progress=False)
    limited = run.series["thrust_limited"][1:, 0, 0] > 0.5  # row k: the step that made I[k]
    step = np.abs(np.diff(run.integral[:, 0], axis=0)).max(axis=1)
    print(f"limited steps {limited.sum()} of {limited.size}; max |dI| while limited "
          f"{step[limited].max():.3g}, while free {step[~limited].max():.3g}")  # fmt: skip
    assert limited.sum() >= 20 and (~limited).sum() >= 20
    assert step[limited].max() == 0.0
    assert step[~limited].max() > 0.0


def test_smc_with_k_above_the_bound_reaches_its_layer_within_the_reaching_time():
    """A constant 0.3 N upward force (1 kg) opposes the reaching from 2 m above: the rule's
    bound is D = 0.3 m/s^2 (the force's amplitude, no drag), K = 1.5 D, phi = K / 10. Theory:
    ``|s|`` enters the layer within ``(1/k) ln((k s0 + K - D) / (k phi + K - D))`` and stays."""
    d, start = 0.3, 2.0
    force = [{"amplitude": [0.0, 0.0, d], "frequency": 0.0, "phase": CONSTANT}]
    # The surface and linear gain of the earlier rule (lambda 1, k 0.4 /s on z): a reaching
    # demand k s0 the rotors can give (the theory has no actuator limit; the practice defaults'
    # k s0 = 92 m/s^2 saturates the rotors for the first 0.3 s).
    smc = {"smc": {"surface": [2.0, 2.0, 1.0], "linear_gain": [10.0, 1.0, 0.4]}}
    scenario = drone("smc", 8.0, (0, 0, 1 + start), smc, force=force)
    g = gains(scenario)
    lam, k, big_k, phi = (g[key][2] for key in ("surface", "linear_gain", "switching_gain",
                                                "boundary_layer"))  # fmt: skip
    assert big_k == pytest.approx(1.5 * d) and phi == pytest.approx(big_k / 10.0)
    bound = float(reaching_time_bound(lam * start, k, big_k, phi, d))
    run = simulate(scenario, progress=False)
    s = run.sliding[:, 0, 2]
    j = int(np.flatnonzero(np.abs(s) <= phi)[0])
    crossing = run.t[j - 1] + (s[j - 1] - phi) / (s[j - 1] - s[j]) * (run.t[j] - run.t[j - 1])
    print(f"smc: K = {big_k:.3f}, phi = {phi:.4f}; layer at {crossing:.4f} s, bound {bound:.4f}")
    assert crossing <= bound + 1.0 / scenario.physics.control_rate
    assert crossing >= 0.9 * bound  # a constant opposing d makes the bound tight
    assert np.abs(s[j:]).max() <= phi


@pytest.mark.parametrize("kind", ["pid", "smc", "geometric"])
def test_the_observer_on_a_baseline_cancels_a_constant_force(kind):
    """A constant force (0.3, -0.2, 0.5) N on a 1 kg drone, PID without its integral: with the
    PPF law's observer (``KIND.observer: true``) the steady error is below 1 mm; without it the
    law alone leaves ``d / kp`` (PID, geometric) or the layer residual (SMC), far above."""
    force = [{"amplitude": [0.3, -0.2, 0.5], "frequency": 0.0, "phase": CONSTANT}]
    block = {"pid": {"ki": 0.0}} if kind == "pid" else {}
    errors = []
    for observer in (False, True):
        own = {**block.get(kind, {}), "observer": observer}
        run = simulate(drone(kind, 8.0, (0, 0, 1), {kind: own}, force), progress=False)
        errors.append(float(np.linalg.norm(run.formation_error[-1, 0])))
    print(f"{kind}: steady |E| without the observer {errors[0] * 1e3:.3f} mm, with "
          f"{errors[1] * 1e3:.4f} mm")  # fmt: skip
    assert errors[1] < 1e-3
    assert errors[0] > 5 * errors[1]
