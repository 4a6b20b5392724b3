"""The composite disturbances (``d_composite_*``, issue 19) against theory and the physics.

What each observer is meant to estimate in its own model: the true acceleration less what the
controller's nominal model predicts from the true wrench (:mod:`ppfc_mj.control.laws.composite`).
Checked here against what it must be by construction (rest, a known force, a known mass error),
against MuJoCo's own integration (finite differences of the logged state), between the two
backends, and in the summary's observer errors.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ppfc_mj import load_scenario, parse_scenario, simulate
from ppfc_mj.analysis.metrics import observer_target
from ppfc_mj.control.laws.attitude import gyroscopic_terms
from ppfc_mj.rotation import quat_wxyz_to_matrix
from ppfc_mj.sim.result import RunResult

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
G = 9.8
DT = 0.001  # the scenarios' physics step, s; the runs here log every step


def _hover(mass_hat: float | None = None, **extra: Any) -> RunResult:
    """One paper airframe (1 kg) at rest on its hover reference at 1 m, no truth effects;
    its controller believes ``mass_hat`` (``None``: the true mass)."""
    data: dict[str, Any] = {
        "name": "hover_composite",
        "duration": 3.0,
        "physics": {"timestep": DT, "control_rate": 1000, "gravity": G, "floor_collisions": False},
        "platform": {"mass": 1.0, "inertia": [1.25, 1.25, 2.5], "arm_length": 0.1},
        "truth": {"linear_drag": 0.0, "angular_drag": 0.0, "force": [], "torque": []},
        "reference": {
            "path": {"kind": "hover", "position": [0.0, 0.0, 1.0]},
            "yaw": {"kind": "constant", "value": 0.0},
        },
        "drones": [{"position": [0.0, 0.0, 1.0]}],
        "topology": {"pinning": [1]},
        "logging": {"rate": 1000},
        "controller": {"backend": "numpy", "model": {"mass": mass_hat}},
        **extra,
    }
    return simulate(parse_scenario(data), progress=False)


def _paper(*overrides: str) -> RunResult:
    """The paper's four drones, 30 deg initial attitudes, logged every step; 0.5 s: before the
    hulls touch (0.61 s), so no contact force is missing from the truth."""
    r = simulate(
        load_scenario(
            SCENARIOS / "paper.yaml",
            ["duration=0.5", "logging.rate=1000", "controller.on_breach=continue", *overrides],
        ),
        progress=False,
    )
    assert r.status == "completed" and not [e for e in r.events if e.kind == "contact"]
    return r


def test_at_rest_without_effects_the_composite_is_zero_to_rounding() -> None:
    r = _hover()
    assert r.status == "completed"
    np.testing.assert_allclose(r.d_composite_position, 0.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.d_composite_attitude, 0.0, rtol=0, atol=1e-12)
    assert np.abs(r.velocity).max() < 1e-9  # it really stayed at rest


def test_with_the_true_model_the_position_composite_is_the_injected_force() -> None:
    """Drag and ``0.1 sin t`` on tilted, turning drones: what the true-mass model leaves is the
    truth effects' force / m, ``d_true_position``."""
    r = _paper()
    assert np.abs(r.d_true_position).max() > 0.05
    np.testing.assert_allclose(r.d_composite_position, r.d_true_position, rtol=0, atol=1e-12)


def test_a_mass_error_is_in_the_position_composite() -> None:
    """``controller.model.mass=0.8`` (1 kg true): ``D_z = d_true_z + U1 R22 (1/m - 1/m_hat)``
    with ``U1`` the coming step's thrust (ideal rotors: the command); x and y alike."""
    r = _paper("controller.model.mass=0.8")
    u1 = r.rotor_command.sum(axis=2)
    axis = quat_wxyz_to_matrix(r.quat_wxyz)[..., :, 2]  # R e3
    expected = r.d_true_position + u1[..., None] * axis * (1.0 / 1.0 - 1.0 / 0.8)
    np.testing.assert_allclose(r.d_composite_position, expected, rtol=0, atol=1e-11)


