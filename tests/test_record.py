"""The Rerun recording, read back with ``rerun.chunk.RrdReader`` and pyarrow."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
import rerun.blueprint as rrb
import yaml
from rerun.chunk import RrdReader

import ppfc_mj
from ppfc_mj.outputs import write_json_atomic
from ppfc_mj.record.blueprint import CLOSEST_WINDOW_S
from ppfc_mj.record.layout import (
    DETAIL_DRONES,
    FULL_PAIRS_MAX_DRONES,
    FUNNEL_GROUP,
    NEAR_FACTOR,
    NEAREST_PATH,
    PLOTTED_DRONES_LARGE,
    SHOWN_PAIRS,
    TIMELINE,
    drone_path,
    pair_path,
)
from ppfc_mj.record.scene3d import _margin_level
from ppfc_mj.record.writer import recording_id, write_recording
from ppfc_mj.sim.neighbours import WATCHED_PER_DRONE

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
PAPER = SCENARIOS / "paper.yaml"
DURATION_S = 2.0  # covers the paper run's closest approach (t ~ 0.6 s)


@pytest.fixture(scope="module")
def scenario():
    return ppfc_mj.load_scenario(PAPER).with_overrides(duration=DURATION_S)


@pytest.fixture(scope="module")
def run(scenario, tmp_path_factory):
    result = ppfc_mj.simulate(scenario, progress=False)
    out = tmp_path_factory.mktemp("paper")
    write_json_atomic(out / "summary.json", result.summary)
    path = write_recording(result, out / "recording.rrd")
    return result, out, path


@pytest.fixture(scope="module")
def store(run):
    return RrdReader(run[2]).store()


def _column(store, entity: str, component: str) -> tuple[np.ndarray, list]:
    """(sim_time in s, values) of one component of one entity, sorted by time."""
    times, values = [], []
    for chunk in store.stream().filter(content=entity, components=component).to_chunks():
        batch = chunk.to_record_batch()
        if TIMELINE in batch.schema.names:
            ns = batch.column(TIMELINE).cast(pa.int64()).to_numpy()
            times.append(ns * 1e-9)
        values.extend(batch.column(component).to_pylist())
    t = np.concatenate(times) if times else np.zeros(0)
    order = np.argsort(t, kind="stable") if t.size == len(values) else np.arange(len(values))
    return t[order] if t.size else t, [values[k] for k in order]


def _text(store, entity: str) -> str:
    _, values = _column(store, entity, "TextDocument:text")
    assert len(values) == 1
    return values[0][0]


def test_entities_exist_for_every_drone_and_pair(run, store):
    result = run[0]
    paths = set(store.schema().entity_paths())
    expected = {
        "/world/reference",
        "/world/slots",
        "/distance/safety",
        "/distance/minimum",
        "/run/status",
        "/run/summary",
        "/run/scenario",
    }
    for i in range(result.n_drones):
        expected |= {
            drone_path(i),
            f"{drone_path(i)}/body",
            f"{drone_path(i)}/safety",
            f"/world/trails/drone{i}",
            *(f"/funnel/drone{i}/{a}" for a in "xyz"),
            f"/transformed_error/drone{i}",
            f"/observer/drone{i}/position",
            f"/observer/drone{i}/attitude",
            f"/network/drone{i}/position",
            f"/network/drone{i}/attitude",
            f"/attitude/drone{i}",
            f"/rotors/drone{i}",
            f"/u1/drone{i}",
        }
    expected |= {pair_path(int(i), int(j)) for i, j in result.pairs}
    assert len(result.pairs) == result.n_drones * (result.n_drones - 1) // 2
    assert expected <= paths, sorted(expected - paths)


def test_timeline_is_a_duration_at_the_logging_rate(run, store):
    result = run[0]
    chunk = store.stream().filter(content=drone_path(0)).to_chunks()[0]
    batch = chunk.to_record_batch()
    assert pa.types.is_duration(batch.schema.field(TIMELINE).type)
    t, _ = _column(store, drone_path(0), "Transform3D:translation")
    assert len(t) == len(result.t) == round(DURATION_S * result.scenario.logging.rate) + 1
    np.testing.assert_allclose(t, result.t, atol=1e-9)


def test_logged_rotations_are_the_drones_attitudes(run, store):
    """The recorded quaternions are Rerun's xyzw of the run's wxyz ones: rotating the body x axis
    with them gives the same world direction as the rotation matrix of the logged attitude."""
    from ppfc_mj.rotation import quat_wxyz_to_matrix

    result = run[0]
    for i in range(result.n_drones):
        _, values = _column(store, drone_path(i), "Transform3D:quaternion")
        q = np.array([v[0] for v in values], dtype=float)  # (T, 4) x, y, z, w as logged
        assert q.shape == (len(result.t), 4)
        x, y, z, w = q.T
        # Body x axis in the world frame, from the logged xyzw quaternion (independent formula).
        nose = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)], 1)
        expected = quat_wxyz_to_matrix(result.quat_wxyz[:, i])[:, :, 0]
        np.testing.assert_allclose(nose, expected, atol=1e-5)  # logged as float32
        assert np.abs(result.euler[:, i]).max() > 0.05  # the attitudes really change


def test_min_distance_from_logged_poses_matches_summary(run, store):
    result, out, _ = run
    summary_min = json.loads((out / "summary.json").read_text())["min_distance_m"]
    pos = []
    for i in range(result.n_drones):
        _, values = _column(store, drone_path(i), "Transform3D:translation")
        pos.append(np.array([v[0] for v in values], dtype=np.float64))
    pos = np.stack(pos, axis=1)  # (T, n, 3), from float32
    ii, jj = np.asarray(result.pairs).T
    logged_min = np.linalg.norm(pos[:, ii] - pos[:, jj], axis=2).min()
    # Translations come back as float32: allow their rounding (two points, three axes), no more.
    f32 = 2 * np.sqrt(3) * float(np.spacing(np.float32(np.abs(pos).max())))
    assert logged_min >= summary_min - f32
    assert logged_min - summary_min <= 0.01
    # The distance series themselves are float64 and a subset of the physics steps.
    scalars = [
        np.array(_column(store, pair_path(int(i), int(j)), "Scalars:scalars")[1]).ravel()
        for i, j in result.pairs
    ]
    assert np.min(np.concatenate(scalars)) >= summary_min


def test_minimum_is_marked_and_status_says_why(run, store):
    result, out, _ = run
    summary = json.loads((out / "summary.json").read_text())
    t, values = _column(store, "/distance/minimum", "Scalars:scalars")
    assert values == [[summary["min_distance_m"]]]
    assert t[0] == pytest.approx(summary["min_distance_time_s"], abs=1e-9)
    status = _text(store, "/run/status")
    assert f"{summary['min_distance_m']:.3f} m" in status
    assert ("UNSAFE" in status) == (summary["safe"] is False)
    assert not status.startswith("# PARTIAL")
    assert result.scenario.source_text.strip().splitlines()[0] in _text(store, "/run/scenario")


def test_blueprint_is_stored(run):
    assert RrdReader(run[2]).blueprints()


def test_rerun_verifies_the_file(run):
    proc = subprocess.run(
        [sys.executable, "-m", "rerun_cli", "rrd", "verify", str(run[2])],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_partial_run_is_marked(scenario, tmp_path):
    def interrupt(done: int, total: int) -> None:
        if done >= total // 3:
            raise KeyboardInterrupt

    short = scenario.with_overrides(duration=0.5)
    result = ppfc_mj.simulate(short, progress=False, on_block=interrupt)
    assert result.partial and result.status == "interrupted"
    path = write_recording(result, tmp_path / "recording.rrd")
    store = RrdReader(path).store()
    status = _text(store, "/run/status")
    assert status.startswith(f"# PARTIAL: {result.reason}")
    assert "interrupted" in status
    t, _ = _column(store, drone_path(0), "Transform3D:translation")
    assert 0 < len(t) == len(result.t) < round(0.5 * short.logging.rate) + 1


def test_failed_write_leaves_no_file_under_the_final_name(run, tmp_path):
    result = run[0]
    bad = dataclasses.replace(
        result, series={**result.series, "quat_wxyz": result.quat_wxyz[..., :3]}
    )
    path = tmp_path / "recording.rrd"
    with pytest.raises(IndexError):
        write_recording(bad, path)
    assert list(tmp_path.iterdir()) == []
    path.write_bytes(b"earlier run")  # an earlier file under the final name survives a failure
    with pytest.raises(IndexError):
        write_recording(bad, path)
    assert path.read_bytes() == b"earlier run"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["recording.rrd"]


def test_margin_levels():
    d = 0.25
    near = np.array([[1.0, NEAR_FACTOR * d, NEAR_FACTOR * d - 1e-9, d, d - 1e-9]])
    assert _margin_level(near, d).tolist() == [[0, 0, 1, 1, 2]]


def test_margin_is_logged_per_drone_and_sample(run, store):
    result = run[0]
    for i in range(result.n_drones):
        t, colors = _column(store, f"{drone_path(i)}/safety", "Ellipsoids3D:colors")
        assert len(t) == len(result.t) and all(len(c) == 1 for c in colors)


def test_recording_id_is_deterministic(run, scenario):
    result = run[0]
    assert recording_id(result) == recording_id(result)
    spec = dataclasses.replace(
        result.spec, scenario=scenario.with_overrides(seed=scenario.seed + 1)
    )
    other = dataclasses.replace(result, spec=spec)
    assert recording_id(other) != recording_id(result)


@pytest.fixture(scope="module")
def large(tmp_path_factory):
    """A short run of a generated 64-drone formation (more than FULL_PAIRS_MAX_DRONES)."""
    scenario = ppfc_mj.load_scenario(SCENARIOS / "grid_64.yaml").with_overrides(duration=0.5)
    result = ppfc_mj.simulate(scenario, progress=False)
    path = write_recording(result, tmp_path_factory.mktemp("grid_64") / "recording.rrd")
    return result, RrdReader(path).store(), _blueprint(path)


def test_large_formation_logs_the_documented_pairs(large):
    result, store, _ = large
    n, k = result.n_drones, WATCHED_PER_DRONE
    assert n > FULL_PAIRS_MAX_DRONES
    # The rule, independently: each drone's K nearest drones at t = 0 (ties by index), and
    # each drone's closest approach over the run.
    x0 = result.position[0]
    d0 = np.linalg.norm(x0[:, None] - x0[None], axis=-1) + np.diag(np.full(n, np.inf))
    expected = set()
    for i in range(n):
        for j in np.argsort(d0[i], kind="stable")[:k]:
            expected.add((min(i, int(j)), max(i, int(j))))
        j = int(result.drone_min_partner[i])
        expected.add((min(i, j), max(i, j)))
    paths = set(store.schema().entity_paths())
    logged = {p for p in paths if p.startswith("/distance/drone")}
    assert logged == {pair_path(i, j) for i, j in expected}
    assert len(logged) <= (k + 1) * n < n * (n - 1) // 2
    assert pair_path(*result.summary["min_distance_pair"]) in logged
    # Every drone keeps its own entities, and its nearest-neighbour distance per sample: the
    # simulator's cell-list search against every pair of the logged positions.
    for i in (0, n - 1):
        assert {drone_path(i), f"/funnel/drone{i}/z", f"/rotors/drone{i}", f"/u1/drone{i}"} <= paths
    t, values = _column(store, "/distance/nearest", "Scalars:scalars")
    np.testing.assert_allclose(t, result.t, atol=1e-9)
    pos = result.position
    every = np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1) + np.diag(np.full(n, np.inf))
    np.testing.assert_allclose(np.array(values), every.min(axis=2), rtol=0, atol=1e-12)
    # ... and the status says what is there.
    status = _text(store, "/run/status")
    assert f"{len(logged)} of {n * (n - 1) // 2} drone pairs" in status
    assert f"each drone's {k} nearest drones at t = 0" in status
    assert "/distance/nearest" in status


# --- the default layout, read back from the blueprint stored in the file ------------------------


def _blueprint(path: Path) -> dict[str, dict[str, list]]:
    """The blueprint in ``path``: entity -> component -> its (last) value."""
    reader = RrdReader(path)
    store = reader.store(store=reader.blueprints()[0])
    out: dict[str, dict[str, list]] = {}
    for chunk in store.stream().to_chunks():
        batch = chunk.to_record_batch()
        for field in batch.schema:
            if (field.metadata or {}).get(b"rerun:kind") == b"data":
                values = batch.column(field.name).to_pylist()
                out.setdefault(chunk.entity_path, {})[field.name] = values[-1]
    return out


def _views(bp: dict[str, dict[str, list]]) -> dict[str, dict[str, str]]:
    """``view/<id>`` -> its name, origin and class."""
    keys = {"name": "display_name", "origin": "space_origin", "class": "class_identifier"}
    return {
        entity.lstrip("/"): {k: (c.get(f"ViewBlueprint:{v}") or [""])[0] for k, v in keys.items()}
        for entity, c in bp.items()
        if "ViewBlueprint:space_origin" in c
    }


def _children(bp: dict[str, dict[str, list]], container: str) -> list[str]:
    return bp["/" + container]["ContainerBlueprint:contents"]


def _view_with_origin(bp: dict[str, dict[str, list]], origin: str) -> str:
    (view,) = [v for v, d in _views(bp).items() if d["origin"] == origin]
    return view


def _v_formation_7() -> ppfc_mj.Scenario:
    """v_formation_8 without its last drone: seven drones closing in near t = 0.3 s."""
    data = yaml.safe_load((SCENARIOS / "v_formation_8.yaml").read_text())
    data["name"], data["duration"] = "v_formation_7", 2.0
    data["drones"] = data["drones"][:7]
    topology = data["topology"]
    topology["pinning"] = topology["pinning"][:7]
    topology["edges"] = [e for e in topology["edges"] if max(e["receiver"], e["sender"]) < 7]
    return ppfc_mj.parse_scenario(data)


@pytest.fixture(scope="module")
def seven(tmp_path_factory):
    result = ppfc_mj.simulate(_v_formation_7(), progress=False)
    path = write_recording(result, tmp_path_factory.mktemp("seven") / "recording.rrd")
    return result, RrdReader(path).store(), _blueprint(path)


def test_distance_view_shows_the_closest_pairs_the_safety_line_and_the_minimum(seven):
    result, store, bp = seven
    n_pairs = 7 * 6 // 2
    assert len(result.pairs) == n_pairs > SHOWN_PAIRS
    # The closest pairs, independently: the pairs' minima over every physics step.
    closest = np.argsort(result.min_distance, kind="stable")[:SHOWN_PAIRS]
    expected = [pair_path(*map(int, result.pairs[k])) for k in closest]
    view = _view_with_origin(bp, "/distance")
    contents = bp[f"/{view}/ViewContents"]["ViewContents:query"]
    assert set(contents) == {*expected, "/distance/safety", "/distance/minimum"}
    assert contents[0] == pair_path(*result.summary["min_distance_pair"])
    # Each shown pair in its own colour, none of them the safety line's.
    colors = [_column(store, p, "SeriesLines:colors")[1][0][0] for p in expected]
    safety = _column(store, "/distance/safety", "SeriesLines:colors")[1][0][0]
    assert len(set(colors)) == SHOWN_PAIRS and safety not in colors
    # The legend on the right, over time axis room past the run's end; the y axis holds the lines.
    assert bp[f"/{view}/PlotLegend"]["PlotLegend:visible"] == [True]
    (t_axis,) = bp[f"/{view}/TimeAxis"]["TimeAxis:view_range"]
    assert t_axis["end"] * 1e-9 > result.t[-1] * 1.2
    (y_axis,) = bp[f"/{view}/ScalarAxis"]["ScalarAxis:range"]
    shown_max = max(result.distances(result.pairs[closest]).max(), 0.25)
    assert y_axis[0] == 0.0 and y_axis[1] >= shown_max
    # Every pair stays in the file.
    paths = set(store.schema().entity_paths())
    assert {pair_path(int(i), int(j)) for i, j in result.pairs} <= paths


def test_funnels_are_tabs_of_at_most_four_drones(seven):
    result, _, bp = seven
    views = _views(bp)
    funnel_views = {v: d["origin"] for v, d in views.items() if d["origin"].startswith("/funnel/")}
    grids = [
        c.lstrip("/")
        for c, comp in bp.items()
        if set(comp.get("ContainerBlueprint:contents", [])) & set(funnel_views)
    ]
    groups = [[funnel_views[v] for v in _children(bp, g)] for g in grids]
    assert all(len(g) <= FUNNEL_GROUP for g in groups) and len(groups) == 2
    drones = sorted(int(o.removeprefix("/funnel/drone")) for g in groups for o in g)
    assert drones == list(range(result.n_drones))
    # The groups are tabs, and the one with the closest pair is open.
    (tabs,) = [
        c
        for c, comp in bp.items()
        if set(comp.get("ContainerBlueprint:contents", []))
        >= {f"container/{g.split('/')[-1]}" for g in grids}
    ]
    (active,) = bp[tabs]["ContainerBlueprint:active_tab"]
    first = result.summary["min_distance_pair"][0]
    assert f"/funnel/drone{first}" in [funnel_views[v] for v in _children(bp, active)]


def test_detail_tabs_show_the_leader_and_the_closest_pair(seven):
    result, _, bp = seven
    origins = [d["origin"] for d in _views(bp).values() if d["origin"].startswith("/rotors/")]
    drones = {int(o.removeprefix("/rotors/drone")) for o in origins}
    assert len(drones) == DETAIL_DRONES < result.n_drones
    assert {0, *result.summary["min_distance_pair"]} <= drones


def test_time_panel_loops_over_the_closest_approach(seven):
    result, _, bp = seven
    panel = bp["/time_panel"]
    t_min = result.summary["min_distance_time_s"]
    assert 0.1 < t_min < result.t[-1] - 0.5  # the closest approach is inside the run
    (selection,) = panel["TimePanelBlueprint:time_selection"]
    expected = (max(0.0, t_min - CLOSEST_WINDOW_S), min(result.t[-1], t_min + CLOSEST_WINDOW_S))
    assert (selection["min"] * 1e-9, selection["max"] * 1e-9) == pytest.approx(expected, abs=1e-9)
    assert panel["TimePanelBlueprint:timeline"] == [TIMELINE]
    assert panel["TimePanelBlueprint:play_state"] == [rrb.components.PlayState.Playing.value]
    assert panel["TimePanelBlueprint:loop_mode"] == [rrb.components.LoopMode.Selection.value]


def test_reference_path_is_drawn_whole(seven):
    result, store, _ = seven
    t, strips = _column(store, "/world/reference/path", "LineStrips3D:strips")
    assert t.size == 0 and len(strips) == 1 and len(strips[0]) == 1  # static, one strip
    points = np.array(strips[0][0], dtype=float)
    reference = result.desired_position[:, 0] - result.spec.offsets[0]
    np.testing.assert_allclose(points, reference, atol=1e-6)  # 201 samples: every one


def test_labels_are_the_drone_numbers_above_the_spheres(seven):
    result, store, _ = seven
    d = result.scenario.safety.distance
    for i in range(result.n_drones):
        _, labels = _column(store, f"{drone_path(i)}/label", "Points3D:labels")
        _, where = _column(store, f"{drone_path(i)}/label", "Points3D:positions")
        assert labels == [[str(i)]]
        assert where[0][0][2] > d / 2  # above the safety sphere, in the drone's frame
        assert not _column(store, f"{drone_path(i)}/body", "LineStrips3D:labels")[1]


def test_large_formation_layout(large):
    """64 drones: the distance view has every drone's nearest neighbour, the safety line and the
    minimum; funnels of the plotted drones in tabs of four; labels only on the plotted drones."""
    result, store, bp = large
    view = _view_with_origin(bp, "/distance")
    contents = bp[f"/{view}/ViewContents"]["ViewContents:query"]
    assert contents == [NEAREST_PATH, "/distance/safety", "/distance/minimum"]
    funnels = sorted(
        int(d["origin"].removeprefix("/funnel/drone"))
        for d in _views(bp).values()
        if d["origin"].startswith("/funnel/")
    )
    assert len(funnels) == PLOTTED_DRONES_LARGE and 0 in funnels
    assert set(result.summary["min_distance_pair"]) <= set(funnels)
    views = _views(bp)
    for entity, comp in bp.items():
        children = comp.get("ContainerBlueprint:contents", [])
        if any(views.get(c, {}).get("origin", "").startswith("/funnel/") for c in children):
            assert len(children) <= FUNNEL_GROUP, entity
    paths = set(store.schema().entity_paths())
    labelled = {i for i in range(result.n_drones) if f"{drone_path(i)}/label" in paths}
    assert labelled == set(funnels)


@pytest.mark.parametrize("kind", ["pid", "smc", "geometric"])
def test_a_baseline_is_recorded_with_its_own_telemetry_and_no_empty_views(kind, tmp_path):
    """A controller without observers, networks or eps gets no views of them (their entities are
    not logged), and its own telemetry (PID's integral, SMC's sliding variable, the geometric
    attitude error) is logged under ``/telemetry/<name>/drone{i}`` with a tab of its own."""
    scenario = ppfc_mj.load_scenario(PAPER, [f"controller.kind={kind}", "duration=0.3"])
    result = ppfc_mj.simulate(scenario, progress=False)
    path = write_recording(result, tmp_path / "recording.rrd")
    own = {"pid": "integral", "smc": "sliding", "geometric": "attitude_error"}[kind]
    assert own in result.series
    entities = {c.entity_path for c in RrdReader(path).store().stream().to_chunks()}
    assert f"/telemetry/{own}/drone0" in entities and "/funnel/drone0/x" in entities
    assert not any(e.startswith(("/observer", "/network", "/transformed_error")) for e in entities)
    origins = {d["origin"] for d in _views(_blueprint(path)).values()}
    assert "/telemetry/" + own + "/drone0" in origins
    assert not any(o.startswith(("/observer", "/network", "/transformed_error")) for o in origins)


def test_the_world_truth_is_recorded_with_a_tab_each(tmp_path):
    """Wind, downwash and message age (the world series a run logs) under
    ``/truth/<name>/drone{i}``, each with a tab; the logged wind is the run's."""
    scenario = ppfc_mj.load_scenario(
        SCENARIOS / "windy.yaml",
        ["duration=0.3", "truth.downwash=true", "communication={delay: 0.01, rate: 100}"],
    )
    result = ppfc_mj.simulate(scenario, progress=False)
    assert result.spec.world_series == ("wind", "downwash", "comm_age")
    path = write_recording(result, tmp_path / "recording.rrd")
    store = RrdReader(path).store()
    entities = {c.entity_path for c in store.stream().to_chunks()}
    for name in result.spec.world_series:
        assert f"/truth/{name}/drone0" in entities and f"/telemetry/{name}/drone0" not in entities
    origins = {d["origin"] for d in _views(_blueprint(path)).values()}
    assert {"/truth/wind/drone0", "/truth/downwash/drone0", "/truth/comm_age/drone0"} <= origins
    t, values = _column(store, "/truth/wind/drone1", "Scalars:scalars")
    assert len(t) == result.t.size
    logged = np.array([v for v in values], dtype=float).reshape(len(t), -1)
    assert np.allclose(logged[:, :3], result.series["wind"][: len(t), 1], atol=1e-12)
