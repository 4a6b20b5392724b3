"""``ppfc-mj bench``: rows printed once, targets that say what they measure, an honest exit status
(0 = measured; 1 only with ``--check`` and a missed target), no file unless ``-o/--out``.

The measurements are replaced by fixed numbers except in one short real run.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from ppfc_mj import bench
from ppfc_mj.bench import measure as measured

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def fake(monkeypatch, tmp_path):
    """Measurements with fixed numbers; ``overhead`` is the recording's share everywhere."""
    state = {"overhead": 0.48, "ratio": 2.0}
    monkeypatch.chdir(tmp_path)

    def measure(scenario, steps, repeat, also=None):
        closed = 10.0
        n_steps = round(scenario.duration / 0.001)
        out = (
            closed / state["ratio"],
            closed,
            closed * (1 + state["overhead"]),
            SimpleNamespace(status="completed", steps=n_steps),
        )
        return out if also is None else (*out, 1.1 * closed / state["ratio"])  # callback engine

    monkeypatch.setattr(measured, "_measure", measure)
    monkeypatch.setattr(measured, "_end_to_end", lambda path, repeat, overrides=(): {
        "scenario": str(path), "wall_s": 2.0, "first_wall_s": 2.1, "exit_code": 1})  # fmt: skip
    monkeypatch.setattr(
        measured,
        "_kernel_compile_s",
        lambda path, overrides=(): {"cold_s": 1.0, "warm_s": 0.1},
    )
    return state


def bench_main(capsys, *args: str) -> tuple[int, str]:
    code = bench.main(["--drones", "4", "--repeat", "1", *args])
    return code, capsys.readouterr().out


def test_rows_are_printed_once(fake, capsys):
    code, out = bench_main(capsys, "--routes", "actuators", "wrench")
    assert code == 0
    assert out.count(bench._HEADER) == 1
    for route in ("actuators", "wrench"):  # a row per engine
        for engine in ("python", "callback"):
            start = f"   4 {route:<9} {engine:<8}"
            assert sum(line.startswith(start) for line in out.splitlines()) == 1
    assert "callback engine (ppfc) / bare mj_step time per step, 4 drones, wrench: 1.10x" in out


def test_a_missed_target_names_what_it_measures_and_exits_0(fake, capsys):
    code, out = bench_main(capsys, "--routes", "wrench")
    assert code == 0
    line = next(x for x in out.splitlines() if "recording overhead" in x)
    assert line.strip() == (
        "recording overhead on paper.yaml (40000 steps): write_recording() time / simulate() "
        "time: +48.0 % (target <= +20 %): MISSED"
    )
    ratio = next(x for x in out.splitlines() if "4 drones, wrench route" in x)
    assert ratio.strip().endswith(": 2.00x (target <= 2.5x): met")
    assert "exit 0: a measurement, not a gate (1 target(s) missed" in out


def test_check_exits_1_on_a_missed_target_and_0_when_all_are_met(fake, capsys):
    code, out = bench_main(capsys, "--routes", "wrench", "--check")
    assert code == 1 and "--check: 1 target(s) missed: recording_overhead_paper; exit 1" in out
    fake["overhead"] = 0.1
    code, out = bench_main(capsys, "--routes", "wrench", "--check")
    assert code == 0 and "--check: every measured target met" in out


def test_quick_leaves_the_recording_target_unmeasured(fake, capsys):
    """The rows' short runs are not the target's measurement (paper.yaml's 40 s run)."""
    code, out = bench_main(capsys, "--routes", "wrench", "--quick", "--check")
    assert code == 0
    assert "recording overhead and paper.yaml end to end: not measured (--quick)" in out
    assert "MISSED" not in out


def test_nothing_is_written_unless_out_is_given(fake, capsys, tmp_path):
    bench_main(capsys, "--routes", "wrench", "--quick")
    assert list(tmp_path.iterdir()) == []
    target = tmp_path / "sub" / "speed.json"
    bench_main(capsys, "--routes", "wrench", "-o", str(target))
    report = json.loads(target.read_text())
    t = report["targets"]["recording_overhead_paper"]
    assert (t["value"], t["target"], t["met"]) == (0.48, 0.2, False)
    assert t["measures"].startswith("recording overhead on paper.yaml")
    assert [p.name for p in tmp_path.iterdir()] == ["sub"]