def test_hovering_with_a_mass_error_the_composite_is_g_times_one_less_m_over_m_hat() -> None:
    """At hover ``U1 R22 = m (a_z + g)``, so ``D_z = (a_z + g) (1 - m / m_hat)`` exactly; ``a_z``
    from MuJoCo's own step (its velocity's difference) and -> 0 once the observer has settled:
    ``D_z = g (1 - 1 / 0.8) = -2.45`` m/s^2."""
    r = _hover(0.8, metrics={"steady_after": 2.0})
    d_z = r.d_composite_position[:-1, 0, 2]
    a_z = np.diff(r.velocity[:, 0, 2]) / DT
    np.testing.assert_allclose(d_z, (a_z + G) * (1.0 - 1.0 / 0.8), rtol=0, atol=1e-9)
    late = r.t[:-1] >= 2.0  # the position loop is still settling: |a_z| < 1e-3 m/s^2
    assert np.abs(a_z[late]).max() < 1e-3
    np.testing.assert_allclose(d_z[late], G * (1.0 - 1.0 / 0.8), rtol=0, atol=0.25e-3)
    np.testing.assert_allclose(r.d_true_position, 0.0, atol=0)  # nothing injected
    # The observer does estimate it, and the summary's observer error says so.
    assert r.d_hat_position[r.t >= 2.0, 0, 2] == pytest.approx(-2.45, abs=1e-3)
    assert r.summary["observer_error_position"] < 1e-3


def test_the_position_composite_is_what_mujoco_integrates_less_the_model() -> None:
    """MuJoCo's step: ``v_{k+1} = v_k + dt a_k`` with the acceleration of the step's forces, so
    ``D_k = (v_{k+1} - v_k) / dt - (U1 R e3 / m_hat - g e3)`` to rounding (``U1``: the
    requested thrust, which the ideal rotors produce)."""
    for mass in (1.0, 0.8):
        r = _paper(f"controller.model.mass={mass}")
        accel = np.diff(r.velocity, axis=0) / DT
        axis = quat_wxyz_to_matrix(r.quat_wxyz[:-1])[..., :, 2]
        model = r.wrench[:-1, :, :1] * axis / mass - np.array([0.0, 0.0, G])
        np.testing.assert_allclose(r.d_composite_position[:-1], accel - model, rtol=0, atol=1e-8)


def test_the_attitude_composite_is_the_euler_acceleration_less_the_paper_model() -> None:
    """The logged Euler angles' second difference less ``tau / I + f2`` (rates from the first
    difference) equals the composite within the discretization error of those differences:
    MuJoCo integrates the quaternion with the body rate after the step, and ``T(Xi)`` turns
    within it, which leaves ``O(dt (|Xi_dot| |Xi_ddot| + |Xi_dot|^3))`` per sample (measured:
    below 0.9 of that with factor 1; allowed: 2, plus the rounding of a second difference).
    The injected-only truth fails the same check by orders of magnitude."""
    r = _paper()
    euler = np.unwrap(r.euler, axis=0)
    rate = np.diff(euler, axis=0)[:-1] / DT  # Xi_dot at k (from k - 1, k), k = 1 .. T-2
    accel = np.diff(euler, 2, axis=0) / DT**2  # centred at k
    inertia = np.array([1.25, 1.25, 2.5])
    n = rate.shape[0] * rate.shape[1]
    f2 = gyroscopic_terms(rate.reshape(n, 3), np.broadcast_to(inertia, (n, 3))).reshape(rate.shape)
    measured = accel - (r.wrench[1:-1, :, 1:] / inertia + f2)
    w = np.linalg.norm(rate, axis=2, keepdims=True)
    a = np.linalg.norm(accel, axis=2, keepdims=True)
    tol = 2.0 * DT * (w * a + w**3) + 1e-8
    composite = r.d_composite_attitude[1:-1]
    assert np.all(np.abs(composite - measured) <= tol)
    assert np.mean(np.abs(composite) > 10 * tol) > 0.5  # not a vacuous check (measured: 0.67)
    injected = r.d_true_attitude[1:-1]
    assert np.mean(np.abs(injected - measured) > 10 * tol) > 0.5


