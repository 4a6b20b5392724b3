"""When something goes wrong, the run says what, when and between whom, and loses nothing.

The scenarios built to fail live in ``tests/scenarios_fail/`` (not ``scenarios/``): each must
be caught, with the right reason, by ``ppfc-mj run`` (exit 1) and by the pytest gate. Then the
failure handling: a funnel breach (stop or continue), a diverging simulation (exit 3), a
contact, Ctrl-C (exit 130) and the refusal to overwrite an earlier run (``--force``).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest
from rerun.chunk import RrdReader

from ppfc_mj.cli import main
from ppfc_mj.gate import evaluate
from ppfc_mj.outputs import default_out_dir, write_json_atomic

REPO = Path(__file__).resolve().parents[1]
FAIL_DIR = REPO / "tests" / "scenarios_fail"
LONG = REPO / "scenarios" / "paper_safe.yaml"  # run with --duration 1200 to interrupt it
T = r"\d+\.\d{3}"  # a time as the gate prints it

# Every built-to-fail scenario and the reason both the CLI and the gate must give.
CAUGHT = {
    "near_miss.yaml": (
        rf"minimum distance 0\.\d{{4}} m between drone0 and drone1 at t = {T} s is below the "
        r"safety distance 0\.25 m"
    ),
    "collision_course.yaml": rf"contact between drone0 and drone1 at t = {T} s",
    "funnel_breach.yaml": rf"funnel breach of drone\d axis x at t = {T} s \(\|E\|/rho = 1\.\d+\)",
    "spacing_below_safety.yaml": (
        r"minimum distance 0\.4000 m between drone0 and drone1 at t = 0\.000 s is below the "
        r"safety distance 0\.6 m"
    ),
}
DIVERGING = "diverging.yaml"


def _env() -> dict[str, str]:
    path = [str(REPO), *filter(None, [os.environ.get("PYTHONPATH")])]
    return dict(os.environ, PYTHONPATH=os.pathsep.join(path))


def _cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """``ppfc-mj ARGS`` as a separate process (the console script calls the same ``main``)."""
    cmd = [sys.executable, "-m", "ppfc_mj.cli", *args]
    return subprocess.run(
        cmd, cwd=REPO, env=_env(), capture_output=True, text=True, timeout=timeout
    )


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text(encoding="utf-8"))


def _verify_rrd(path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "rerun", "rrd", "verify", str(path)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def _run_status_text(path: Path) -> str:
    store = RrdReader(path).store()
    chunks = store.stream().filter(content="/run/status", components="TextDocument:text")
    component = "TextDocument:text"
    texts = [
        v for c in chunks.to_chunks() for v in c.to_record_batch().column(component).to_pylist()
    ]
    assert texts, "no /run/status in the recording"
    return str(texts)


def test_every_built_to_fail_scenario_has_its_reason():
    assert sorted(p.name for p in FAIL_DIR.glob("*.yaml")) == sorted([*CAUGHT, DIVERGING])


# ---------------------------------------------------------------- caught by the gate and the CLI


@pytest.mark.parametrize("name", sorted(CAUGHT))
def test_gate_catches_built_to_fail_scenario(name, scenario_run):
    result = scenario_run(FAIL_DIR / name)
    failures = evaluate(result.scenario, result.summary)
    assert failures, f"{name} passed the gate"
    assert any(re.search(CAUGHT[name], f) for f in failures), "\n".join(failures)
    assert result.summary["safe"] is False


@pytest.mark.parametrize("name", sorted(CAUGHT))
def test_cli_run_catches_built_to_fail_scenario(name, tmp_path):
    proc = _cli("run", str(FAIL_DIR / name), "--out", str(tmp_path / "out"))
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "verdict: UNSAFE" in proc.stdout
    assert re.search(CAUGHT[name], proc.stdout), proc.stdout
    summary = _summary(tmp_path / "out")
    assert summary["safe"] is False
    assert (tmp_path / "out" / "recording.rrd").is_file()


def test_cli_quiet_still_says_why(tmp_path):
    name = "spacing_below_safety.yaml"
    proc = _cli("run", str(FAIL_DIR / name), "--out", str(tmp_path), "--quiet", "--no-record")
    assert proc.returncode == 1
    assert proc.stdout == ""
    assert re.search(CAUGHT[name], proc.stderr), proc.stderr


def test_near_miss_is_a_miss_not_a_contact(scenario_run):
    summary = scenario_run(FAIL_DIR / "near_miss.yaml").summary
    assert summary["collisions"] == 0
    assert 0.0 < summary["min_distance_m"] < summary["safety_distance_m"]
    assert summary["min_distance_pair"] == [0, 1]


# ---------------------------------------------------------------- contact


def test_contact_is_reported_with_time_and_pair(scenario_run):
    result = scenario_run(FAIL_DIR / "collision_course.yaml")
    summary = result.summary
    contacts = [e for e in summary["events"] if e["kind"] == "contact"]
    assert summary["collisions"] == len(contacts) == 1
    (contact,) = contacts
    assert contact["drones"] == [0, 1]
    assert 0.0 < contact["time_s"] < result.scenario.duration
    # The drones are 1.2 m apart at t = 0 and closing: the contact is where they meet.
    k = int(np.argmin(np.abs(result.t - contact["time_s"])))
    assert result.pair_distance[k, 0] < 0.3
    message = f"contact between drone0 and drone1 at t = {contact['time_s']:.3f} s"
    assert any(message in f for f in evaluate(result.scenario, summary))


# ---------------------------------------------------------------- funnel breach: stop / continue


def test_funnel_breach_stops_the_run_with_time_drone_and_axis(scenario_run):
    result = scenario_run(FAIL_DIR / "funnel_breach.yaml")
    summary = result.summary
    assert result.scenario.controller.on_breach == "stop"
    assert summary["status"] == "stopped_on_breach"
    assert summary["partial"] is True
    assert summary["simulated_s"] < result.scenario.duration
    (breach,) = [e for e in summary["events"] if e["kind"] == "funnel_breach"]
    (drone,) = breach["drones"]
    assert breach["axis"] == "x"  # the push is along x only
    assert breach["value"] >= 1.0
    assert summary["simulated_s"] == pytest.approx(breach["time_s"], abs=0.011)
    assert f"drone{drone} axis x at t = {breach['time_s']:.3f} s" in summary["reason"]


def test_funnel_breach_with_on_breach_continue_flies_on(tmp_path):
    out = tmp_path / "out"
    path = str(FAIL_DIR / "funnel_breach.yaml")
    proc = _cli(
        "run", path, "--out", str(out), "--no-record", "--set", "controller.on_breach=continue"
    )
    assert proc.returncode == 1, proc.stdout + proc.stderr
    summary = _summary(out)
    assert summary["status"] == "completed"
    assert summary["simulated_s"] == pytest.approx(summary["duration_s"])
    breaches = [e for e in summary["events"] if e["kind"] == "funnel_breach"]
    assert breaches and all(e["axis"] == "x" for e in breaches)
    assert summary["funnel_breaches"] == len(breaches)
    assert re.search(CAUGHT["funnel_breach.yaml"], proc.stdout), proc.stdout


# ---------------------------------------------------------------- divergence


def test_diverging_run_exits_3_with_a_partial_summary_and_recording(tmp_path):
    out = tmp_path / "out"
    proc = _cli("run", str(FAIL_DIR / DIVERGING), "--out", str(out))
    assert proc.returncode == 3, proc.stdout + proc.stderr
    summary = _summary(out)
    assert summary["status"] == "diverged"
    assert summary["partial"] is True
    assert summary["safe"] is False
    assert re.fullmatch(rf"MuJoCo warning mjWARN_BADQACC \(simulation unstable\) at t = {T} s",
                        summary["reason"])  # fmt: skip
    assert [e["kind"] for e in summary["events"]] == ["diverged"]
    assert f"run diverged: {summary['reason']}" in proc.stdout
    recording = out / "recording.rrd"
    _verify_rrd(recording)
    status = _run_status_text(recording)
    assert "PARTIAL" in status and "diverged" in status
    assert sorted(p.name for p in out.iterdir()) == [
        "recording.rrd",
        "scenario.yaml",
        "summary.json",
    ]


def test_nan_inf_and_runaway_states_are_divergence():
    from ppfc_mj.world.plant import divergence_reason as _divergence

    data = mujoco.MjData(mujoco.MjModel.from_xml_string("<mujoco/>"))
    ok = np.zeros((2, 3))

    def state(position=ok, velocity=ok):
        return SimpleNamespace(
            position=position, velocity=velocity, rotation=np.tile(np.eye(3), (2, 1, 1))
        )

    assert _divergence(data, state()) == ("", ())
    assert _divergence(data, state(position=np.array([[0, 0, np.nan], [0, 0, 0]]))) == (
        "NaN or inf in the drone state",
        (0,),
    )
    assert _divergence(data, state(velocity=np.array([[0, 0, 0], [0, np.inf, 0]]))) == (
        "NaN or inf in the drone state",
        (1,),
    )
    assert "more than" in _divergence(data, state(position=np.full((2, 3), 2e4)))[0]


# ---------------------------------------------------------------- Ctrl-C


def test_sigint_leaves_a_valid_partial_recording(tmp_path):
    out = tmp_path / "out"
    # Long enough that Ctrl-C after 1 s lands inside the loop however fast the loop is.
    cmd = [sys.executable, "-m", "ppfc_mj.cli", "run", str(LONG), "--out", str(out)]
    cmd += ["--duration", "1200"]
    proc = subprocess.Popen(
        cmd,
        cwd=REPO,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # A child of a non-interactive shell may inherit SIGINT ignored; Ctrl-C is the default.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    watchdog = threading.Timer(600, proc.kill)
    watchdog.start()
    try:
        seen = ""
        while "simulating" not in seen:  # printed from inside the simulation loop
            line = proc.stderr.readline()
            assert line, f"the run ended before its loop started: {seen}"
            seen += line
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=600)
    finally:
        watchdog.cancel()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stdout + stderr
    summary = _summary(out)
    assert summary["status"] == "interrupted"
    assert summary["partial"] is True
    # Nothing unsafe happened before Ctrl-C: the verdict is unknown (null, docs/scenarios.md).
    assert summary["safe"] is None, f"interrupted, no violation yet, but safe = {summary['safe']}"
    assert summary["reason"].startswith("interrupted by the user at t = ")
    assert 0.0 < summary["simulated_s"] < summary["duration_s"]
    recording = out / "recording.rrd"
    _verify_rrd(recording)
    assert "PARTIAL" in _run_status_text(recording)
    assert sorted(p.name for p in out.iterdir()) == [
        "recording.rrd",
        "scenario.yaml",
        "summary.json",
    ]


def test_ctrl_c_while_writing_the_recording_leaves_no_half_file(tmp_path, monkeypatch, capsys):
    import ppfc_mj.record.writer

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(ppfc_mj.record.writer, "_log_all", interrupted)
    out = tmp_path / "out"
    path = FAIL_DIR / "spacing_below_safety.yaml"
    assert main(["run", str(path), "--out", str(out), "--quiet", "--duration", "0.2"]) == 130
    assert "interrupted while writing the outputs" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["scenario.yaml", "summary.json"]
    assert _summary(out)["status"] == "completed"


def test_an_interrupted_json_write_keeps_the_earlier_file(tmp_path, monkeypatch):
    target = tmp_path / "summary.json"
    write_json_atomic(target, {"run": 1, "nan": float("nan")})
    before = target.read_bytes()
    assert json.loads(before) == {"run": 1, "nan": None}  # JSON has no NaN: null

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", interrupted)  # the new file is complete, not yet renamed
    with pytest.raises(KeyboardInterrupt):
        write_json_atomic(target, {"run": 2})
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


# ---------------------------------------------------------------- never overwrite unless --force


def test_a_run_never_overwrites_an_earlier_run_unless_forced(tmp_path, capsys):
    out = tmp_path / "out"
    path = str(FAIL_DIR / "spacing_below_safety.yaml")
    base = ["run", path, "--out", str(out), "--quiet", "--set", "safety.distance=0.25"]
    assert main([*base, "--duration", "0.3"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert sorted(before) == ["recording.rrd", "scenario.yaml", "summary.json"]
    capsys.readouterr()

    assert main([*base, "--duration", "0.2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err  # one line
    assert "already holds an earlier run (summary.json, recording.rrd, scenario.yaml)" in err
    assert "--force" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # byte-identical

    assert main([*base, "--duration", "0.2", "--force"]) == 0
    assert _summary(out)["duration_s"] == 0.2
    assert (out / "recording.rrd").read_bytes() != before["recording.rrd"]

    # --force --no-record: the earlier recording must not stay beside the new summary.
    assert main([*base, "--duration", "0.1", "--force", "--no-record"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["scenario.yaml", "summary.json"]


def test_default_output_folder_never_reuses_an_earlier_run(tmp_path):
    assert default_out_dir(tmp_path, "paper-1") == tmp_path / "paper-1"
    (tmp_path / "paper-1").mkdir()
    assert default_out_dir(tmp_path, "paper-1") == tmp_path / "paper-1"  # empty: usable
    (tmp_path / "paper-1" / "summary.json").write_text("{}")
    assert default_out_dir(tmp_path, "paper-1") == tmp_path / "paper-1-2"


def test_a_contact_is_stamped_with_the_configuration_that_touches():
    """MuJoCo finds a step's contacts on the configuration *before* it integrates: a contact
    reported after the step from t to t + dt belongs to time t. Rebuilt from the logged poses
    (every step logged), the drones touch at the event's time and not one step earlier."""
    import mujoco

    from ppfc_mj import load_scenario, simulate
    from ppfc_mj.sim.parts import make_scene

    s = load_scenario(FAIL_DIR / "collision_course.yaml", ["logging.rate=1000", "duration=1.0"])
    result = simulate(s, progress=False)
    contact = next(e for e in result.events if e.kind == "contact")
    k = int(round(contact.time_s / s.physics.timestep))
    assert result.t[k] == pytest.approx(contact.time_s)
    scene = make_scene(result.spec)

    def touching(row: int) -> bool:
        scene.reset()
        qpos = scene.data.qpos.reshape(result.n_drones, 7)
        qpos[:, :3], qpos[:, 3:] = result.position[row], result.quat_wxyz[row]
        mujoco.mj_forward(scene.model, scene.data)
        drones = scene.geom_drone[scene.data.contact.geom[: scene.data.ncon]]
        return bool(((drones >= 0).all(axis=1) & (drones[:, 0] != drones[:, 1])).any())

    assert touching(k), f"no contact in the configuration at the event's time {contact.time_s}"
    assert not touching(k - 1)


