"""Every summary metric against an independent computation on small synthetic results.

The results here are built by hand (a few rows, two drones), not simulated, so each expected
value is computed by an explicit loop over samples, drones and axes that shares no code with
``ppfc_mj.analysis.metrics``. Edge cases: a run that never converges, one that is always inside
the band, a minimum exactly at the safety distance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ppfc_mj import parse_scenario
from ppfc_mj.analysis.metrics import summarize
from ppfc_mj.control.ppfc import PPFController
from ppfc_mj.runspec import build
from ppfc_mj.sim.result import RunResult, SafetyEvent, series_shapes

T = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0])  # six logged samples, 1 s apart
N = 2


def _spec(**metrics):
    data = {
        "name": "synthetic",
        "duration": 5.0,
        "drones": [{"position": [0, 2, 0]}, {"position": [-1, 2, 0], "offset": [-1, 0, 0]}],
        "topology": {"pinning": [1, 1]},
        "metrics": {"settling_band": 0.1, "steady_after": 3.0, **metrics},
        "safety": {"distance": 0.5},
    }
    return build(parse_scenario(data))


def _result(pos_err: np.ndarray, **changes) -> RunResult:
    """A result whose position error is ``pos_err`` ``(T, n, 3)``; everything else small."""
    shapes = series_shapes(N, PPFController.telemetry_widths)
    rng = np.random.default_rng(3)
    series = {name: rng.normal(0.0, 0.1, (T.size, *shape)) for name, shape in shapes.items()}
    series["desired_position"] = rng.normal(0.0, 1.0, (T.size, N, 3))
    series["position"] = series["desired_position"] + pos_err
    series["iota"] = rng.uniform(-0.9, 0.9, (T.size, N, 3))
    fields = dict(
        spec=_spec(),
        t=T.copy(),
        series=series,
        pairs=np.array([[0, 1]]),
        min_distance=np.array([0.8]),
        min_distance_time=np.array([2.5]),
        neighbour_cutoff_m=float("inf"),
        steps=5000,
    )
    fields.update(changes)
    return RunResult(**fields, **_drone_minima(fields))


def _drone_minima(fields: dict) -> dict[str, np.ndarray]:
    """Each drone's minimum from the pairs' (the pairs are every pair here), by a loop."""
    n = int(np.max(fields["pairs"])) + 1
    best, who, when = [math.inf] * n, [-1] * n, [0.0] * n
    pairs, d_min, t_min = fields["pairs"], fields["min_distance"], fields["min_distance_time"]
    for (i, j), d, t in zip(pairs.tolist(), d_min.tolist(), t_min.tolist(), strict=True):
        for a, b in ((i, j), (j, i)):
            if d < best[a]:
                best[a], who[a], when[a] = d, b, t
    return {
        "drone_min_distance": np.array(best),
        "drone_min_partner": np.array(who),
        "drone_min_time": np.array(when),
    }


def _error(norms: list[float]) -> np.ndarray:
    """Position errors whose largest drone norm at each sample is ``norms[k]`` (drone 1 along
    x, drone 0 at half of it)."""
    err = np.zeros((T.size, N, 3))
    err[:, 1, 0] = norms
    err[:, 0, 1] = 0.5 * np.asarray(norms)
    return err


@pytest.mark.parametrize(
    ("norms", "expected"),
    [
        ([0.5, 0.3, 0.05, 0.2, 0.05, 0.01], 4.0),  # leaves the band at t = 3, back at t = 4
        ([0.5, 0.05, 0.05, 0.05, 0.05, 0.05], 1.0),
        ([0.01] * 6, 0.0),  # always inside: converged from the first sample
        ([0.5, 0.05, 0.05, 0.05, 0.05, 0.3], None),  # outside at the last sample: never
        ([0.5, 0.0999, 0.2, 0.0999, 0.0999, 0.0999], 3.0),  # just inside the band
    ],
)
def test_convergence_time(norms, expected) -> None:
    def independent(t, norms, band):
        for k in range(len(t)):
            if all(v <= band for v in norms[k:]):
                return float(t[k])
        return None

    r = _result(_error(norms))
    assert independent(T, norms, 0.1) == expected
    assert summarize(r)["convergence_time_s"] == expected


def test_mse_and_final_error_by_loops() -> None:
    rng = np.random.default_rng(4)
    err = rng.normal(0.0, 0.2, (T.size, N, 3))
    r = _result(err)
    s = summarize(r)
    total = steady = 0.0
    count = steady_count = 0
    worst = 0.0
    for k, t in enumerate(T):
        for i in range(N):
            norm = math.sqrt(sum(err[k, i, a] ** 2 for a in range(3)))
            for a in range(3):
                total += err[k, i, a] ** 2
                count += 1
                if t >= 3.0:
                    steady += err[k, i, a] ** 2
                    steady_count += 1
            if t >= 3.0:
                worst = max(worst, norm)
    assert s["mse_position_m2"] == pytest.approx(total / count, rel=1e-12)
    assert s["mse_position_steady_m2"] == pytest.approx(steady / steady_count, rel=1e-12)
    assert s["final_position_error_m"] == pytest.approx(worst, rel=1e-12)

    def wrapped(a):
        return (a + math.pi) % (2 * math.pi) - math.pi

    att = [
        wrapped(r.euler[k, i, a] - r.euler_desired[k, i, a])
        for k in range(T.size) for i in range(N) for a in range(3)
    ]  # fmt: skip
    assert s["mse_attitude_rad2"] == pytest.approx(sum(x * x for x in att) / len(att), rel=1e-12)


def test_attitude_errors_wrap_the_short_way() -> None:
    r = _result(_error([0.0] * 6))
    r.series["euler"][...] = np.deg2rad(179.0)
    r.series["euler_desired"][...] = np.deg2rad(-179.0)
    assert summarize(r)["mse_attitude_rad2"] == pytest.approx(np.deg2rad(2.0) ** 2, rel=1e-9)


def test_mean_thrust_leaves_out_the_row_before_the_first_step() -> None:
    """At t = 0 no rotor has acted yet (ideal rotors report 0 N): that row is not a thrust."""
    r = _result(_error([0.0] * 6))
    thrust = r.series["rotor_thrust"]
    thrust[0] = 0.0
    thrust[1:] = 2.5  # four rotors: 10 N per drone
    thrust[3, 1] = [1.0, 2.0, 3.0, 4.0]  # 10 N as well, unevenly
    thrust[4, 0] = 3.0  # 12 N
    values = [sum(thrust[k, i]) for k in range(1, T.size) for i in range(N)]
    assert summarize(r)["mean_thrust_n"] == pytest.approx(sum(values) / len(values), rel=1e-12)


def test_rms_thrust_deviation_is_the_effort_beyond_hover() -> None:
    """RMS over drones and samples (without t = 0) of the collective thrust minus m_i g."""
    r = _result(_error([0.0] * 6))
    thrust = r.series["rotor_thrust"]
    thrust[0] = 0.0
    hover = r.spec.mass * r.scenario.physics.gravity
    thrust[1:] = (hover / 4.0)[None, :, None]  # exactly hover: no effort
    assert summarize(r)["rms_thrust_deviation_n"] == pytest.approx(0.0, abs=1e-12)
    thrust[2, 0] += 0.5  # one drone, one sample: 2 N above hover
    n_values = (thrust.shape[0] - 1) * thrust.shape[1]
    expected = math.sqrt(2.0**2 / n_values)
    assert summarize(r)["rms_thrust_deviation_n"] == pytest.approx(expected, rel=1e-12)


def test_observer_error_and_network_output() -> None:
    r = _result(_error([0.0] * 6))
    s = summarize(r)
    late = [k for k, t in enumerate(T) if t >= 3.0]
    for part in ("position", "attitude"):  # D_hat against the composite less the network
        dc, dh = r.series[f"d_composite_{part}"], r.series[f"d_hat_{part}"]
        nn = r.series[f"network_{part}"]
        cells = [(k, i, a) for k in late for i in range(N) for a in range(3)]
        err = max(abs(dh[c] - (dc[c] - nn[c])) for c in cells)
        amp = max(abs(dc[c] - nn[c]) for c in cells)
        assert s[f"observer_error_{part}"] == pytest.approx(err / amp, rel=1e-12)
        injected = r.series[f"d_true_{part}"]  # the injected part alone is not what it measures
        assert err / amp != pytest.approx(
            max(abs(dh[c] - injected[c]) for c in cells) / max(abs(injected[c]) for c in cells)
        )
    nn = r.series["network_position"]
    assert s["network_output_max"]["position_ms2"] == pytest.approx(np.abs(nn).max())
    assert s["max_funnel_ratio"] == pytest.approx(float(np.abs(r.series["iota"]).max()))


def test_a_controller_without_observers_or_networks_has_none_there() -> None:
    """Only the telemetry every controller logs is required; the rest is the controller's."""
    r = _result(_error([0.0] * 6))
    for name in ("d_hat_position", "d_hat_attitude", "network_position", "network_attitude"):
        del r.series[name]
    s = summarize(r)
    assert s["observer_error_position"] is None and s["observer_error_attitude"] is None
    assert s["network_output_max"] == {"position_ms2": None, "attitude_rads2": None}
    assert s["controller"] == "ppfc" and s["mse_position_m2"] is not None