def test_the_rigid_body_model_leaves_only_the_injected_torque() -> None:
    """With ``attitude_model: rigid_body`` and the true inertia the model is MuJoCo's rigid body:
    the composite is the effects' torque as Euler acceleration, ``T I^-1 tau_eff``
    (``d_true_attitude``), to rounding, even at 30 deg."""
    r = _paper("controller.attitude_model=rigid_body")
    np.testing.assert_allclose(r.d_composite_attitude, r.d_true_attitude, rtol=0, atol=1e-9)
    assert np.abs(r.d_true_attitude).max() > 0.05


def test_both_backends_log_the_same_composite() -> None:
    overrides = ("controller.model.mass=0.8", "controller.model.inertia=[1.0, 1.5, 2.0]")
    ref = _paper(*overrides, "controller.backend=numpy")
    fast = _paper(*overrides, "controller.backend=numba")
    for part in ("position", "attitude"):
        a, b = ref.series[f"d_composite_{part}"], fast.series[f"d_composite_{part}"]
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * np.abs(a).max(), err_msg=part)


def test_the_summary_measures_the_observers_against_their_targets() -> None:
    """``observer_error_*`` = max |D_hat - (D_composite - nn)| / max |D_composite - nn| over
    the steady window, recomputed here from the logged series."""
    hover = _hover(0.8, metrics={"steady_after": 1.0})
    assert hover.summary["observer_error_attitude"] is None  # nothing to estimate: D_Xi = 0
    r = _paper("controller.model.mass=0.8", "metrics.steady_after=0.2")
    steady = r.t >= 0.2
    for part in ("position", "attitude"):
        target = r.series[f"d_composite_{part}"] - r.series[f"network_{part}"]
        np.testing.assert_array_equal(observer_target(r, part), target)
        d = target[steady]
        expected = np.abs(r.series[f"d_hat_{part}"][steady] - d).max() / np.abs(d).max()
        assert r.summary[f"observer_error_{part}"] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("route", ["actuators", "wrench"])
def test_the_composite_takes_the_coming_steps_rotor_forces(route: str) -> None:
    """Lagged motors (30 ms) on both rotor routes, the controller believing 0.9 kg: row ``k``'s
    composite is MuJoCo's step ``k -> k+1`` (velocity difference) less the model with the
    thrust of *that* step, which ``rotor_thrust`` logs one row later; the last step's thrust
    (``rotor_thrust`` of row ``k``) would be wrong by the motor lag."""
    r = simulate(
        load_scenario(
            SCENARIOS / "realistic.yaml",
            [
                "duration=1",
                "logging.rate=1000",
                "controller.on_breach=continue",
                f"physics.rotor_route={route}",
                "controller.model.mass=0.9",
                "controller.backend=numpy",
            ],
        ),  # fmt: skip
        progress=False,
    )
    assert r.status == "completed" and not [e for e in r.events if e.kind == "contact"]
    accel = np.diff(r.velocity, axis=0) / DT
    axis = quat_wxyz_to_matrix(r.quat_wxyz[:-1])[..., :, 2]
    fall = np.array([0.0, 0.0, G])
    for thrust, agrees in ((r.rotor_thrust[1:], True), (r.rotor_thrust[:-1], False)):
        model = thrust.sum(axis=2)[..., None] * axis / 0.9 - fall
        err = np.abs(r.d_composite_position[:-1] - (accel - model)).max()
        assert (err < 1e-9) if agrees else (err > 1e-2), err
