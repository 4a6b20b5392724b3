"""The safety filter (issue 18): its QP against OSQP, its barrier's derivative, its closed loop on
both backends and every controller, obstacles and the formation schedule."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import osqp
import pytest
import scipy.sparse as sp
from test_fast_paths import assert_same_run

from ppfc_mj import ScenarioError, load_scenario, simulate
from ppfc_mj.control.laws.barrier import (
    ROW,
    braking_barrier,
    obstacle_geometry,
    pair_geometry,
    qp_project,
)
from ppfc_mj.reference.schedule import min_jerk
from ppfc_mj.world.obstacles import Obstacle, clearance

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _solve(g: np.ndarray, b: np.ndarray, x0: np.ndarray):
    rows = np.zeros((len(g), ROW))
    rows[:, :3], rows[:, 3] = g, b
    x, lam, act, work = np.zeros(3), np.zeros(len(g)), np.zeros(4), np.zeros(16)
    status, _ = qp_project(rows, 0, len(g), *x0, x, lam, act, work)
    return status, x, lam


def _osqp(g: np.ndarray, b: np.ndarray, x0: np.ndarray):
    prob = osqp.OSQP()
    lower = np.full(len(b), -np.inf)
    prob.setup(sp.csc_matrix(np.eye(3)), -x0, sp.csc_matrix(g), lower, b, verbose=False,
               eps_abs=1e-12, eps_rel=1e-12, max_iter=400000, polishing=True)  # fmt: skip
    return prob.solve(raise_error=False)  # the infeasible instances are read from the status


def test_qp_matches_osqp_and_its_kkt_conditions_on_random_instances():
    """``min |x - x0|^2 s.t. G x <= b``, 1 to 15 rows, feasible by construction: the optimum
    within 1e-6 of OSQP's, and stationarity, feasibility, dual feasibility and complementary
    slackness to 1e-9."""
    rng = np.random.default_rng(18)
    for _ in range(200):
        m = int(rng.integers(1, 16))
        g = rng.normal(size=(m, 3))
        b = g @ rng.normal(size=3) + rng.exponential(size=m) * (rng.random(m) < 0.7)
        x0 = 3.0 * rng.normal(size=3)
        status, x, lam = _solve(g, b, x0)
        ref = _osqp(g, b, x0)
        assert status == 0 and ref.info.status_val == 1
        np.testing.assert_allclose(x, ref.x, rtol=0, atol=1e-6)
        slack = g @ x - b
        assert np.abs(x - x0 + g.T @ lam).max() < 1e-9  # stationarity
        assert slack.max() < 1e-9 and lam.min() >= 0.0
        assert np.abs(lam * slack).max() < 1e-9


def test_qp_reports_rows_without_a_common_point_as_osqp_does():
    rng = np.random.default_rng(5)
    for _ in range(20):
        g1 = rng.normal(size=3)
        g = np.vstack([g1, -g1, rng.normal(size=(3, 3))])
        b = np.concatenate([[-1.0, -1.0], rng.normal(size=3) + 5.0])  # g1 x <= -1, g1 x >= 1
        status, _, _ = _solve(g, b, rng.normal(size=3))
        assert status == 1
        assert _osqp(g, b, np.zeros(3)).info.status_val == 3  # primal infeasible


def _h(d, d_dot, brake=4.0, distance=0.3):
    return braking_barrier(d, d_dot, 0.0, brake, distance, 1e-6, 0.0)[0]


@pytest.mark.parametrize("case", ["pair", "sphere", "cylinder side", "cylinder top"])
def test_barrier_rate_is_the_finite_difference_of_the_barrier(case):
    """``h_dot = n . a + q`` (``q`` of :func:`braking_barrier` with ``gamma = 0``) along a path
    of constant acceleration, against a central difference of ``h``."""
    rng = np.random.default_rng(len(case))
    sphere = np.array([0.0, 0.0, 0.0, 0.0, 0.5, 0.0])
    cylinder = np.array([1.0, 0.0, 0.0, 0.0, 0.5, 1.0])
    p0 = {"pair": [1.2, -0.4, 0.3], "sphere": [1.0, 0.8, 0.2], "cylinder side": [1.3, 0.5, 0.2],
          "cylinder top": [0.1, 0.2, 2.0]}[case]  # fmt: skip
    for _ in range(5):
        p, v, a = np.array(p0), rng.normal(size=3), rng.normal(size=3)

        def geometry(t, p=p, v=v, a=a):
            pt, vt = p + v * t + 0.5 * a * t * t, v + a * t
            if case == "pair":
                return pair_geometry(*pt, *vt)
            return obstacle_geometry(sphere if case == "sphere" else cylinder, *pt, *vt)

        def h(t):
            d, _, _, _, d_dot, _ = geometry(t)
            return _h(d, d_dot)

        eps = 1e-5
        d, nx, ny, nz, d_dot, kappa = geometry(0.0)
        q = braking_barrier(d, d_dot, kappa, 4.0, 0.3, 1e-6, 0.0)[1]
        rate = nx * a[0] + ny * a[1] + nz * a[2] + q
        assert rate == pytest.approx((h(eps) - h(-eps)) / (2 * eps), rel=1e-6, abs=1e-6)


def test_clearance_is_the_distance_to_the_surface():
    cyl = Obstacle("cylinder", (1.0, 2.0, 1.0), 0.5, 2.0)
    pts = np.array([[1.0, 3.0, 1.0], [1.0, 2.0, 3.0], [1.0, 3.5, 3.0], [1.0, 2.2, 1.0]])
    np.testing.assert_allclose(clearance(pts, cyl), [0.5, 1.0, np.hypot(1.0, 1.0), 0.0])
    ball = Obstacle("sphere", (0.0, 0.0, 0.0), 1.0)
    np.testing.assert_allclose(clearance(np.array([[0.0, 3.0, 4.0]]), ball), [4.0])


def test_minimum_jerk_profile_values():
    s, ds, dds = min_jerk(np.array([0.0, 0.25, 0.5, 1.0, 2.0]))
    np.testing.assert_allclose(s, [0.0, 0.103515625, 0.5, 1.0, 1.0])
    np.testing.assert_allclose(ds, [0.0, 30 * 0.0625 * 0.5625, 1.875, 0.0, 0.0])
    np.testing.assert_allclose(dds, [0.0, 60 * 0.25 * 0.75 * 0.5, 0.0, 0.0, 0.0], atol=1e-12)


def _run(name: str, *overrides: str):
    return simulate(load_scenario(SCENARIOS / f"{name}.yaml", list(overrides)), progress=False)


def test_the_filter_keeps_the_paper_pair_that_touches_at_0_6_s_apart():
    """paper.yaml's leader and follower 1 touch at 0.6 s; with the filter they do not, no funnel
    is breached and the filter reports when and how much it acted."""
    plain = _run("paper", "duration=1.5")
    safe = _run("paper", "duration=1.5", "safety_filter.kind=cbf")
    assert [e.time_s for e in plain.events if e.kind == "contact"] == [pytest.approx(0.6, abs=0.02)]
    s = safe.summary
    assert s["collisions"] == 0 and s["funnel_breaches"] == 0
    assert s["min_distance_m"] > safe.spec.controller_context.safety.distance  # D_s, 0.278 m
    assert s["status"] == "completed"
    assert 0.0 < s["filter_acted_fraction"] < 0.5 and s["filter_correction_max_ms2"] > 1.0
    assert s["barrier_min"] > 0.0 and s["filter_fallbacks"] == 0
    assert plain.summary["filter_acted_fraction"] is None
    assert "filter_correction" not in plain.series


@pytest.mark.parametrize("kind", ["ppfc", "pid", "smc", "geometric"])
def test_both_backends_filter_every_controller_alike(kind):
    """0.8 s of paper_filtered.yaml (the filter acts from t = 0) for every controller: numba
    reproduces numpy, filter series included."""
    over = ["duration=0.8", f"controller.kind={kind}", "controller.on_breach=continue"]
    ref = _run("paper_filtered", *over, "controller.backend=numpy")
    fast = _run("paper_filtered", *over)
    assert_same_run(ref, fast, position_tol=1e-10, rel_tol=1e-8)
    assert ref.filter_correction.max() > 0.0


def test_both_backends_agree_past_an_obstacle_and_through_a_schedule():
    """The obstacle's rows (realistic rotors: the thrust-limit rows) and a schedule's motion."""
    over = ["duration=0.6", "obstacles=[{kind: sphere, center: [0.45, -0.05, 1.0], radius: 0.1}]",
            "formation_schedule=[{time: 0.1, duration: 0.4, offsets: [[0.2, 0, 0], "
            "[-0.8, 0.4, 0], [-0.8, -0.4, 0], [-1.6, 0, 0]]}]"]  # fmt: skip
    ref = _run("obstacle_pass", *over, "controller.backend=numpy")
    fast = _run("obstacle_pass", *over)
    assert_same_run(ref, fast, position_tol=1e-10, rel_tol=1e-8)
    assert (ref.filter_source == -2).any()  # the obstacle's row was active


def test_obstacles_are_in_the_scene_and_their_clearance_in_the_summary():
    """Unfiltered, obstacle_pass flies into the column: contacts are events, the clearance is
    below the limit and the run is unsafe; filtered it keeps the clearance."""
    plain = _run("obstacle_pass", "duration=7.5", "safety_filter.kind=none")
    s = plain.summary
    assert s["obstacle_contacts"] >= 1 and s["safe"] is False
    assert any(e.kind == "obstacle_contact" and e.drones == (1,) for e in plain.events)
    assert s["obstacle_clearance_min_m"] < 0.125
    model = plain.spec  # the geom is in the compiled scene
    assert model.obstacles[0].kind == "cylinder"
    safe = _run("obstacle_pass", "duration=7.5")
    keep = safe.spec.controller_context.safety.obstacle_distance  # its rule: 0.168 m
    assert (
        safe.summary["obstacle_clearance_min_m"] > keep and safe.summary["obstacle_contacts"] == 0
    )


def test_a_schedule_moves_the_slots_along_a_minimum_jerk_path_and_lands_a_drone():
    r = _run("reconfigure", "duration=12.2", "logging.rate=10")
    t, x_d = r.t, r.desired_position
    s = min_jerk((t - 3.0) / 4.0)[0]
    line, v = np.array([-0.8, 0.0]), np.array([-0.8 * np.cos(np.pi / 4), 0.8 * np.sin(np.pi / 4)])
    leader = x_d[:, 0, :2]
    np.testing.assert_allclose(x_d[:, 1, :2] - leader, line + s[:, None] * (v - line), atol=1e-12)
    assert x_d[-1, 4, 2] == 0.0 and abs(r.position[-1, 4, 2]) < 0.05  # drone 4 landed
    assert r.summary["funnel_breaches"] == 0


def test_the_defaults_follow_their_rules_and_explicit_keys_win():
    """The rules of docs/safety_filter.md: alpha = half the smallest authority from hover (paper:
    the u_z floor, 0.9 g; realistic: also 4 thrust_max / m - g), tau = 2 zeta / omega_n + tau_m,
    D_s = safety.distance + 2 A tau^2 (A = 2 alpha), obstacle_distance with A = alpha,
    gamma = 1 / (12 A^2 tau^3)."""
    from ppfc_mj.runspec import build

    g = 9.8
    for name, alpha, tau in (("paper_filtered", 0.45 * g, 0.04), ("obstacle_pass", 0.45 * g, 0.07)):
        p = build(load_scenario(SCENARIOS / f"{name}.yaml")).controller_context.safety
        a = 2 * alpha
        np.testing.assert_allclose(p.brake, alpha, rtol=1e-12)
        assert p.distance == pytest.approx(0.25 + 2 * a * tau**2, rel=1e-12)
        assert p.obstacle_distance == pytest.approx(0.125 + 2 * alpha * tau**2, rel=1e-12)
        assert p.gamma == pytest.approx(1 / (12 * a * a * tau**3), rel=1e-12)
    weak = ["platform.thrust_max=3.5"]  # 14 N of thrust for 9.8 N of weight: 4.2 m/s^2 up
    p = build(load_scenario(SCENARIOS / "obstacle_pass.yaml", weak)).controller_context.safety
    np.testing.assert_allclose(p.brake, 0.5 * (14.0 - g), rtol=1e-12)
    keys = ["safety_filter.distance=0.3", "safety_filter.obstacle_distance=0.5",
            "safety_filter.brake=4", "safety_filter.gamma=20"]  # fmt: skip
    p = build(load_scenario(SCENARIOS / "paper_filtered.yaml", keys)).controller_context.safety
    assert (p.distance, p.obstacle_distance, p.gamma) == (0.3, 0.5, 20.0)  # 0.3 + 0.057 < 0.424
    np.testing.assert_allclose(p.brake, 4.0)


@pytest.mark.parametrize(
    ("override", "key", "reason"),
    [
        ("obstacles=[{kind: cylinder, center: [5, 0, 1], radius: 0.3}]", "obstacles[0].height",
         "a cylinder needs its height"),
        ("obstacles=[{kind: sphere, center: [5, 0, 1], radius: 0.3, height: 1}]",
         "obstacles[0].height", "a sphere has no height"),
        ("obstacles=[{kind: sphere, center: [0, 0, 1], radius: 0.3}]", "obstacles[0]",
         "holds the initial position of drone0"),
        ("safety_filter.kind=qp", "safety_filter.kind", "none"),
        ("safety_filter.brake=20", "safety_filter.brake", "more than drone0 can brake upwards"),
        ("formation_schedule=[{time: 1, offsets: [[0, 0, 0]]}]", "formation_schedule[0].offsets",
         "has 1 offsets for 4 drones"),
        ("formation_schedule=[{time: 1, leave: land}]", "formation_schedule[0]",
         "leave needs the drones"),
        ("formation_schedule=[{time: 1, drones: [7], leave: hold}]",
         "formation_schedule[0].drones", "drone 7 does not exist"),
        ("formation_schedule=[{time: 1, formation: {kind: v}}, {time: 2, formation: {kind: grid}}]",
         "formation_schedule[1].time", "lasts until 3 s"),
    ],
)  # fmt: skip
def test_bad_safety_keys_name_file_key_and_reason(override, key, reason):
    with pytest.raises(ScenarioError) as info:
        from ppfc_mj.runspec import build

        build(load_scenario(SCENARIOS / "obstacle_pass.yaml", [override]))
    message = str(info.value)
    assert "obstacle_pass.yaml" in message and key in message and reason in message
    assert "\n" not in message


def test_engagement_gap_is_where_a_pair_at_rest_admits_the_full_authority():
    """At ``d = D_s + delta_e`` the row of drone i at rest (``d_dot = kappa = 0``) admits exactly
    the authority ``a`` towards the other drone (``share q = a``), less nearer, more farther."""
    from ppfc_mj.control.safety.rules import engagement_gap

    for a, share, brake, gamma in ((8.82, 0.5, 8.82, 16.7), (8.82, 0.5, 8.82, 3.12),
                                   (5.0, 0.3, 7.0, 9.0)):  # fmt: skip
        gap = engagement_gap(a, share, brake, gamma)
        for scale, sign in ((1.0, 0), (0.9, -1), (1.1, 1)):
            _, q = braking_barrier(0.3 + scale * gap, 0.0, 0.0, brake, 0.3, 1e-6, gamma)
            assert np.sign(round(share * q - a, 9)) == sign


def test_the_dense_grid_keeps_its_funnels_with_the_filter_as_without():
    """A 0.5 m grid of 64 paper drones, starts jittered by up to 0.1 m (closest pair 0.313 m):
    safe without the filter, and with it too, since D_s is lowered to the closest start less the
    engagement gap (the rule's 0.278 m pulled drone 9 out of its funnel at 2.47 s); an explicit
    distance that leaves no room is refused before the flight, naming the pair."""
    from ppfc_mj.control.safety.rules import engagement_gap
    from ppfc_mj.runspec.safety import closest_pair

    grid = ["formation.spacing=0.5", "formation.jitter=0.1", "duration=3"]
    plain = _run("grid_64", *grid)
    safe = _run("grid_64", *grid, "safety_filter.kind=cbf")
    p = safe.spec.controller_context.safety
    d0 = closest_pair(np.array([d.position for d in safe.spec.scenario.drones]))[0]
    gap = engagement_gap(2 * 4.41, 0.5, 8.82, p.gamma)
    assert p.distance == pytest.approx(d0 - gap, rel=1e-12) and 0.25 < p.distance < 0.278
    for r in (plain, safe):
        assert r.status == "completed" and r.summary["funnel_breaches"] == 0
        assert r.summary["safe"] and r.summary["collisions"] == 0
    with pytest.raises(ScenarioError) as info:
        load_scenario(SCENARIOS / "grid_64.yaml", [*grid, "safety_filter.kind=cbf",
                                                   "safety_filter.distance=0.278"])  # fmt: skip
    assert info.value.key_path == "safety_filter.distance"
    assert "drone1 and drone9 start 0.3126 m apart" in info.value.reason
