"""The callback engine (issue 17): the compiled step inside MuJoCo's control callback, one world
or many in threads, equal to the loop; installed only while it runs; a fallback where MuJoCo's
layout cannot be verified."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from ppfc_mj.api import build_checked
from ppfc_mj.scenario import read_scenario
from ppfc_mj.sim import callback, callback_layout
from ppfc_mj.sim.batch import batch_unsupported, run_batch
from ppfc_mj.sim.loop import run

ROOT = Path(__file__).resolve().parents[1]
# grid_1024 is left out: composing its scene takes 11 s per run here (MjSpec, 1024 drones);
# grid_256 has its structure (a grid, the cell-list neighbour search). benchmarks/bench_batch.py
# --scenarios checks every file, grid_1024 included.
SCENARIOS = sorted(p for p in (ROOT / "scenarios").glob("*.yaml") if p.stem != "grid_1024")
SHORT = {"grid_256": 0.05, "grid_64": 0.2, "v_64": 0.2}


def _spec(path, *sets, engine="loop"):
    return build_checked(read_scenario(path, [*sets, f"controller.engine={engine}"]))


def _assert_same(a, b) -> None:
    """The callback run ``b`` equals the loop run ``a``: rows, events, minima, status."""
    assert (b.status, b.reason, b.steps) == (a.status, a.reason, a.steps)
    assert b.series.keys() == a.series.keys()
    for name in a.series:
        np.testing.assert_allclose(b.series[name], a.series[name], rtol=0, atol=1e-12, err_msg=name)
    assert [e.to_dict() for e in b.events] == [e.to_dict() for e in a.events]
    for name in ("min_distance", "min_distance_time", "drone_min_distance", "drone_min_time"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(b.drone_min_partner, a.drone_min_partner)


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_shipped_scenario_flies_the_same_on_the_callback_engine(path) -> None:
    sets = [f"duration={SHORT.get(path.stem, 0.3)}"]
    a, b = run(_spec(path, *sets)), run(_spec(path, *sets, engine="callback"))
    assert a.steps > 0
    _assert_same(a, b)
    assert mujoco.get_mjcb_control() is None  # removed after the run


STOPS = {  # what happens mid-run: breaches, stops, divergence, faults, contacts, baselines
    "breach_stop": ("paper", "duration=1", "funnel.decay=8", "funnel.rho_inf=0.01"),
    "breach_continue_diverges": ("paper", "duration=0.6", "funnel.decay=8",
                                 "funnel.rho_inf=0.01", "controller.on_breach=continue"),
    "contact": ("paper", "duration=0.8"),
    "faults": ("rotor_fault", "duration=1.0", "faults=[{drone: 1, rotor: 0, time: 0.3, "
               "thrust_factor: 0.05}, {drone: 2, rotor: 1, time: 0.31, kind: stuck, value: 0}]"),
    "fault_wrench_route": ("rotor_fault", "duration=0.5", "physics.rotor_route=wrench",
                           "faults=[{drone: 1, rotor: 0, time: 0.2, thrust_factor: 0.5}]"),
    "pid": ("paper", "duration=1", "controller.kind=pid", "funnel.decay=8",
            "funnel.rho_inf=0.01"),  # a funnel the practice gains cannot follow: a breach
    "mujoco_resets_the_data": ("../tests/scenarios_fail/diverging", "duration=0.1"),
}  # fmt: skip


@pytest.mark.parametrize("case", STOPS)
def test_stops_faults_and_contacts_are_the_loops(case) -> None:
    name, *sets = STOPS[case]
    path = ROOT / "scenarios" / f"{name}.yaml"
    a, b = run(_spec(path, *sets)), run(_spec(path, *sets, engine="callback"))
    kinds = {e.kind for e in a.events}
    expected = {"breach_stop": "funnel_breach", "breach_continue_diverges": "diverged",
                "contact": "contact", "faults": "fault", "fault_wrench_route": "fault",
                "mujoco_resets_the_data": "diverged"}  # fmt: skip
    assert expected.get(case, "funnel_breach") in kinds, (case, a.status, kinds)
    _assert_same(a, b)


def test_run_batch_equals_run_for_samples_of_one_scene() -> None:
    path = ROOT / "scenarios" / "paper_safe.yaml"
    noise = "sensors={position_noise: 0.001, velocity_noise: 0.02}"
    at = ([2.0, 2.0, 0.0], [1.75, 1.7, 0.0], [1.25, 1.3, 0.0], [0.8, 0.85, 0.1])
    moved = "drones=[" + ", ".join(f"{{position: {p}, offset: [{-0.4 * i}, 0, 0]}}"
                                   for i, p in enumerate(at)) + "]"  # fmt: skip
    sets = [  # seeds, noise, initial positions, durations, a stop; one spec on numpy (the loop)
        ("duration=0.5", "seed=1", noise),
        ("duration=0.4", "seed=2", noise, moved),
        ("duration=0.6", "funnel.decay=8", "funnel.rho_inf=0.01"),
        ("duration=0.3", "controller.backend=numpy"),
        ("duration=0.3", "seed=3"),
    ]
    specs = [_spec(path, *s, engine="auto") for s in sets]
    assert [batch_unsupported(s) is None for s in specs] == [True, True, True, False, True]
    seen = []
    got = run_batch(specs, threads=2, on_done=lambda k, r: seen.append(k))
    assert sorted(seen) == list(range(len(specs)))
    for spec, b in zip(specs, got, strict=True):
        _assert_same(run(spec, on_step=lambda k, d: None), b)  # a probe: the loop
    none = run_batch(specs[:2], threads=2, keep=False)
    assert none == [None, None]
    assert mujoco.get_mjcb_control() is None


_PLAIN = """<mujoco><worldbody><body pos="0 0 1"><freejoint/><geom size=".1"/></body>
<body pos="0.05 0 1.3"><freejoint/><geom size=".1"/></body><geom type="plane" size="2 2 .1"/>
</worldbody></mujoco>"""  # two balls falling onto each other and the floor


def _plain_trajectory() -> np.ndarray:
    m = mujoco.MjModel.from_xml_string(_PLAIN)
    d = mujoco.MjData(m)
    out = []
    for _ in range(300):
        mujoco.mj_step(m, d)
        out.append(d.qpos.copy())
    return np.array(out)


def test_the_callback_is_only_there_while_a_run_needs_it() -> None:
    before = _plain_trajectory()
    spec = _spec(ROOT / "scenarios" / "paper_safe.yaml", "duration=0.2", engine="callback")
    with callback.installed():  # installed: a model that is no world is left alone
        assert mujoco.get_mjcb_control() is not None
        np.testing.assert_array_equal(_plain_trajectory(), before)
    assert mujoco.get_mjcb_control() is None
    run(spec)
    np.testing.assert_array_equal(_plain_trajectory(), before)  # afterwards too

    def interrupt(k, n):
        raise KeyboardInterrupt

    longer = _spec(ROOT / "scenarios" / "paper_safe.yaml", "duration=1", engine="callback")
    stopped = run(longer, on_block=interrupt)  # Ctrl-C: removed, the rows so far kept
    assert stopped.status == "interrupted" and 0 < stopped.steps < longer.timing.n_steps
    assert len(stopped.t) == stopped.steps // 10 + 1
    assert mujoco.get_mjcb_control() is None

    def fail(k, n):
        raise RuntimeError("boom")

    broken = run(spec, on_block=fail)
    assert broken.status == "error" and "boom" in broken.reason
    assert mujoco.get_mjcb_control() is None


def test_a_layout_that_cannot_be_verified_falls_back_to_the_loop(monkeypatch, capsys) -> None:
    off, why = callback.calibrate()
    assert off is not None, why
    model, data = callback_layout._probe(4999, 2)
    verify = callback_layout.verify
    assert verify(off, model, data) == ""
    assert verify(off._replace(ncon=off.ncon + 4), model, data) == "mjData.ncon"
    moved_pointer = off._replace(numeric_data=off.numeric_data - 8)
    assert verify(moved_pointer, model, data) == "mjModel.numeric_data"
    path = ROOT / "scenarios" / "paper_safe.yaml"
    a = run(_spec(path, "duration=0.2"))
    failed = (None, "mjData.ncon could not be verified")
    monkeypatch.setattr(callback_layout, "_CALIBRATION", failed)
    monkeypatch.setattr("ppfc_mj.sim.loop._NOTICES", set())
    b = run(_spec(path, "duration=0.2", engine="callback"))
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "mjData.ncon could not be verified" in err and "loop" in err
    _assert_same(a, b)
    assert batch_unsupported(_spec(path, "duration=0.2")) is not None
