"""Rotor faults (``faults``): a weak rotor gives its factor times its motor's state, a stuck one
follows its stuck value through the motor, the telemetry reports what the rotors give, the fault
is an event (summary, recording) and no breach, bad input is refused in one line.

The motor's state is rebuilt here from the logged commands, independently of the simulator:
logged at the control rate (1 kHz), row ``k`` holds the command ``u_k`` of physics step ``k`` and
the force of step ``k - 1``. An ideal rotor's state is ``clamp(u_k)``; a lagged one's is MuJoCo's
exact filter ``s_k = a_k + (clamp(u_k) - a_k) (1 - exp(-dt / tau))``, ``a_{k+1} = s_k``, from
hover thrust. Both backends (numba vs numpy, feature by feature) agree in
``tests/test_fast_paths.py``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from rerun.chunk import RrdReader

from ppfc_mj import ScenarioError, load_scenario, simulate
from ppfc_mj.analysis.verdict import why_unsafe
from ppfc_mj.record.writer import write_recording
from ppfc_mj.runspec import build
from ppfc_mj.scenario.load import effective_yaml, parse_scenario
from ppfc_mj.sim.parts import make_parts
from ppfc_mj.world.faults import RotorFault
from ppfc_mj.world.platform import REALISTIC_PLATFORM

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
WEAK = ("faults=[{drone: 1, rotor: 0, time: 0.5, thrust_factor: 0.5}, "
        "{drone: 3, rotor: 2, time: 0.8, thrust_factor: 0}]")  # fmt: skip
STUCK = (
    "faults=[{drone: 2, rotor: 1, time: 0.5, kind: stuck, value: 2.0}, "
    "{drone: 3, rotor: 2, time: 0.8, kind: stuck, value: 9}]"
)  # fmt: skip  (9 N > 6 N)


def run(name: str, *overrides: str):
    return simulate(load_scenario(SCENARIOS / f"{name}.yaml", list(overrides)), progress=False)


def expected_forces(result, weak: bool = True) -> np.ndarray:
    """``(T - 1, n, 4)``: the force of each physics step ``k`` rebuilt from the logged commands
    and the faults (see the module docstring), to compare with ``rotor_thrust[1:]``; without
    the weak rotors' factors (``weak=False``): the motors' states."""
    spec = result.spec
    assert spec.timing.every_ctrl == spec.timing.every_log == 1
    u = result.rotor_command[:-1]  # (T - 1, n, 4): u_k
    steps, n = u.shape[0], result.n_drones
    factor = np.ones((steps, n, 4))
    command = u.copy()
    for f in spec.faults:
        if f.kind == "weak":
            factor[f.step :, f.drone, f.rotor] = f.thrust_factor if weak else 1.0
        else:
            command[f.step :, f.drone, f.rotor] = f.value
    lo, hi = result.thrust_limits
    command = np.clip(command, lo[None, :, None], hi[None, :, None])
    tau = np.array([p.motor_time_constant for p in spec.platforms])
    if not (tau > 0).any():
        return factor * command
    g = 1.0 - np.exp(-spec.timing.dt / tau)[:, None]
    hover = np.array([p.mass for p in spec.platforms]) * spec.scenario.physics.gravity / 4
    act = np.repeat(np.clip(hover, lo, hi)[:, None], 4, axis=1)
    state = np.empty_like(command)
    for k in range(steps):
        act = act + (command[k] - act) * g
        state[k] = act
    return factor * state


# --- the physics of a fault --------------------------------------------------------------------


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("route", ["actuators", "wrench"])
def test_a_whole_rotor_reproduces_the_run_without_faults_bit_for_bit(route, backend):
    args = ("duration=1.5", f"physics.rotor_route={route}", f"controller.backend={backend}")
    plain = run("realistic", *args)
    whole = run("realistic", *args, "faults=[{drone: 1, rotor: 0, time: 0.5, thrust_factor: 1}]")
    assert set(whole.series) == set(plain.series)
    for name, a in plain.series.items():
        np.testing.assert_array_equal(whole.series[name], a, err_msg=name)
    fault, *rest = whole.events
    assert (fault.kind, fault.time_s, fault.drones, fault.value) == ("fault", 0.5, (1,), 1.0)
    assert fault.detail == "drone1 rotor 0 at 100 % thrust"
    assert rest == plain.events and whole.status == plain.status


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("route", ["actuators", "wrench"])
@pytest.mark.parametrize("motor", ["ideal", "lagged"])
@pytest.mark.parametrize("faults", [WEAK, STUCK], ids=["weak", "stuck"])
def test_a_faulty_rotor_gives_what_its_motor_and_its_fault_say(faults, motor, route, backend):
    """Weak: ``thrust_factor`` (0.5, then 0: stopped) times the motor's state from the fault
    step on; stuck: the motor driven by the stuck value (9 N held at the 6 N limit), whatever
    the controller asks. Every other rotor as before. 1 kHz logging: every step is compared."""
    lag = [] if motor == "lagged" else ["platform.motor_time_constant=0"]
    result = run(
        "realistic", "duration=1.2", "logging.rate=1000", "controller.on_breach=continue",
        f"physics.rotor_route={route}", f"controller.backend={backend}", faults, *lag,
    )  # fmt: skip
    assert result.status == "completed"
    assert [e.kind for e in result.events[:2]] == ["fault", "fault"]
    expected = expected_forces(result)
    produced = result.rotor_thrust[1:]
    np.testing.assert_allclose(produced, expected, rtol=0, atol=1e-9)
    if faults == WEAK:  # the factor against the state, exactly where the state is not 0
        state = expected_forces(result, weak=False)
        k = result.spec.faults[0].step
        spinning = np.abs(state[k:, 1, 0]) > 1e-3
        assert spinning.mean() > 0.9
        ratio = produced[k:, 1, 0][spinning] / state[k:, 1, 0][spinning]
        np.testing.assert_allclose(ratio, 0.5, rtol=1e-9)
        assert np.all(produced[result.spec.faults[1].step :, 3, 2] == 0.0)  # stopped
        assert np.abs(produced[:k, 1, 0] - state[:k, 1, 0]).max() < 1e-9  # before: intact
    else:
        k = result.spec.faults[0].step
        asked = result.rotor_command[k:-1, 2, 1]
        assert np.ptp(asked) > 0.5  # the controller kept asking for other thrusts ...
        if motor == "ideal":  # ... and the rotor gave its stuck value (clamped) all along
            assert np.all(produced[k:, 2, 1] == 2.0)
            assert np.all(produced[result.spec.faults[1].step :, 3, 2] == 6.0)
        else:  # ... and the motor went to it with its 30 ms lag
            left = np.abs(produced[k + 150 :, 2, 1] - 2.0)  # 5 tau after the fault
            assert left.max() < 0.01 * abs(result.rotor_thrust[k, 2, 1] - 2.0) + 1e-12


@pytest.mark.parametrize("route", ["actuators", "wrench"])
@pytest.mark.parametrize("lagged", [False, True])
def test_the_motor_telemetry_reports_what_the_rotors_give(route, lagged):
    """``Plant.measured_thrusts`` (what the observers are fed) reports the force the rotors
    applied in the last step (a lagged motor's state is that force), weak and stuck rotors
    included; ``Scene.reset`` makes them whole."""
    motor = 0.03 if lagged else 0.0
    spec = load_scenario(
        SCENARIOS / "realistic.yaml",
        [f"physics.rotor_route={route}", f"platform.motor_time_constant={motor}"],
    )
    parts = make_parts(build(spec))
    plant, scene = parts.plant, parts.scene
    plant.apply_fault(RotorFault(0, 1, 0, 0.0, "weak", 0.5, None, ""))
    plant.apply_fault(RotorFault(2, 3, 0, 0.0, "stuck", None, 5.0, ""))
    command = np.full((4, 4), 3.0)
    for k in range(400):  # 13 motor time constants
        command[:, 0] = 1.0 + 0.01 * k  # a changing command, and one past the limit
        command[1, 2] = 7.5
        plant.set_thrusts(command)
        plant.apply_truth(plant.time)
        plant.step()
        measured = plant.measured_thrusts()
        np.testing.assert_allclose(measured, plant.rotor_thrusts(), rtol=0, atol=1e-12)
    assert plant.rotor_thrusts()[0, 1] == pytest.approx(1.5, abs=1e-5)  # half of 3 N
    assert plant.rotor_thrusts()[2, 3] == pytest.approx(5.0, abs=1e-5)  # stuck, not 3 N
    assert plant.rotor_thrusts()[1, 2] == pytest.approx(REALISTIC_PLATFORM.thrust_max, abs=1e-5)
    scene.reset()
    assert np.all(scene.rotor_factor == 1.0) and np.isnan(scene.rotor_stuck).all()
    if route == "actuators":
        assert np.all(scene.model.actuator_gainprm[scene.actuator_ids, 0] == 1.0)


# --- events, summary, recording, verdict ----------------------------------------------------------


def test_a_fault_is_an_event_of_the_summary_and_the_recording_and_no_breach(tmp_path):
    result = run(
        "realistic", "duration=1.0",
        "faults=[{drone: 2, rotor: 3, time: 0.6, kind: stuck, value: 2.5}, "
        "{drone: 1, rotor: 0, time: 0.4, thrust_factor: 0.9}]",
    )  # fmt: skip
    summary = result.summary
    faults = [e for e in summary["events"] if e["kind"] == "fault"]
    assert [(e["time_s"], e["drones"], e["value"], e["detail"]) for e in faults] == [
        (0.4, [1], 0.9, "drone1 rotor 0 at 90 % thrust"),
        (0.6, [2], 2.5, "drone2 rotor 3 stuck at 2.5 N"),
    ]
    assert summary["collisions"] == 0 and summary["funnel_breaches"] == 0
    assert summary["safe"] is True and why_unsafe(summary) == []
    path = write_recording(result, tmp_path / "recording.rrd")
    store = RrdReader(path).store()
    texts, levels = [], []
    for chunk in store.stream().filter(content="/run/events").to_chunks():
        batch = chunk.to_record_batch()
        for name, out in (("TextLog:text", texts), ("TextLog:level", levels)):
            if name in batch.schema.names:
                out.extend(v for row in batch.column(name).to_pylist() for v in row)
    assert texts == ["fault: drone1 rotor 0 at 90 % thrust", "fault: drone2 rotor 3 stuck at 2.5 N"]
    assert levels == ["WARN", "WARN"]  # a fault is no error of the run (a contact is)


def test_a_half_rotor_on_the_paper_scenario_from_the_command_line(tmp_path, scenario_run):
    """The issue's example, shortened (3 s, the fault at 1 s): the run ends with its verdict
    and the fault changes it. The paper's airframe (I = 1.25 kg m^2, c_q = 0.01 m) holds its
    yaw with rotor thrusts of about +-60 N, so half a rotor is a loss of about 30 N: drone1
    leaves its funnel 0.23 s later (measured) and the run stops there."""
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "ppfc_mj.cli", "run", str(SCENARIOS / "paper_safe.yaml"),
         "--set", "faults=[{drone: 1, rotor: 0, time: 1, thrust_factor: 0.5}]",
         "--duration", "3", "--out", str(out), "--no-record", "--quiet"],
        cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True,
        text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 1, proc.stderr  # unsafe, and said so
    summary = json.loads((out / "summary.json").read_text())
    fault, breach = summary["events"][:2]
    assert fault["kind"] == "fault" and fault["detail"] == "drone1 rotor 0 at 50 % thrust"
    assert fault["time_s"] == 1.0 and breach["kind"] == "funnel_breach"
    assert breach["time_s"] > 1.0 and summary["status"] == "stopped_on_breach"
    intact = scenario_run(SCENARIOS / "paper_safe.yaml", duration=3.0).summary
    assert intact["status"] == "completed" and intact["safe"] is True
    assert summary["mse_position_m2"] > 1.5 * intact["mse_position_m2"]


def test_a_fault_after_the_end_of_a_shortened_run_never_happens_and_the_report_says_so(tmp_path):
    """``rotor_fault.yaml`` (a fault at 10 s) flown for 1 s: the run of the scenario without the
    fault, and ``ppfc-mj run`` names the fault it did not apply."""
    path = SCENARIOS / "rotor_fault.yaml"
    short = simulate(load_scenario(path, ["duration=1"]), progress=False)
    plain = simulate(load_scenario(path, ["duration=1", "faults=[]"]), progress=False)
    assert short.spec.faults == () and not [e for e in short.events if e.kind == "fault"]
    assert np.array_equal(short.position, plain.position)
    done = subprocess.run(
        [sys.executable, "-m", "ppfc_mj.cli", "run", str(path), "--duration", "1", "--out",
         str(tmp_path / "out")], capture_output=True, text=True,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "faults[0] at t = 10 s comes after the end of the run (1 s): not applied" in done.stdout


# --- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "fault, key, words",
    [
        ("{drone: 7, rotor: 0, time: 5, thrust_factor: 0.5}", "faults[0].drone",
         "drone 7 does not exist (drones are 0..3)"),
        ("{drone: 1, rotor: 4, time: 5, thrust_factor: 0.5}", "faults[0].rotor",
         "rotor 4 does not exist (rotors are 0..3)"),
        ("{drone: 1, rotor: 0, time: -1, thrust_factor: 0.5}", "faults[0].time",
         "greater than or equal to 0"),
        ("{drone: 1, rotor: 0, time: 5, thrust_factor: 1.5}", "faults[0].thrust_factor",
         "less than or equal to 1"),
        ("{drone: 1, rotor: 0, time: 5}", "faults[0].thrust_factor",
         "a weak rotor needs its thrust_factor"),
        ("{drone: 1, rotor: 0, time: 5, kind: stuck}", "faults[0].value",
         "a stuck rotor needs the value"),
        ("{drone: 1, rotor: 0, time: 5, kind: stuck, value: 2, thrust_factor: 0.5}",
         "faults[0].thrust_factor", "a stuck rotor has a value (N), not a thrust_factor"),
        ("{drone: 1, rotor: 0, time: 5, thrust_factor: 0.5, value: 2}", "faults[0].value",
         "only a stuck rotor has a value"),
        ("{drone: 1, rotor: 0, time: 5, kind: stuk, value: 2}", "faults[0].kind",
         "unknown kind 'stuk'; did you mean 'stuck'?"),
        ("{drone: 1, rotor: 0, time: 5, factor: 0.5}", "faults[0].factor",
         "unknown key 'factor'"),
    ],
)  # fmt: skip
def test_bad_faults_are_refused_in_one_line_naming_the_key(fault, key, words):
    with pytest.raises(ScenarioError) as info:
        load_scenario(SCENARIOS / "paper_safe.yaml", [f"faults=[{{drone: 0, rotor: 0, time: 1, "
                                                      f"thrust_factor: 1}}, {fault}]"])  # fmt: skip
    message = str(info.value)
    assert "\n" not in message
    assert f": {key.replace('[0]', '[1]')}: " in message and words in message, message


def test_faults_take_effect_in_time_order_and_the_later_factor_holds():
    result = run(
        "realistic", "duration=0.3", "logging.rate=1000",
        "faults=[{drone: 0, rotor: 0, time: 0.2, thrust_factor: 0.5}, "
        "{drone: 0, rotor: 0, time: 0.1, thrust_factor: 0.8}]",
    )  # fmt: skip
    assert [e.detail for e in result.events] == [
        "drone0 rotor 0 at 80 % thrust", "drone0 rotor 0 at 50 % thrust"
    ]  # fmt: skip
    np.testing.assert_allclose(result.rotor_thrust[1:], expected_forces(result), atol=1e-9)


def test_the_effective_scenario_spells_the_faults_out_and_reads_back():
    faults = ("faults=[{drone: 1, rotor: 0, time: 5, thrust_factor: 0.5}, "
              "{drone: 2, rotor: 1, time: 3, kind: stuck, value: 2}]")  # fmt: skip
    scenario = load_scenario(SCENARIOS / "paper_safe.yaml", [faults])
    data = yaml.safe_load(effective_yaml(scenario))
    assert data["faults"] == [
        {"drone": 1, "rotor": 0, "time": 5.0, "kind": "weak", "thrust_factor": 0.5},
        {"drone": 2, "rotor": 1, "time": 3.0, "kind": "stuck", "value": 2.0},
    ]
    assert parse_scenario(data).faults == scenario.faults
    assert [f.step for f in build(scenario).faults] == [3000, 5000]  # in time order
