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
from rerun.chunk import RrdReader

import ppfc_mj
from ppfc_mj.outputs import write_json_atomic
from ppfc_mj.record.layout import (
    FULL_PAIRS_MAX_DRONES,
    NEAR_FACTOR,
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
        timeout=120,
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
    return result, RrdReader(path).store()


def test_large_formation_logs_the_documented_pairs(large):
    result, store = large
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
