"""``ppfc-mj tune``: a tiny tune killed with SIGKILL mid-study and resumed (no trial counted
twice, every file written, the tuned files runnable), the same seed giving the same trials, and
bad tune files refused in one line naming the key.

Real MuJoCo runs, kept short: paper_safe.yaml for 1 s, 2 tuning and 2 held-out samples, 3 trials,
the serial executor (one worker: the rows, and so the trials, in a fixed order).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ppfc_mj import load_scenario
from ppfc_mj.cli import main
from ppfc_mj.compare.runs import plan_comparison
from ppfc_mj.tune.run import JOURNAL, TUNE_JSON, run_tune
from ppfc_mj.tune.spec import read_tune
from ppfc_mj.tune.study import KILL_ENV

ROOT = Path(__file__).resolve().parents[1]
PAPER_SAFE = ROOT / "scenarios" / "paper_safe.yaml"


def _tune_file(folder: Path, controllers: str = "[ppfc, pid]", extra: str = "") -> Path:
    base = os.path.relpath(PAPER_SAFE, folder)
    path = folder / "tiny.yaml"
    path.write_text(
        f"name: tiny\nsweep:\n  base: {base}\n  samples: 2\n  seed: 7\n  duration: 1.0\n"
        "  vary:\n    drones[1].position: {jitter: 0.05}\n"
        "    truth.force[0].amplitude: {uniform: [0.0, 0.3]}\n"
        f"controllers: {controllers}\ntrials: 3\ntest: {{samples: 2}}\n"
        f"sampler: {{seed: 3, startup_trials: 2}}\n{extra}"
    )
    return path


def _trials(out: Path, tune_name: str, kind: str):
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    storage = JournalStorage(JournalFileBackend(str(out / JOURNAL)))
    return optuna.load_study(study_name=f"{tune_name}:{kind}", storage=storage).trials


def test_a_killed_tune_resumes_where_it_stopped(tmp_path, capsys):
    path, out = _tune_file(tmp_path), tmp_path / "out"
    env = {**os.environ, KILL_ENV: "4", "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "ppfc_mj.cli", "tune", str(path), "--out", str(out),
           "--executor", "serial", "--quiet"]  # fmt: skip
    killed = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert killed.returncode == -9, killed.stderr
    # Rounds ask ppfc then pid: 2 complete trials each, ppfc's third asked when it died.
    states = [t.state.name for t in _trials(out, "tiny", "ppfc")]
    assert states == ["COMPLETE", "COMPLETE", "RUNNING"]
    assert not (out / TUNE_JSON).exists()
    assert main(["tune", str(path), "--out", str(out), "--executor", "serial"]) == 2
    assert "holds an earlier tune" in capsys.readouterr().err

    assert main(["tune", str(path), "--out", str(out), "--executor", "serial", "--resume"]) == 0
    table = capsys.readouterr().out
    ppfc = _trials(out, "tiny", "ppfc")
    assert [t.state.name for t in ppfc] == ["COMPLETE", "COMPLETE", "FAIL", "COMPLETE"]
    assert [t.state.name for t in _trials(out, "tiny", "pid")] == ["COMPLETE"] * 3
    assert ppfc[3].params != ppfc[0].params  # re-seeded on resume: not the first point again
    report = json.loads((out / TUNE_JSON).read_text())
    assert report["status"] == "completed" and report["test_samples"] == [2, 3]
    for kind in ("ppfc", "pid"):
        entry = report["controllers"][kind]
        assert entry["trials_complete"] == 3  # the equal budget, the killed trial not counted
        assert {entry["test"]["tuned"]["samples"], entry["test"]["untuned"]["samples"]} == {2}
        assert entry["untuned_tuning"]["samples"] == 2
        assert kind in table
        scenario = load_scenario(out / f"tuned_{kind}.yaml")  # runnable as it is
        assert scenario.controller.kind == kind and scenario.duration == 40.0
        for key, value in entry["chosen"]["overrides"].items():
            node = scenario.model_dump(mode="json")
            for step in key.split("."):
                node = node[step]
            assert node == pytest.approx(value)
    assert report["controllers"]["ppfc"]["trials_failed"] == 1
    # compare --tuned: every tuned file's controller block, as it is
    comparison = plan_comparison(out / "tuned_pid.yaml", tuned=out, duration=0.1)
    assert [r.kind for r in comparison.runs] == ["ppfc", "pid"]
    for run in comparison.runs:
        tuned = load_scenario(out / f"tuned_{run.kind}.yaml").controller
        assert run.spec.scenario.controller.model_dump(exclude={"on_breach"}) == tuned.model_dump(
            exclude={"on_breach"}
        )
    for name in ("tune.png", "tune.html"):
        assert (out / name).stat().st_size > 1000


def test_the_same_seed_on_one_worker_gives_the_same_trials(tmp_path):
    """Twice the same seed on one worker: in this process, then in a one-worker local pool
    (kept open for the whole tune): the same trials, the same pick, the same test."""
    path = _tune_file(tmp_path, controllers="[pid]")
    reports = []
    for run, executor in (("a", "serial"), ("b", "local")):
        run_tune(read_tune(path), tmp_path / run, executor=executor, workers=1, plots=False)
        reports.append(json.loads((tmp_path / run / TUNE_JSON).read_text())["controllers"]["pid"])
    a, b = reports
    assert a["chosen"] == b["chosen"] and a["history"] == b["history"]
    assert a["test"] == b["test"]
    params = [t.params for t in _trials(tmp_path / "a", "tiny", "pid")]
    assert len({json.dumps(p, sort_keys=True) for p in params}) == 3  # three different points


@pytest.mark.parametrize(
    "extra, where",
    [
        (
            "space:\n  pid:\n    controller.pid.kpp: {low: 1, high: 2}\n",
            "space.pid.controller.pid.kpp",
        ),
        (
            "space:\n  pid:\n    controller.pid.kp: {low: 2, high: 2}\n",
            "space.pid.controller.pid.kp",
        ),
        (
            "space:\n  pid:\n    controller.pid.kd: {low: [1, 1, 3], high: [2, 2, 2]}\n",
            "space.pid.controller.pid.kd",
        ),
        (
            "space:\n  pid:\n    controller.pid.ki: {low: 0, high: 1, log: true}\n",
            "space.pid.controller.pid.ki",
        ),
        ("objective: {minimize: [rms_position_stead_m]}\n", "objective.minimize[0]"),
    ],
    ids=["unknown-key", "empty-range", "low-above-high", "log-through-0", "objective-key"],
)
def test_a_bad_tune_file_is_refused_naming_the_key(tmp_path, capsys, extra, where):
    path = _tune_file(tmp_path, controllers="[pid]", extra=extra)
    out = tmp_path / "out"
    assert main(["tune", str(path), "--out", str(out), "--executor", "serial"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and where in err and str(path) in err, err
    assert not out.exists()