def test_a_minimum_exactly_at_the_safety_distance_is_unsafe() -> None:
    """The paper's condition is ``distance > d``: touching the line is not safe."""
    at = _result(_error([0.0] * 6), min_distance=np.array([0.5]))
    above = _result(_error([0.0] * 6), min_distance=np.array([0.5000001]))
    assert summarize(at)["safe"] is False
    assert summarize(above)["safe"] is True


@pytest.mark.parametrize(
    ("status", "events", "safe"),
    [
        ("completed", [], True),
        ("completed", [SafetyEvent("contact", 1.0, (0, 1))], False),
        ("completed", [SafetyEvent("funnel_breach", 1.0, (0,), "x", 1.0)], False),
        ("stopped_on_breach", [SafetyEvent("funnel_breach", 1.0, (0,), "x", 1.0)], False),
        ("diverged", [], False),
        ("interrupted", [], None),  # unknown: nothing unsafe happened before Ctrl-C
        ("interrupted", [SafetyEvent("contact", 1.0, (0, 1))], False),
        ("error", [], None),  # an internal error: unknown, like Ctrl-C
        ("error", [SafetyEvent("contact", 1.0, (0, 1))], False),
    ],
)
def test_the_verdict(status, events, safe) -> None:
    r = _result(_error([0.0] * 6), status=status, events=events)
    s = summarize(r)
    assert s["safe"] is safe
    assert s["collisions"] == sum(e.kind == "contact" for e in events)
    assert s["funnel_breaches"] == sum(e.kind == "funnel_breach" for e in events)


