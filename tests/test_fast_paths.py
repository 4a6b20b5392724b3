"""Every fast path gives the reference path's run: the compiled kernel (``controller.backend:
numba``) against the numpy controller and plant, and the wrench rotor route against MuJoCo's
site actuators, on the shipped scenarios and on every feature the kernel implements.

Tolerances: the two backends do the same floating-point operations element by element, but
reductions (matrix products, network sums) may round differently in the last bit. Without
contacts that stays at 1e-15 m. ``paper.yaml`` has its leader and follower 1 touch at
t = 0.603 s, and MuJoCo's contact solver turns those last-bit differences into about 3e-10 m
(measured); hence 1e-9 m there. The wrench route sums the same rotor forces in another order
(qfrc from one wrench per drone instead of one moment row per rotor): 1e-6 m, the issue's bound.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from ppfc_mj import load_scenario, parse_scenario, simulate
from ppfc_mj.control.base import controller_class
from ppfc_mj.control.laws.coupling import csr, lu_factors
from ppfc_mj.control.safety import SAFETY_SERIES
from ppfc_mj.runspec import build
from ppfc_mj.sim.parts import make_scene
from ppfc_mj.sim.result import series_shapes

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def run(name: str, *overrides: str):
    return simulate(load_scenario(SCENARIOS / f"{name}.yaml", list(overrides)), progress=False)


def logged_series(result) -> dict[str, tuple[int, int]]:
    """The series a run of its controller and world logs: the plant's, the world's, the
    controller's telemetry (with the safety filter's series in a filtered run), the
    estimator's."""
    widths = dict(controller_class(result.spec.controller_kind).telemetry_widths)
    if result.spec.filtered:  # the safety filter's series
        widths.update(dict.fromkeys(SAFETY_SERIES, 1))
    estimated = result.spec.estimator is not None  # the estimator's series
    return series_shapes(result.n_drones, widths, result.spec.world_series, estimated)


def event_keys(result) -> list[tuple]:
    return [(e.kind, e.time_s, e.drones, e.axis, e.detail) for e in result.events]


def assert_same_run(
    ref, fast, position_tol: float, rel_tol: float = 1e-6, every_min_time: bool = True
) -> None:
    """Same status, reason, steps, events and logged rows; positions within ``position_tol``.

    ``every_min_time``: every pair's time of closest approach agrees exactly; else only the
    closest pair's (in a large formation at rest many pairs keep their distance to the last
    digits, and which step holds the minimum is then decided by rounding)."""
    assert (fast.status, fast.reason, fast.steps) == (ref.status, ref.reason, ref.steps)
    assert event_keys(fast) == event_keys(ref)
    np.testing.assert_allclose(
        [e.value or 0.0 for e in fast.events], [e.value or 0.0 for e in ref.events], rtol=1e-12
    )
    np.testing.assert_array_equal(fast.t, ref.t)
    assert set(fast.series) == set(ref.series) == set(logged_series(ref))
    assert list(fast.series) == list(ref.series)
    err = np.abs(fast.position - ref.position).max()
    assert err <= position_tol, f"positions differ by {err:.3g} m"
    for name, a in ref.series.items():
        b = fast.series[name]
        assert b.shape == a.shape, name
        if name == "nearest_partner":
            assert_same_partners(ref, fast, position_tol)
            continue
        scale = max(1.0, float(np.nanmax(np.abs(a)))) if a.size else 1.0
        np.testing.assert_allclose(b, a, rtol=0, atol=rel_tol * scale, err_msg=name)
    np.testing.assert_array_equal(fast.pairs, ref.pairs)
    np.testing.assert_allclose(fast.pair_distance, ref.pair_distance, rtol=0, atol=position_tol)
    np.testing.assert_allclose(fast.min_distance, ref.min_distance, rtol=0, atol=position_tol)
    if every_min_time:
        np.testing.assert_array_equal(fast.min_distance_time, ref.min_distance_time)
    k = int(np.argmin(ref.min_distance))
    assert int(np.argmin(fast.min_distance)) == k
    assert fast.min_distance_time[k] == ref.min_distance_time[k]
    assert fast.neighbour_cutoff_m == ref.neighbour_cutoff_m
    np.testing.assert_allclose(
        fast.drone_min_distance, ref.drone_min_distance, rtol=0, atol=position_tol
    )
    a, b = ref.closest_approach(), fast.closest_approach()
    assert (a is None) == (b is None)
    if a is not None:
        assert abs(a[0] - b[0]) <= position_tol and a[1:] == b[1:]
    if every_min_time:
        np.testing.assert_array_equal(fast.drone_min_partner, ref.drone_min_partner)
        np.testing.assert_array_equal(fast.drone_min_time, ref.drone_min_time)


