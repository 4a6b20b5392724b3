"""The formation generator: layouts, graphs, the ``formation`` scenario key, large formations."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from ppfc_mj import load_scenario, parse_scenario
from ppfc_mj.control.topology import Topology
from ppfc_mj.errors import ScenarioError
from ppfc_mj.reference import Reference, heading
from ppfc_mj.reference.paths import Helix
from ppfc_mj.reference.yaw import ConstantYaw, SineYaw
from ppfc_mj.runspec import build
from ppfc_mj.scenario import formations
from ppfc_mj.sim.loop import run

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
COUNTS = [1, 2, 3, 7, 16, 37, 64, 256]


def pair_distances(h: np.ndarray) -> np.ndarray:
    ii, jj = np.triu_indices(len(h), 1)
    return np.linalg.norm(h[ii] - h[jj], axis=1)


@pytest.mark.parametrize("count", COUNTS)
def test_grid_slots_are_a_square_lattice(count):
    h = formations.offsets("grid", count, 0.7)
    assert h.shape == (count, 3)
    np.testing.assert_array_equal(h[0], 0.0)
    np.testing.assert_array_equal(h[:, 2], 0.0)
    if count > 1:
        d = pair_distances(h)
        assert d.min() == pytest.approx(0.7)  # neighbours exactly one spacing apart
    cols = int(np.ceil(np.sqrt(count)))
    assert len(np.unique(h[:, 1])) == min(cols, count)


@pytest.mark.parametrize("count", COUNTS)
@pytest.mark.parametrize("angle", [30.0, 45.0, 70.0])
def test_v_slots_lie_on_two_wings_at_least_one_spacing_apart(count, angle):
    h = formations.offsets("v", count, 1.0, v_angle_deg=angle)
    np.testing.assert_array_equal(h[0], 0.0)
    if count > 1:
        assert pair_distances(h).min() == pytest.approx(1.0)
    a = np.radians(angle)
    for i in range(1, count):
        k = (i + 1) // 2
        side = 1 if i % 2 else -1
        np.testing.assert_allclose(h[i, :2], [-k * np.cos(a), side * k * np.sin(a)])


# name: (kind, keyword arguments of offsets/edges, counts)
LAYOUTS = {
    "grid": ("grid", {}, COUNTS),
    "v": ("v", {}, COUNTS),
    "ring": ("ring", {}, COUNTS),
    "ring-centre": ("ring", {"centre": True}, COUNTS),
    "triangle": ("polygon", {"sides": 3}, [3, 6, 9, 36, 255]),
    "square-centre": ("polygon", {"sides": 4, "centre": True}, [9, 17, 65]),
    "hexagon-centre": ("polygon", {"sides": 6, "centre": True}, [7, 13, 37]),
}
CASES = [(name, count) for name, (_, _, counts) in LAYOUTS.items() for count in counts]


@pytest.mark.parametrize("topology", formations.TOPOLOGIES)
@pytest.mark.parametrize("name, count", CASES)
def test_every_graph_reaches_every_drone_from_the_leader(name, count, topology):
    kind, kw = LAYOUTS[name][:2]
    centre = kw.get("centre", False)
    edges = formations.edges(kind, count, topology, centre=centre)
    topo = Topology.from_edges(count, {0: 1.0}, [(i, j, 1.0) for i, j in edges])  # raises if not
    assert topo.n_drones == count
    assert all(i != j for i, j in edges)
    h = formations.offsets(kind, count, 1.0, **kw)
    if kind in ("grid", "v"):
        for i, j in edges:  # graph edges join neighbouring slots (a V's first two: 2 sin a apart)
            assert np.linalg.norm(h[i] - h[j]) <= np.sqrt(2) + 1e-12
    else:  # ring neighbours (the closest ring drones), or the centre and a ring drone
        ring = h[1:] if centre else h
        closest = pair_distances(ring).min() if len(ring) > 1 else 0.0
        for i, j in edges:
            d = np.linalg.norm(h[i] - h[j])
            if centre and 0 in (i, j):
                assert d == pytest.approx(np.linalg.norm(h[max(i, j)]))
            else:
                assert d == pytest.approx(closest)
    if topology == "chain":
        assert len(edges) == count - 1  # a tree: one sender per follower
        assert all(j < i for i, j in edges)  # H is lower triangular: a cheap LU
    else:
        assert set(edges) == {(j, i) for i, j in edges}  # both ways


def test_grid_nearest_is_the_four_neighbourhood():
    edges = set(formations.edges("grid", 9, "nearest"))  # 3 x 3
    degree = np.bincount([i for i, _ in edges], minlength=9)
    assert degree.tolist() == [2, 3, 2, 3, 4, 3, 2, 3, 2]


def test_formation_key_expands_into_drones_and_topology():
    s = parse_scenario(
        {
            "name": "g",
            "formation": {"kind": "grid", "count": 12, "spacing": 0.8, "topology": "chain"},
            "reference": {"path": {"kind": "hover", "position": [1, 2, 3]}},
        }
    )
    assert s.n_drones == 12 and s.formation.count == 12
    np.testing.assert_allclose(s.drones[0].position, [1, 2, 3])  # the reference at t = 0
    for d in s.drones:  # every drone on its slot
        np.testing.assert_allclose(d.position, np.add([1, 2, 3], d.offset))
    assert s.topology.pinning == (1.0,) + (0.0,) * 11
    assert len(s.topology.edges) == 11


def test_formation_starts_on_the_helix_and_jitter_is_seeded():
    data = {"name": "v", "seed": 3, "formation": {"kind": "v", "count": 5, "jitter": 0.05}}
    a, b = parse_scenario(data), parse_scenario(data)
    assert a.drones == b.drones
    x0 = np.array([d.position for d in a.drones])
    slots = np.array([d.offset for d in a.drones]) + [0.0, 2.0, 0.0]  # helix at t = 0
    assert 0 < np.abs(x0 - slots).max() <= 0.05
    other = parse_scenario({**data, "seed": 4})
    assert other.drones != a.drones


def test_formation_scales_with_an_override(tmp_path):
    path = tmp_path / "f.yaml"
    path.write_text("name: f\nformation: {kind: grid, count: 4}\n")
    assert load_scenario(path, ["formation.count=100"]).n_drones == 100


@pytest.mark.parametrize(
    "data, key, reason",
    [
        ({"formation": {"kind": "star", "count": 4}}, "formation.kind",
         "unknown kind 'star' (kinds: grid, v, ring, polygon)"),
        ({"formation": {"kind": "grid", "count": 0}}, "formation.count",
         "greater than or equal to 1"),
        ({"formation": {"kind": "grid"}}, "formation.count", "required"),
        ({"formation": {"kind": "grid", "count": 4, "spacing": -1}}, "formation.spacing",
         "greater than 0"),
        ({"formation": {"kind": "v", "count": 4, "v_angle_deg": 90}}, "formation.v_angle_deg", ""),
        ({"formation": {"kind": "grid", "count": 4, "topolgy": "chain"}}, "formation.topolgy",
         "did you mean 'topology'"),
        ({"formation": {"kind": "grid", "count": 4}, "drones": [{"position": [0, 0, 0]}]},
         "drones", "give one or the other"),
        ({"formation": {"kind": "grid", "count": 4}, "topology": {"pinning": [1]}},
         "topology", "give one or the other"),
    ],
)  # fmt: skip
def test_bad_formations_are_rejected_naming_the_key(data, key, reason):
    with pytest.raises(ScenarioError) as err:
        parse_scenario({"name": "bad", **data}, file="f.yaml")
    assert f"f.yaml: {key}: " in str(err.value)
    assert reason in str(err.value)


@pytest.mark.parametrize("name", ["grid_64", "v_64", "grid_256"])
def test_shipped_large_formations(name):
    """Generated, on the fast rotor route, collision-free by construction at t = 0 (the safety
    gate runs them in full)."""
    s = load_scenario(SCENARIOS / f"{name}.yaml")
    assert s.formation is not None and s.n_drones == s.formation.count
    assert s.physics.rotor_route == "wrench"
    x0 = np.array([d.position for d in s.drones])
    assert pair_distances(x0).min() >= 4 * s.safety.distance - 1e-9


def test_a_large_generated_formation_flies_safely_on_both_routes():
    """Short run of a 16-drone V: the routes agree, the distances stay at the spacing."""
    runs = {}
    from ppfc_mj import simulate

    for route in ("actuators", "wrench"):
        s = parse_scenario(
            {
                "name": "v16",
                "duration": 1.0,
                "physics": {"rotor_route": route},
                "formation": {"kind": "v", "count": 16, "spacing": 0.8, "topology": "nearest"},
            }
        )
        runs[route] = simulate(s, progress=False)
    a, w = runs["actuators"], runs["wrench"]
    assert a.status == w.status == "completed" and not a.events and not w.events
    assert np.abs(a.position - w.position).max() <= 1e-6
    assert a.min_distance.min() > 0.75


# ---------------------------------------------------------------- rings and polygons


@pytest.mark.parametrize("centre", [False, True])
@pytest.mark.parametrize("count", [1, 2, 3, 4, 7, 8, 12, 64, 255])
def test_ring_slots_are_equally_spaced_on_a_circle(count, centre):
    s = 0.8
    h = formations.offsets("ring", count, s, centre=centre)
    assert h.shape == (count, 3)
    np.testing.assert_array_equal(h[0], 0.0)
    np.testing.assert_array_equal(h[:, 2], 0.0)
    ring = h[1:] if centre else h
    m = len(ring)
    if m < 2:
        return
    mid = ring[:, :2].mean(axis=0)  # the centre of equally spaced points on a circle
    if centre:
        np.testing.assert_allclose(mid, 0.0, atol=1e-12)
    else:  # the circle behind the leader, on the forward axis
        assert mid[0] < 0 and mid[1] == pytest.approx(0.0, abs=1e-12)
    radius = np.linalg.norm(ring[:, :2] - mid, axis=1)
    np.testing.assert_allclose(radius, radius[0], atol=1e-12)  # on one circle
    angles = np.sort(np.arctan2(ring[:, 1] - mid[1], ring[:, 0] - mid[0]) % (2 * np.pi))
    gaps = np.diff(np.r_[angles, angles[0] + 2 * np.pi])
    np.testing.assert_allclose(gaps, 2 * np.pi / m, atol=1e-12)  # equally spaced
    chord = 2 * radius[0] * np.sin(np.pi / m)
    if centre and m <= 6:  # the ring one spacing from the centre, its neighbours farther
        assert radius[0] == pytest.approx(s) and chord >= s - 1e-12
    else:
        assert chord == pytest.approx(s)  # neighbours on the ring one spacing apart
    assert pair_distances(h).min() == pytest.approx(s)  # and nothing closer


def test_ring_drones_alternate_around_the_first():
    h = formations.offsets("ring", 7, 1.0, centre=True)  # the hexagon of ring_7.yaml
    np.testing.assert_allclose(h[1, :2], [1.0, 0.0], atol=1e-15)  # ahead of the leader
    angle = np.degrees(np.arctan2(h[1:, 1], h[1:, 0]))
    np.testing.assert_allclose(angle, [0, 60, -60, 120, -120, 180], atol=1e-12)
    chain = formations.edges("ring", 7, "chain", centre=True)
    assert chain == [(1, 0), (2, 1), (3, 1), (4, 2), (5, 3), (6, 4)]  # two arms from drone 1


@pytest.mark.parametrize(
    "sides, per_side, centre",
    [(3, 1, False), (3, 3, True), (4, 2, False), (4, 2, True), (5, 4, False), (6, 1, True)],
)
def test_polygon_slots_walk_its_sides_one_spacing_apart(sides, per_side, centre):
    s = 0.7
    count = sides * per_side + centre
    h = formations.offsets("polygon", count, s, centre=centre, sides=sides)
    np.testing.assert_array_equal(h[0], 0.0)
    ring = h[1:, :2] if centre else h[:, :2]
    side = per_side * s
    circumradius = side / (2 * np.sin(np.pi / sides))
    mid = np.zeros(2) if centre else np.array([-circumradius, 0.0])
    a = 2 * np.pi * np.arange(sides + 1) / sides
    corners = mid + circumradius * np.stack([np.cos(a), np.sin(a)], axis=1)
    for p in ring:  # every slot lies on a side
        on = [np.linalg.norm(p - u) + np.linalg.norm(p - v) - side
              for u, v in zip(corners[:-1], corners[1:], strict=True)]  # fmt: skip
        assert min(np.abs(on)) < 1e-12
    for c in corners[:-1]:  # every vertex holds a drone
        assert np.linalg.norm(ring - c, axis=1).min() < 1e-12
    assert pair_distances(h).min() == pytest.approx(s)
    # Walking the perimeter by angle, consecutive slots are one spacing apart.
    order = np.argsort(np.arctan2(*(ring - mid).T[::-1]) % (2 * np.pi))
    steps = np.linalg.norm(np.diff(ring[np.r_[order, order[0]]], axis=0), axis=1)
    np.testing.assert_allclose(steps, s, atol=1e-12)


@pytest.mark.parametrize(
    "formation, key, reason",
    [
        ({"kind": "polygon", "count": 6}, "formation.sides", "needs sides"),
        ({"kind": "polygon", "count": 6, "sides": 2}, "formation.sides", "3 or more"),
        ({"kind": "polygon", "count": 7, "sides": 3}, "formation.sides", "count 3, 6, 9"),
        ({"kind": "polygon", "count": 7, "sides": 4, "centre": True}, "formation.sides",
         "count 5, 9, 13"),
        ({"kind": "polygon", "count": 5, "sides": 4, "centre": True}, "formation.sides",
         "the centre drone would be 0.707 m"),
        ({"kind": "ring", "count": 6, "sides": 3}, "formation.sides", "only a polygon"),
        ({"kind": "grid", "count": 6, "centre": True}, "formation.centre", "ring or a polygon"),
    ],
)  # fmt: skip
def test_bad_rings_and_polygons_are_rejected_naming_the_key(formation, key, reason):
    data = {"name": "bad", "formation": formation, "reference": {"path": {"kind": "hover"}}}
    with pytest.raises(ScenarioError) as err:
        parse_scenario(data, file="f.yaml")
    assert f"f.yaml: {key}: " in str(err.value) and "\n" not in str(err.value)
    assert reason in str(err.value)


# ---------------------------------------------------------------- a formation that turns


@dataclasses.dataclass(frozen=True)
class Ellipse:
    """A level ellipse, ``(a sin wt, y0 + b cos wt, z)``: its heading rate varies (a circle's
    does not), so ``theta_ddot`` is not zero. At ``t = 0`` it is where ``ring_7.yaml``'s circle
    is, moving the same way."""

    a: float = 3.0
    b: float = 1.5
    w: float = 0.5
    y0: float = 1.5
    z: float = 1.5

    def __call__(self, t):
        a, b, w, s, c = self.a, self.b, self.w, np.sin(self.w * t), np.cos(self.w * t)
        zero, level = np.zeros_like(t), np.full_like(t, self.z)
        pos = np.stack([a * s, self.y0 + b * c, level], axis=1)
        vel = np.stack([a * w * c, -b * w * s, zero], axis=1)
        acc = np.stack([-a * w * w * s, -b * w * w * c, zero], axis=1)
        return pos, vel, acc


H_SLOTS = formations.offsets("ring", 7, 1.0, centre=True) + [0.0, 0.0, 0.3]  # z is not turned


def test_the_heading_law_is_the_derivative_of_the_turning_slot():
    """``v_id`` and ``a_id`` against central differences of the slots (and of ``v_id``) with
    steps ``e`` and ``2 e``: the law's error must be below the differences' own truncation
    estimate ``|D(2e) - D(e)|`` (about 3 times the ``O(e^2)`` error of ``D(e)``), plus rounding."""
    ref, h, e = Reference(Ellipse(), ConstantYaw(0.0), turns=True), H_SLOTS, 1e-3
    t = np.linspace(0.0, 13.0, 40)
    rows = ref.table(t)
    # The heading columns against the ellipse's own: theta_dot = -a b w^3 / q, q = |v|^2.
    el = Ellipse()
    a, b, w, wt = el.a, el.b, el.w, el.w * t
    q = (a * w * np.cos(wt)) ** 2 + (b * w * np.sin(wt)) ** 2
    q_dot = 2 * w**3 * (b * b - a * a) * np.sin(wt) * np.cos(wt)
    np.testing.assert_allclose(rows[:, heading.HEADING], np.cos(np.arctan2(-b * np.sin(wt),
                               a * np.cos(wt))), atol=1e-15)  # fmt: skip
    np.testing.assert_allclose(rows[:, heading.HEADING + 2], -a * b * w**3 / q, atol=1e-15)
    theta_ddot = a * b * w**3 * q_dot / q**2
    assert np.abs(theta_ddot).max() > 0.5  # it really acts
    # A central difference over +-DELTA: error DELTA^2 theta / 6, |theta| about 3 here.
    assert np.abs(rows[:, heading.HEADING + 3] - theta_ddot).max() < 10 * heading.DELTA**2

    def diff(f, step):
        return (f(t + step) - f(t - step)) / (2 * step)

    def at(t_, k):
        return np.stack([heading.slots(row, h)[k] for row in ref.table(t_)])

    law = np.stack([np.stack(heading.slots(row, h)) for row in rows])  # (T, 3, n, 3)
    for k, f in ((1, lambda t_: at(t_, 0)), (2, lambda t_: at(t_, 1))):
        d1, d2 = diff(f, e), diff(f, 2 * e)
        error = np.abs(d1 - law[:, k]).max()
        assert error <= np.abs(d2 - d1).max() + 1e-9, (k, error)
        assert error < 1e-5
    # The slot turns with the direction of travel: drone 1 (h = (1, 0, 0.3)) is ahead.
    _, vel, _ = Ellipse()(t)
    ahead = law[:, 0, 1, :2] - rows[:, 0:2]
    np.testing.assert_allclose(ahead, vel[:, :2] / np.linalg.norm(vel[:, :2], axis=1)[:, None],
                               atol=1e-12)  # fmt: skip


def test_a_fixed_heading_gives_the_plain_offsets_to_the_bit():
    ref = Reference(Helix(), SineYaw())  # turns=False: formation.heading: fixed
    rows = ref.table(np.linspace(0.0, 5.0, 11))
    np.testing.assert_array_equal(rows[:, heading.HEADING :], [[1.0, 0.0, 0.0, 0.0]] * 11)
    for row in rows:
        x, v, a = heading.slots(row, H_SLOTS)
        np.testing.assert_array_equal(x, row[0:3] + H_SLOTS)  # what the backends added before
        np.testing.assert_array_equal(v, np.broadcast_to(row[3:6], v.shape))
        np.testing.assert_array_equal(a, np.broadcast_to(row[6:9], a.shape))


@pytest.mark.parametrize(
    ("heading", "path", "reason"),
    [
        ("ahead", {"kind": "line"}, "'path'"),
        ("path", {"kind": "hover"}, "horizontal speed is 0 m/s at t = 0 s, below 0.1 m/s"),
    ],
)
def test_a_bad_formation_heading_is_refused_naming_the_key(heading, path, reason):
    data = {
        "name": "bad",
        "formation": {"kind": "ring", "count": 6},
        "reference": {"path": path, "formation_heading": heading},
    }
    with pytest.raises(ScenarioError) as err:
        parse_scenario(data, file="f.yaml")
    assert str(err.value).startswith("f.yaml: reference.formation_heading: ")
    assert reason in str(err.value)


def test_a_turning_formation_starts_on_its_turned_slots():
    data = {
        "name": "turned",
        "reference": {
            "path": {"kind": "line", "start": [1, 2, 3], "velocity": [0.3, 0.4, 0.0]},
            "formation_heading": "path",
        },
        "formation": {"kind": "polygon", "sides": 4, "count": 8},
        "funnel": {"rho0": 0.01, "rho_inf": 0.005},  # E(0) must be 0, not the unturned error
    }
    s = parse_scenario(data)
    c, si = 0.6, 0.8  # the direction of travel
    rot = np.array([[c, -si, 0.0], [si, c, 0.0], [0.0, 0.0, 1.0]])
    x0, h = np.array([d.position for d in s.drones]), np.array([d.offset for d in s.drones])
    np.testing.assert_allclose(x0, [1, 2, 3] + h @ rot.T, atol=1e-12)
    np.testing.assert_allclose(h, formations.offsets("polygon", 8, 1.0, sides=4))
    spec = build(s)  # |E(0)| < rho0 = 0.01 m
    assert spec.reference.turns
    with pytest.raises(ScenarioError, match="funnel.rho0"):  # the same drones, not turned
        parse_scenario(_unturned(data))


def _unturned(data):
    """``data``'s drones (on the turned slots) with a formation that does not turn."""
    s = parse_scenario(data)
    reference = {k: v for k, v in data["reference"].items() if k != "formation_heading"}
    return {
        **{k: v for k, v in data.items() if k not in ("formation", "reference")},
        "reference": reference,
        "drones": [{"position": list(d.position), "offset": list(d.offset)} for d in s.drones],
        "topology": s.topology.model_dump(),
    }


