"""The estimator in the closed loop: real MuJoCo physics, the real recording, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

import ppfc_mj
from ppfc_mj.api import build_checked
from ppfc_mj.errors import ScenarioError
from ppfc_mj.record.layout import TIMELINE
from ppfc_mj.record.writer import write_recording
from ppfc_mj.sim.loop import run
from ppfc_mj.world.imu import SENSOR_PRESETS

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _scenario(name: str, *sets: str):
    return ppfc_mj.load_scenario(SCENARIOS / f"{name}.yaml", list(sets))


@pytest.mark.parametrize("kind", ["ekf", "complementary"])
def test_without_noise_the_estimate_is_the_truth_in_mujoco(kind):
    """Zero noise and bias: the IMU prediction integrates what MuJoCo integrates (semi-implicit
    Euler, the quaternion with the body rates), so the estimate follows the truth to 1e-9
    through the start-up transient of the paper's formation (rotating, accelerating)."""
    s = _scenario("mocap_lab", f"estimator.kind={kind}", "estimator.noise_scale=0",
                  "duration=0.2", "controller.backend=numpy", "logging.rate=1000")  # fmt: skip
    r = run(build_checked(s))
    S = r.series
    assert r.status == "completed" and np.abs(S["euler"]).max() > 0.3  # it really turns
    for est, truth in (("position", "position"), ("velocity", "velocity"), ("euler", "euler")):
        err = S[f"estimate_{est}"][:-1] - S[truth][:-1]  # the last row: no control step
        assert np.abs(err).max() < 1e-9, est


def test_ekf_with_noise_tracks_within_its_band_and_logs_innovations():
    s = _scenario("mocap_lab", "duration=0.5", "controller.backend=numpy")
    r = run(build_checked(s))
    S = r.series
    err = S["estimate_position"][10:-1] - S["position"][10:-1]
    sigma = np.sqrt(S["estimate_var_position"][10:-1])
    assert np.isfinite(sigma).all() and (sigma > 0).all()
    assert np.mean(np.abs(err) < 3 * sigma) > 0.95  # the 3-sigma band holds the truth
    innov = S["innovation_position"]
    assert np.isfinite(innov).any() and np.isnan(innov).any()  # fixes at 100 Hz, rows at 100 Hz
    noise = SENSOR_PRESETS["mocap_lab"]["position_fix"]["noise"]
    assert np.nanstd(innov) < 5 * noise


@pytest.mark.parametrize("kind", ["ekf", "complementary"])
def test_the_compiled_backend_flies_the_compiled_filter_on_the_numpy_loop(capfd, monkeypatch,
                                                                           kind):  # fmt: skip
    """``controller.backend: numba``: the numpy loop with the filter's compiled twin, said in
    one line; the run equals the numpy backend's (the numpy filter) to 1e-9 in every series."""
    from ppfc_mj.estimation.compiled import CompiledFilter
    from ppfc_mj.sim import loop

    monkeypatch.setattr(loop, "_NOTICES", set())  # said once per process: maybe said already
    sets = ("duration=0.5", f"estimator.kind={kind}")
    fast_spec = build_checked(_scenario("mocap_lab", *sets))
    fast = run(fast_spec)
    assert "the filter runs compiled" in capfd.readouterr().err
    ref = run(build_checked(_scenario("mocap_lab", *sets, "controller.backend=numpy")))
    assert set(fast.series) == set(ref.series)
    for name in ref.series:
        np.testing.assert_allclose(fast.series[name], ref.series[name], rtol=0, atol=1e-9,
                                   err_msg=name)  # fmt: skip
    from ppfc_mj.sim.estimation import Estimation

    assert isinstance(Estimation(fast_spec).filter, CompiledFilter)


@pytest.mark.parametrize(
    ("sets", "key"),
    [
        (("sensors.position_noise=0.01",), "sensors"),
        (("estimator.position_fix.rate=5000",), "estimator.position_fix.rate"),
        (("estimator.imu.gyro_noise=-1",), "estimator.imu.gyro_noise"),
    ],
)
def test_bad_estimator_input_names_the_key(sets, key):
    with pytest.raises(ScenarioError) as err:
        _scenario("mocap_lab", *sets)
    assert key in str(err.value)


def test_recording_shows_estimate_beside_truth_with_its_band(tmp_path):
    s = _scenario("mocap_lab", "duration=0.3", "controller.backend=numpy")
    result = ppfc_mj.simulate(s, progress=False)
    path = write_recording(result, tmp_path / "recording.rrd")
    store = RrdReader(path).store()
    paths = set(store.schema().entity_paths())
    for part, axis in (("position", "x"), ("velocity", "z"), ("attitude", "roll")):
        assert f"/estimate/{part}/drone3/{axis}" in paths
    entity = "/estimate/position/drone1/y"
    rows = []
    for chunk in store.stream().filter(content=entity, components="Scalars:scalars").to_chunks():
        batch = chunk.to_record_batch()
        if TIMELINE in batch.schema.names:
            rows += batch.column("Scalars:scalars").to_pylist()
    values = np.array(rows, dtype=float)  # [truth, estimate, +3 sigma, -3 sigma]
    assert values.shape == (len(result.t), 4)
    np.testing.assert_allclose(values[:, 0], result.series["position"][:, 1, 1], atol=1e-5)
    assert (values[1:, 2] >= values[1:, 1]).all() and (values[1:, 3] <= values[1:, 1]).all()
    assert pa is not None