def test_help_says_what_is_measured_and_the_exit_status():
    proc = subprocess.run(
        [sys.executable, "-m", "ppfc_mj.cli", "bench", "--help"],
        env={**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "200"},
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    for words in ("--check", "-o FILE, --out FILE, --json FILE", "nothing is written",
                  "Exit status: 0", "not a gate", "paper.yaml (40 s)", "--quick"):  # fmt: skip
        assert words in proc.stdout, words


def test_the_controller_is_named_in_the_rows_the_targets_and_the_json(
    fake, capsys, tmp_path, monkeypatch
):
    monkeypatch.syspath_prepend(str(ROOT / "examples"))
    target = tmp_path / "speed.json"
    kind = "my_controller:FormationPD"
    code, out = bench_main(capsys, "--routes", "wrench", "--controller", kind,
                           "--backend", "numpy", "--out", str(target))  # fmt: skip
    assert code == 0
    assert f"closed loop: controller {kind}, backend numpy" in out
    assert f"closed-loop ({kind}) / bare mj_step time per step, 4 drones, wrench route" in out
    report = json.loads(target.read_text())
    assert report["controller"] == kind and report["backend"] == "numpy"
    assert [(r["controller"], r["ratio"]) for r in report["rows"]] == [(kind, 2.0)]


def test_a_bad_controller_is_one_line_and_exit_2(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "ppfc_mj.cli", "bench", "--controller", "ppcf", "--quick"],
        env={**os.environ, "PYTHONPATH": str(ROOT)}, cwd=tmp_path,
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "did you mean 'ppfc'?" in proc.stderr


def test_a_short_real_run(monkeypatch, tmp_path, capsys):
    monkeypatch.chdir(tmp_path)
    real, seen = measured._measure, []

    def keep(*args, **kwargs):  # the real measurement; its unrounded times kept for the check
        out = real(*args, **kwargs)
        seen.append(out)
        return out

    monkeypatch.setattr(measured, "_measure", keep)
    code = bench.main(
        ["--drones", "4", "--routes", "wrench", "--steps", "300", "--repeat", "1", "--quick",
         "--controller", "ppfc"]
    )  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0
    assert "closed loop: controller ppfc, backend numba" in out
    ((bare, closed, _, _, callback),) = seen
    for engine, loop in (("python", closed), ("callback", callback)):
        row = next(line for line in out.splitlines() if line.startswith(f"   4 wrench    {engine}"))
        # Only consistency, and exact: the printed values are the measured ones, rounded as the
        # row rounds them. Nothing is recomputed from the rounded times printed beside the ratio
        # (6.3 / 2.2 is not 2.93), and on a shared 2-core machine a timing can go either way.
        printed = [f"{round(bare, 2):.1f}", f"{round(loop, 2):.1f}", f"{round(loop / bare, 3):.2f}"]
        assert row.split()[3:6] == printed
        assert bare > 0 and loop > 0
    assert list(tmp_path.iterdir()) == []


def test_duration_sets_the_steps_of_every_row_and_set_reaches_every_run(fake, capsys, tmp_path):
    target = tmp_path / "speed.json"
    code, _ = bench_main(capsys, "--routes", "wrench", "--quick", "--duration", "0.25",
                         "--set", "funnel.rho0=3", "-o", str(target))  # fmt: skip
    assert code == 0
    rows = json.loads(target.read_text())["rows"]
    assert rows and all(r["steps"] == 250 for r in rows)
    code, _ = bench_main(capsys, "--routes", "wrench", "--quick", "--steps", "300",
                         "--duration", "0.25", "-o", str(target), "--force")  # fmt: skip
    assert {r["steps"] for r in json.loads(target.read_text())["rows"]} == {300}


def test_the_estimator_row_and_its_target(monkeypatch, tmp_path, capsys):
    """``--estimator ekf``: a real short run of the numpy loop with the compiled filter, its
    numpy twin and neither, the ratios, and the target at 4 drones, naming what it measures."""
    monkeypatch.chdir(tmp_path)
    args = ["--drones", "4", "--routes", "wrench", "--steps", "100", "--repeat", "1", "--quick"]
    code = bench.main([*args, "--backend", "numpy", "--estimator", "ekf", "-o", "b.json"])
    out = capsys.readouterr().out
    assert code == 0
    row = json.loads((tmp_path / "b.json").read_text())["rows"][0]
    assert row["estimator"] == "ekf" and row["estimator_us"] > 0 and row["estimator_base_us"] > 0
    assert row["estimator_ratio"] == pytest.approx(
        row["estimator_us"] / row["estimator_base_us"], rel=1e-2
    )
    assert row["estimator_numpy_ratio"] == pytest.approx(
        row["estimator_numpy_us"] / row["estimator_base_us"], rel=1e-2
    )
    assert "estimator.kind ekf (compiled) / without it (numpy loop), 4 drones" in out


def test_profile_splits_a_real_step_into_its_parts(monkeypatch, tmp_path, capsys):
    """``--profile``: a real profiled run on the callback engine; every kernel part and the PPF
    step's own parts are counted, the parts add up to the profiled wall time per step (within
    the chunks' Python), the controller's parts to at most its compute and commit."""
    from ppfc_mj.bench.profile import format_profile
    from ppfc_mj.control.ppfc.compiled import PARTS
    from ppfc_mj.sim.kernel import PROFILE_PARTS

    monkeypatch.chdir(tmp_path)
    code = bench.main(["--profile", "--drones", "4", "--routes", "actuators", "--steps", "2000",
                       "-o", "p.json"])  # fmt: skip
    assert code == 0
    row = json.loads((tmp_path / "p.json").read_text())["profile"][0]
    parts, sub = row["parts_us"], row["controller_parts_us"]
    assert list(parts) == list(PROFILE_PARTS) and list(sub) == list(PARTS)
    assert all(v > 0 for k, v in parts.items() if k != "rotor state")  # actuators: no rotor state
    assert all(v > 0 for v in sub.values())
    total = sum(parts.values())
    assert 0.7 * row["profiled_us"] < total <= 1.02 * row["profiled_us"], (total, row)
    computed = sum(v for k, v in sub.items() if k.startswith("compute"))
    committed = sum(v for k, v in sub.items() if k.startswith("commit"))
    assert computed <= parts["controller compute"] * 1.001
    assert committed <= parts["applied wrench and commit"] * 1.001
    out = capsys.readouterr().out
    assert format_profile(row) in out and "between kernel calls" in out
    floor = row["floor"]  # the laws' elementary functions, and what the target leaves
    assert floor["functions"]["exp"]["per_step"] > 0 and floor["floor_us"] > 0
    assert floor["floor_us"] == pytest.approx(sum(f["us"] for f in floor["functions"].values()))
    assert row["target"] == bench.TARGETS["callback_ratio_n4"]
    assert row["bare_compiled_us"] > 0 and row["bare_flight_us"] > 0
    assert "the target 1.3x bare leaves" in out and "evaluations a step" in out


def test_the_floor_counts_every_evaluation_of_a_law_and_restores_numpy():
    """The networks' Gaussians are ``2 J n`` exponentials a step (two networks of ``J`` nodes on
    each of ``n`` drones; once the drones move, no two of them coincide): switching the networks
    off removes exactly those. At rest (step 0) the Gaussians of centres ``c`` and ``-c`` are
    equal, and both networks' (span / width 2 each) the same five values: five a drone. A sine
    and a cosine of one angle count once, as ``sincos``. The counts are per step; numpy's
    functions are numpy's again afterwards."""
    import numpy as np

    from ppfc_mj.bench.floor import elementary_counts, elementary_ns

    exp = np.exp
    n, nodes = 4, 9

    def exps(steps, start, *sets):
        scenario = measured.formation_scenario(n, "actuators", 400, "numba", overrides=sets)
        return elementary_counts(scenario, steps, start)["exp"]

    on, off = exps(150, 50), exps(150, 50, "controller.network.enabled=false")
    assert on - off == 2 * nodes * n
    assert exps(250, 50) == on
    assert exps(1, 0) - exps(1, 0, "controller.network.enabled=false") == 5 * n
    scenario = measured.formation_scenario(n, "actuators", 400, "numba")
    trig = elementary_counts(scenario, 150, 50)  # the Euler angles' sines go with their cosines
    assert trig["sincos"] >= 2 * n and trig.get("sin", 0) < trig["sincos"]
    assert np.exp is exp
    ns = elementary_ns(["exp", "arctan2"], size=256, repeats=4, rounds=2)
    assert all(0 < v < 1e3 for v in ns.values())


def test_profiling_changes_no_result():
    """A profiled run on the callback engine (the profiled kernel, counting) equals the
    unprofiled one (the plain kernel) bit for bit."""
    import numpy as np

    from ppfc_mj.api import build_checked
    from ppfc_mj.sim.callback import World, installed
    from ppfc_mj.sim.kernel import Field

    scenario = measured.formation_scenario(4, "wrench", 400, "numba", engine="callback")
    series = []
    for on in (0.0, 1.0):
        world = World(build_checked(scenario), profiled=bool(on))
        world.backend.buffers.fv(Field.PROFILE)[0] = on
        world.backend.controller_buffers.fv(type(world.parts.controller).compiled().profile)[0] = on
        with installed():
            world.fly()
        series.append(world.result(0.0).series)
    for name in series[0]:
        np.testing.assert_array_equal(series[1][name], series[0][name], err_msg=name)


def test_the_batch_row_against_the_bare_limit(monkeypatch, tmp_path, capsys):
    """``--batch 2``: a real run_batch of two short paper_safe worlds on two threads; the rate
    is world-steps over wall time, its fraction of two cores' bare compiled ``mj_step``."""
    monkeypatch.chdir(tmp_path)
    args = ["--drones", "4", "--routes", "wrench", "--steps", "100", "--repeat", "1", "--quick",
            "--batch", "2", "--duration", "0.2", "--workers", "2", "-o", "b.json"]  # fmt: skip
    assert bench.main(args) == 0
    b = json.loads((tmp_path / "b.json").read_text())["batch"][0]
    assert b["worlds"] == 2 and b["threads"] == 2 and b["world_steps"] == 2 * 200
    assert b["world_steps_per_s"] == pytest.approx(b["world_steps"] / b["wall_s"], rel=0.01)
    limit = 2 * 1e6 / b["bare_compiled_us"]
    assert b["bare_limit_world_steps_per_s"] == pytest.approx(limit, rel=0.01)
    assert b["fraction_of_limit"] == pytest.approx(b["world_steps_per_s"] / limit, rel=0.01)
    assert 0 < b["one_world"]["python_share"] < 1
    assert "of the bare limit" in capsys.readouterr().out