def test_heading_path_is_refused_where_the_reference_slows_down():
    data = {
        "name": "stops",
        "duration": 5.0,
        "reference": {"path": {"kind": "waypoints", "points": [[0, 0, 1], [4, 0, 1]],
                               "times": [-1.0, 2.0]},  # moving at t = 0, at rest from 2 s
                      "formation_heading": "path"},
        "formation": {"kind": "ring", "count": 5},
    }  # fmt: skip
    with pytest.raises(ScenarioError) as err:
        parse_scenario(data, file="f.yaml")
    text = str(err.value)
    assert text.startswith(
        "f.yaml: reference.formation_heading: 'path' needs the reference to move"
    )
    t = float(text.split("at t = ")[1].split(" s")[0])  # the first step below 0.1 m/s
    assert 1.8 < t < 2.0  # the quintic segment slows to rest at 2 s: 40 (1 - s)^2 m/s there
    again = parse_scenario({**data, "duration": t - 0.001})
    assert again.reference.formation_heading == "path"


def test_a_turning_ring_keeps_its_slots(scenario_run):
    """``ring_7.yaml`` in full: the hexagon turns with its circle (0.5 rad/s, 1 m from the
    centre). A controller fed the leader's velocity and acceleration would see its slot run away
    at ``theta_dot |h|`` and lag it by about ``theta_dot |h| / k_p1`` (0.25 m with the paper's
    ``k_p1 = 2`` 1/s); with the slot's own, every drone's steady error (``t >= 5 s``, five funnel
    time constants) is at least ten times smaller than that lag."""
    r = scenario_run(SCENARIOS / "ring_7.yaml")
    s = r.scenario
    assert s.reference.formation_heading == "path" and r.status == "completed" and not r.events
    path = s.reference.path
    rate, radius = path.angular_rate, np.linalg.norm(r.spec.offsets, axis=1).max()
    lag = abs(rate) * radius / min(s.controller.kp1[:2])
    error = np.linalg.norm(r.position - r.desired_position, axis=2)[r.t >= 5.0]
    assert error.max() < lag / 10, (error.max(), lag)
    # The slots turned: drone 1 is always ahead of the leader along the path.
    head = r.desired_position[:, 1] - r.desired_position[:, 0]
    t = r.t
    vel = np.stack([np.cos(rate * t + path.phase), -np.sin(rate * t + path.phase)], axis=1)
    np.testing.assert_allclose(head[:, :2], vel * np.sign(rate), atol=1e-12)


def test_both_backends_turn_a_formation_alike():
    """On an ellipse (``theta_ddot`` not zero): the compiled kernel and the numpy step call the
    same slot law."""
    runs = {}
    for backend in ("numpy", "numba"):
        s = load_scenario(SCENARIOS / "ring_7.yaml", ["duration=1.5",
                                                     f"controller.backend={backend}"])  # fmt: skip
        spec = build(s)
        ref = Reference(Ellipse(), spec.reference.yaw, turns=True)
        runs[backend] = run(dataclasses.replace(spec, reference=ref))
    a, b = runs["numpy"], runs["numba"]
    assert a.status == b.status == "completed" and a.steps == b.steps
    assert np.abs(a.position - b.position).max() < 1e-9
    np.testing.assert_allclose(a.desired_position, b.desired_position, atol=1e-12)
    row = Reference(Ellipse(), ConstantYaw(0.0), turns=True).row(a.t[-1])
    np.testing.assert_allclose(a.desired_position[-1], heading.slots(row, spec.offsets)[0])