def assert_same_partners(ref, fast, position_tol: float) -> None:
    """Each drone's nearest neighbour per sample: the same drone, or (a tie broken by the last
    bits, as between grid neighbours at rest) one exactly as near within ``position_tol``."""
    a, b = ref.nearest_partner, fast.nearest_partner
    rows, drones = np.nonzero(a != b)
    assert np.all((a[rows, drones] >= 0) & (b[rows, drones] >= 0)), "found by one backend only"
    pos = ref.position
    to_a = np.linalg.norm(pos[rows, drones] - pos[rows, a[rows, drones]], axis=-1)
    to_b = np.linalg.norm(pos[rows, drones] - pos[rows, b[rows, drones]], axis=-1)
    np.testing.assert_allclose(to_b, to_a, rtol=0, atol=2 * position_tol)


# --- the compiled kernel against the numpy reference -----------------------------------------


@pytest.fixture(scope="module")
def paper_numpy():
    return run("paper", "controller.backend=numpy")


def test_numba_reproduces_numpy_on_the_paper_scenario(paper_numpy, scenario_run):
    """The whole 40 s: same events (the contact at 0.603 s), positions within 1e-9 m.

    Up to the contact the two agree to rounding. In the contact the leader and follower 1 ask
    for rotor forces of up to 70 kN (the paper's 1.25 kg m^2 airframe), and MuJoCo's contact
    solver turns last-bit differences into 1.2e-8 of those scales (measured): the logged series
    are compared at 1e-7 of their scale after it, 1e-12 before it."""
    fast = scenario_run(SCENARIOS / "paper.yaml")  # the default backend
    ref = paper_numpy
    assert fast.scenario.controller.backend == "numba"
    assert ref.scenario.controller.backend == "numpy"
    err = np.abs(fast.position - ref.position).max()
    print(f"paper.yaml, numba vs numpy: max position difference {err:.3g} m")
    assert_same_run(ref, fast, position_tol=1e-9, rel_tol=1e-7)
    assert [e.kind for e in fast.events] == ["contact"]
    before = ref.t < ref.events[0].time_s
    for name, a in ref.series.items():
        scale = max(1.0, float(np.abs(a).max()))
        b = fast.series[name]
        np.testing.assert_allclose(b[before], a[before], rtol=0, atol=1e-12 * scale, err_msg=name)


def test_numba_reproduces_numpy_without_contacts_to_rounding():
    ref = run("paper_safe", "duration=10", "controller.backend=numpy")
    fast = run("paper_safe", "duration=10")
    err = np.abs(fast.position - ref.position).max()
    print(f"paper_safe.yaml (10 s), numba vs numpy: {err:.3g} m")
    assert_same_run(ref, fast, position_tol=1e-12, rel_tol=1e-10)


def test_numba_reproduces_numpy_on_the_realistic_platform():
    """Rotor limits, roll/pitch-first saturation and motor lag, on both rotor routes."""
    for route in ("actuators", "wrench"):
        args = ("duration=10", f"physics.rotor_route={route}")
        ref = run("realistic", *args, "controller.backend=numpy")
        fast = run("realistic", *args)
        assert_same_run(ref, fast, position_tol=1e-12, rel_tol=1e-10)
        assert np.nanmax(fast.rotor_command) == pytest.approx(6.0)  # saturation was exercised