def test_attitude_mse_against_the_commanded_angles() -> None:
    r = _result(_error([0.0] * 6))
    s = summarize(r)
    cmd = r.series["euler_command"]
    errs = [
        (r.euler[k, i, a] - cmd[k, i, a] + math.pi) % (2 * math.pi) - math.pi
        for k in range(T.size) for i in range(N) for a in range(3)
    ]  # fmt: skip
    assert s["mse_attitude_command_rad2"] == pytest.approx(
        sum(e * e for e in errs) / len(errs), rel=1e-12
    )
    late = [
        (r.euler[k, i, a] - cmd[k, i, a] + math.pi) % (2 * math.pi) - math.pi
        for k in range(T.size) if T[k] >= 3.0 for i in range(N) for a in range(3)
    ]  # fmt: skip
    assert s["mse_attitude_command_steady_rad2"] == pytest.approx(
        sum(e * e for e in late) / len(late), rel=1e-12
    )


def test_the_closest_pair_and_the_bookkeeping() -> None:
    pairs = np.array([[0, 1], [0, 2], [1, 2]])
    r = _result(
        _error([0.0] * 6),
        pairs=pairs,
        min_distance=np.array([0.9, 0.61, 0.75]),
        min_distance_time=np.array([1.5, 3.25, 0.5]),
        steps=4321,
    )
    s = summarize(r)
    assert (s["min_distance_m"], s["min_distance_pair"], s["min_distance_time_s"]) == (
        0.61, [0, 2], 3.25,
    )  # fmt: skip
    assert (s["steps"], s["simulated_s"], s["n_drones"], s["duration_s"]) == (4321, 5.0, 2, 5.0)
    att = r.series["network_attitude"]
    expected = max(abs(att[k, i, a]) for k in range(T.size) for i in range(N) for a in range(3))
    assert s["network_output_max"]["attitude_rads2"] == pytest.approx(expected)