def test_a_drone_pitched_to_the_euler_singularity_ends_the_run_by_name(tmp_path):
    """Rotors in [0, 6] N against a 2 N m pitch torque: the drone tumbles. Near 90 deg of pitch
    its Euler angles are singular; both backends end the run there as diverged, naming the drone
    and the time, instead of flying on with wrenches of 1e7 (what happened before)."""
    from ppfc_mj import load_scenario, simulate
    from ppfc_mj.world.plant import SINGULAR_PITCH_DEG

    data = {
        "name": "tumble",
        "duration": 3.0,
        "platform": {"inertia": [0.0075, 0.0075, 0.013], "thrust_min": 0.0, "thrust_max": 6.0},
        "truth": {"force": [], "torque": [
            {"amplitude": [0.0, 2.0, 0.0], "frequency": 0.0, "phase": 1.5707963}]},
        "reference": {"path": {"kind": "hover", "position": [0, 0, 5]},
                      "yaw": {"kind": "constant", "value": 0.0}},
        "drones": [{"position": [0, 0, 5]}, {"position": [-1, 0, 5], "offset": [-1, 0, 0]}],
        "topology": {"pinning": [1, 1]},
        "controller": {"on_breach": "continue"},
    }  # fmt: skip
    path = tmp_path / "tumble.yaml"
    path.write_text(json.dumps(data), encoding="utf-8")
    runs = {b: simulate(load_scenario(path, [f"controller.backend={b}"]), progress=False)
            for b in ("numpy", "numba")}  # fmt: skip
    for r in runs.values():
        assert r.status == "diverged", r.status
        assert re.fullmatch(
            rf"drone\d pitched to \d+\.\d deg, where its Euler angles are singular .* at t = {T} s",
            r.reason,
        ), r.reason
        event = r.events[-1]
        assert event.kind == "diverged" and event.drones == (0, 1) and 0.1 < event.time_s < 0.5
        pitch = np.degrees(np.abs(r.euler[-1, 0, 1]))
        assert pitch < SINGULAR_PITCH_DEG + 5 and np.isfinite(r.wrench).all()
    assert runs["numpy"].reason == runs["numba"].reason