FEATURES = {
    "noise, distributed coupling, literal law, 500 Hz control, wrench route": (
        "paper_safe",
        "sensors.position_noise=0.01", "sensors.velocity_noise=0.02",
        "sensors.attitude_noise=0.002", "sensors.rate_noise=0.01",
        "controller.coupling=distributed", "controller.position_law=literal",
        "physics.control_rate=500", "physics.rotor_route=wrench",
    ),
    "waypoints, constant yaw, thrust norm, 1 kHz logging": (
        "realistic",
        "reference.path={kind: waypoints, points: [[2, 2, 0], [2, 2, 2], [0, 0, 3]], "
        "times: [0, 1, 2]}",
        "reference.yaw={kind: constant, value: 0.3}",
        "controller.thrust_mode=norm", "logging.rate=1000",
    ),
    "line reference, chain graph of 8": ("v_formation_8",),
    "a ring turning with its circle (reference.formation_heading: path)": ("ring_7",),
    "a triangle turning with the paper's helix, chains": (
        "ring_7", "formation.kind=polygon", "formation.sides=3", "formation.count=6",
        "formation.centre=false", "formation.topology=chain", "reference.path={kind: helix}",
    ),
    "rigid-body attitude model, measured yaw, tilt limit": (
        "realistic", "controller.attitude_model=rigid_body",
        "controller.roll_pitch_yaw=measured", "controller.max_tilt_deg=20",
    ),
    "controller model mismatch (mass, inertia): the composite disturbances": (
        "paper_safe", "controller.model.mass=0.8", "controller.model.inertia=[1.0, 1.5, 2.0]",
        "controller.on_breach=continue",
    ),
    "hover, estimators off": (
        "ablation_no_estimators", "reference.path={kind: hover, position: [1, 1, 1]}",
    ),
    "several disturbance terms": ("harsh_disturbance",),
    "communication: 50 ms delay, 20 % loss, 50 Hz messages": (
        "paper_safe", "communication={delay: 0.05, loss: 0.2, rate: 50}",
    ),
    "communication on a baseline (pid), a chain of 8: 20 ms, 30 % loss, 100 Hz": (
        "v_formation_8", "controller.kind=pid", "controller.on_breach=continue",
        "communication={delay: 0.02, loss: 0.3, rate: 100}",
    ),
    "wind: moderate turbulence and a gust through the airspeed drag, on the realistic platform": (
        "realistic",
        "truth.wind={mean: [1, 0.5, 0], turbulence: {intensity: moderate}, "
        "gusts: [{time: 0.5, duration: 1, amplitude: [0, 2, -0.5]}]}",
    ),
    "breach, stop": ("paper_safe", "funnel.rho_inf=0.02", "funnel.decay=4"),
    "rotor faults at 1 s (weak, stopped, stuck past the limit), breach, stop": (
        "realistic",
        "faults=[{drone: 1, rotor: 0, time: 1, thrust_factor: 0.5}, "
        "{drone: 2, rotor: 3, time: 1, thrust_factor: 0}, "
        "{drone: 3, rotor: 1, time: 1, kind: stuck, value: 9}]",
    ),
    "rotor faults at 1 s, lagged and ideal motors, wrench route, flying on past breaches": (
        "realistic", "physics.rotor_route=wrench", "controller.on_breach=continue",
        "drones[2].platform.motor_time_constant=0",
        "faults=[{drone: 1, rotor: 0, time: 1, thrust_factor: 0.5}, "
        "{drone: 2, rotor: 2, time: 1, kind: stuck, value: 2}]",
    ),
    "downwash, follower 1 flying 0.5 m below the leader": (
        "paper_safe", "truth.downwash=true", "drones[1].offset=[-0.1, 0, -0.5]",
    ),
    "downwash (its own spread), wrench route": (
        "paper_safe", "truth.downwash={spread: 0.2}", "drones[1].offset=[-0.1, 0, -0.5]",
        "physics.rotor_route=wrench",
    ),
    "breaches, continue": (  # until just before the first contact (0.64 s)
        "paper_safe", "funnel.rho_inf=0.02", "funnel.decay=4", "controller.on_breach=continue",
        "duration=0.6",
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", FEATURES, ids=list(FEATURES))
def test_numba_reproduces_numpy_feature_by_feature(case):
    name, *overrides = FEATURES[case]
    overrides = ["duration=2", *overrides]
    ref = run(name, *overrides, "controller.backend=numpy")
    fast = run(name, *overrides)
    assert_same_run(ref, fast, position_tol=1e-10, rel_tol=1e-8)
    if "stop" in case:
        assert fast.status == "stopped_on_breach"
    if "continue" in case:
        assert fast.status == "completed" and len(fast.events) >= 5


def test_both_backends_stop_a_diverging_run_alike():
    path = Path(__file__).resolve().parent / "scenarios_fail" / "diverging.yaml"
    runs = [simulate(load_scenario(path, [f"controller.backend={b}"]), progress=False)
            for b in ("numpy", "numba")]  # fmt: skip
    ref, fast = runs
    assert ref.status == fast.status == "diverged"
    assert_same_run(ref, fast, position_tol=1e-10, rel_tol=1e-8)


# --- the wrench route against the actuator route ---------------------------------------------


@pytest.mark.parametrize("name", ["paper", "realistic"])
def test_wrench_route_reproduces_the_actuator_route(name, scenario_run):
    """Full duration, compiled backend; ``realistic`` exercises the exact motor filter."""
    actuators = scenario_run(SCENARIOS / f"{name}.yaml")
    wrench = run(name, "physics.rotor_route=wrench")
    assert actuators.scenario.physics.rotor_route == "actuators"
    err = np.abs(wrench.position - actuators.position).max()
    print(f"{name}.yaml, wrench vs actuator route: {err:.3g} m")
    assert err <= 1e-6
    assert (wrench.status, event_keys(wrench)) == (actuators.status, event_keys(actuators))
    thrust_scale = max(1.0, float(np.abs(actuators.rotor_thrust).max()))
    np.testing.assert_allclose(
        wrench.rotor_thrust, actuators.rotor_thrust, atol=1e-6 * thrust_scale
    )
    np.testing.assert_allclose(wrench.min_distance, actuators.min_distance, atol=1e-6)


def test_wrench_route_on_the_numpy_path_matches_too():
    a = run("realistic", "duration=2", "controller.backend=numpy")
    w = run("realistic", "duration=2", "controller.backend=numpy", "physics.rotor_route=wrench")
    assert np.abs(w.position - a.position).max() <= 1e-9
    np.testing.assert_allclose(w.rotor_thrust, a.rotor_thrust, atol=1e-9)


def test_wrench_scene_resets_its_motors_like_mujoco():
    """After reset, the filter state (hover) and the force of the forward pass agree bitwise."""
    scenes = {
        r: make_scene(
            build(load_scenario(SCENARIOS / "realistic.yaml", [f"physics.rotor_route={r}"]))
        )
        for r in ("actuators", "wrench")
    }
    a, w = scenes["actuators"], scenes["wrench"]
    assert a.model.nu == 16 and w.model.nu == 0 and w.model.nuser_site == 5
    np.testing.assert_array_equal(w.rotor_act, a.rotor_act)
    np.testing.assert_array_equal(w.rotor_force, a.rotor_force)
    for scene in (a, w):  # one step at a commanded thrust: the next force is MuJoCo's
        scene.rotor_ctrl[:] = 4.0
    predicted = w.rotor_force_next()
    np.testing.assert_array_equal(a.rotor_force_next(), predicted)
    mujoco.mj_step(a.model, a.data)
    np.testing.assert_array_equal(predicted.ravel(), a.data.actuator_force)


# --- pieces of the fast path ------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["grid", "v"])
@pytest.mark.parametrize("topology", ["chain", "nearest"])
def test_sparse_coupling_solves_like_the_inverse(kind, topology):
    s = parse_scenario(
        {"name": "x", "formation": {"kind": kind, "count": 37, "topology": topology}}
    )
    h = build(s).topology.coupling
    lower, upper = lu_factors(h)
    np.testing.assert_allclose((lower + np.eye(len(h))) @ upper, h, atol=1e-12)
    ptr, idx, val = csr(h)
    dense = np.zeros_like(h)
    for i in range(len(h)):
        dense[i, idx[ptr[i] : ptr[i + 1]]] = val[ptr[i] : ptr[i + 1]]
    np.testing.assert_array_equal(dense, h)
    assert len(val) == np.count_nonzero(h)
    # Sparse factors: without pivoting the fill stays within the band of the drone numbering.
    rows, cols = np.nonzero(h)
    band = int(np.abs(rows - cols).max())
    assert np.count_nonzero(lower) + np.count_nonzero(upper) <= len(h) * (2 * band + 1)
    assert band <= 7  # ceil(sqrt(37)) columns


def test_lu_without_pivoting_rejects_a_non_m_matrix():
    with pytest.raises(ValueError, match="pivot 0"):
        lu_factors(np.array([[0.0, 1.0], [1.0, 0.0]]))


SHIPPED = sorted(p.stem for p in SCENARIOS.glob("*.yaml"))


@pytest.mark.parametrize("name", SHIPPED)
def test_both_backends_agree_on_every_shipped_scenario(name):
    """The first 0.3 s of every shipped scenario (the start-up transient, where the errors are
    largest; 0.1 s of the 1024 drones, whose numpy steps take 15 ms): same status and events,
    positions within 1e-9 m."""
    duration = "duration=0.1" if name == "grid_1024" else "duration=0.3"
    ref = run(name, duration, "controller.backend=numpy")
    fast = run(name, duration)
    assert_same_run(ref, fast, position_tol=1e-9, rel_tol=1e-8, every_min_time=ref.n_drones <= 8)
