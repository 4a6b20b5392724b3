"""The formation-safety benchmark (``ppfc-mj benchmark``): the suite's digest tied to its version,
every task's base valid, ``--quick`` writing every file, ``--resume`` after a SIGKILL without a
row twice, a task's sweep reproducible, a controller of one's own, and bad input."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from ppfc_mj.benchmark.run import Options, task_sweep
from ppfc_mj.benchmark.suite import DIGESTS, read_suite, suite_digest
from ppfc_mj.sweep.run import run_sweep
from ppfc_mj.sweep.runner import KILL_HOOK, WALL_COLUMNS

ROOT = Path(__file__).resolve().parents[1]
FILES = ("benchmark.json", "leaderboard.md", "leaderboard.html", "leaderboard.png",
         "runs.parquet")  # fmt: skip


def _cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    full = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "examples")]),
            **(env or {})}  # fmt: skip
    return subprocess.run([sys.executable, "-m", "ppfc_mj.cli", "benchmark", *args],
                          capture_output=True, text=True, env=full, timeout=600)  # fmt: skip


def test_the_suite_digest_is_its_versions():
    """A changed task (or a scenario a task flies) changes the digest: bump the version and
    register its digest in ppfc_mj/benchmark/suite.py (DIGESTS)."""
    suite = read_suite()
    assert suite.digest == DIGESTS[suite.name][suite.version], (
        f"suite {suite.name} version {suite.version} changed (digest {suite.digest}): bump "
        "its version and add the digest to DIGESTS"
    )
    paper = suite.config.tasks["paper"]
    tasks = {**suite.config.tasks, "paper": paper.model_copy(update={"samples": paper.samples + 1})}
    changed = suite.config.model_copy(update={"tasks": tasks})
    assert suite_digest(changed, suite.bases) != suite.digest


def test_every_task_base_validates_and_the_filter_refuses_only_with_a_reason(tmp_path):
    """Each task's sweep (its base with its keys, every vary key's extreme values) builds
    without the filter; with it (one task of realistic rotors in the paper's 0.4 m line), a
    base is refused by the filter's rule with the reason: the closest pair, what it needs."""
    from ppfc_mj.errors import ScenarioError

    suite = read_suite()
    assert 10 <= len(suite.config.tasks) <= 12
    opts = Options(controllers=("ppfc",))
    for tid in suite.config.tasks:
        sweep = task_sweep(suite, tid, "none", opts, tmp_path / tid)
        assert sweep.config.samples == suite.config.tasks[tid].samples
    with pytest.raises(ScenarioError) as info:
        task_sweep(suite, "wind", "cbf", opts, tmp_path / "wind-cbf")
    assert info.value.key_path == "safety_filter" and "engagement gap" in info.value.reason
    seeds = [t.seed for t in suite.config.tasks.values()]
    assert len(set(seeds)) == len(seeds)


def test_quick_writes_every_file_and_resume_after_sigkill_repeats_no_row(tmp_path):
    """``--quick`` with the filter (the tasks it refuses recorded so) killed (SIGKILL) on its
    first task's second sample, then ``--resume``: every file written, every (task, filter,
    sample, controller) once and none an error, the suite's identity and the machine in
    benchmark.json, every task in the leaderboard, the score its written rule."""
    out = tmp_path / "bench"
    args = ("--quick", "--controllers", "ppfc", "pid", "--filter", "cbf", "--executor",
            "serial", "--no-plots", "-o", str(out))  # fmt: skip
    killed = _cli(*args, env={KILL_HOOK: "1"})
    assert killed.returncode == -signal.SIGKILL, killed.stderr[-2000:]
    again = _cli(*args)
    assert again.returncode == 2 and "--resume" in again.stderr  # never overwrites silently
    done = _cli(*args[:-3], "-o", str(out), "--resume")  # with the picture this time
    assert done.returncode == 0, done.stderr[-3000:]
    for name in FILES:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    data = json.loads((out / "benchmark.json").read_text())
    suite = read_suite()
    assert (data["suite"], data["version"], data["digest"]) == (suite.name, suite.version,
                                                                suite.digest)  # fmt: skip
    assert data["status"] == "completed" and data["quick"] and data["cpu"]["cores"]
    assert data["versions"]["mujoco"] and data["ppfc_mj_version"]
    table = pq.read_table(out / "runs.parquet").to_pylist()
    keys = [(r["task"], r["filter"], r["sample"], r["controller"]) for r in table]
    assert len(keys) == len(set(keys))
    flown = [(t, f) for t, e in data["tasks"].items() for f, v in e["filters"].items()
             if v["status"] != "refused"]  # fmt: skip
    assert len(keys) == 2 * 2 * len(flown) and 0 < len(flown) < len(suite.config.tasks)
    assert not [r for r in table if r["verdict"] in ("error", "timeout")]
    first = next(iter(suite.config.tasks))
    assert data["tasks"][first]["filters"]["cbf"]["resumed_rows"] == 2  # sample 0, both kept
    refused = data["tasks"]["wind"]["filters"]["cbf"]
    assert refused["status"] == "refused" and "engagement gap" in refused["reason"]
    board = (out / "leaderboard.md").read_text()
    for tid, task in suite.config.tasks.items():
        assert f"`{tid}`" in board and task.title in board
    assert {(r["controller"], r["filter"]) for r in data["overall"]} == {
        (c, "cbf") for c in ("ppfc", "pid")
    }
    for r in data["overall"]:  # the written rule: the mean of the tasks' safe fractions
        fr = [e["filters"][r["filter"]]["controllers"][r["controller"]].get("safe_fraction")
              for e in data["tasks"].values()]  # fmt: skip
        assert r["score"] == pytest.approx(sum(x or 0.0 for x in fr) / len(fr))
    assert "<table>" in (out / "leaderboard.html").read_text()


def test_a_task_sweep_gives_the_same_rows_twice_on_one_worker(tmp_path):
    suite = read_suite()
    opts = Options(controllers=("ppfc",), quick=True)
    rows = []
    for k in range(2):
        sweep = task_sweep(suite, "paper", "none", opts, tmp_path / f"t{k}")
        o = run_sweep(sweep, tmp_path / f"t{k}", executor="serial", plots=False)
        rows.append([{c: v for c, v in r.items() if c not in WALL_COLUMNS} for r in o.rows])
    assert rows[0] == rows[1] and len(rows[0]) == 2


def test_a_controller_of_ones_own_flies_a_suite_of_ones_own(tmp_path):
    """``--controllers ppfc my_controller:FormationPD`` on a one-task suite file."""
    suite = tmp_path / "mine.yaml"
    suite.write_text(
        "name: mine\nversion: '0'\ntasks:\n  paper:\n    title: Paper\n    tests: the paper\n"
        f"    why: a test\n    base: {ROOT / 'scenarios' / 'paper_safe.yaml'}\n"
        "    samples: 1\n    seed: 5\n    duration: 0.3\n"
    )
    out = tmp_path / "o"
    proc = _cli(str(suite), "--controllers", "ppfc", "my_controller:FormationPD", "--filter",
                "none", "--executor", "serial", "--no-plots", "--quiet",
                "-o", str(out))  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    data = json.loads((out / "benchmark.json").read_text())
    rows = data["tasks"]["paper"]["filters"]["none"]["controllers"]
    assert rows["my_controller:FormationPD"]["runs"] == 1 and rows["ppfc"]["runs"] == 1
    assert "my_controller:FormationPD" in proc.stdout


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (("--controllers", "nope"), "controllers[0]"),
        (("--set", "funnel.rho9=1"), "funnel.rho9"),
        (("--controllers", "ppfc", "ppfc"), "named twice"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, says):
    proc = _cli("--quick", "--executor", "serial", "-o", str(tmp_path / "x"), *args)
    assert proc.returncode == 2 and says in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


def test_tuned_gains_reach_their_controller_only_and_tune_seeds_stay_apart(tmp_path):
    """``--tuned DIR``: the controller mapping of ``DIR/tuned_<kind>.yaml`` is set on the
    task's scenario of that controller (not the others'); a file whose seed is a task's is
    refused."""
    from ppfc_mj.benchmark.run import _with_tuned, tuned_sets
    from ppfc_mj.errors import ScenarioError
    from ppfc_mj.sweep.spec import Item, scenario_of

    (tmp_path / "tuned_ppfc.yaml").write_text(
        "seed: 99\ncontroller: {kind: ppfc, kp1: [3, 3, 1.5], on_breach: stop}\n"
    )
    suite = read_suite()
    sets = tuned_sets(tmp_path, ("ppfc", "pid"), {28001})
    assert sets == {"ppfc": (("controller.kp1", [3, 3, 1.5]),)}
    sweep = task_sweep(suite, "paper", "none", Options(controllers=("ppfc", "pid")), tmp_path / "t")
    before = sweep.fingerprint
    sweep = _with_tuned(sweep, sets)
    tuned = scenario_of(sweep.plan, Item(0, "ppfc", 0, ())).controller
    plain = scenario_of(sweep.plan, Item(0, "pid", 0, ())).controller
    assert list(tuned.kp1) == [3, 3, 1.5] and tuned.on_breach == "continue"
    assert list(plain.kp1) != [3, 3, 1.5] and sweep.fingerprint != before
    (tmp_path / "tuned_pid.yaml").write_text("seed: 28001\ncontroller: {kind: pid}\n")
    with pytest.raises(ScenarioError, match="seed of the suite's tasks"):
        tuned_sets(tmp_path, ("ppfc", "pid"), {28001})
