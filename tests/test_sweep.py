"""``ppfc-mj sweep``: sampling, bad input, the outputs, a killed worker, Ctrl-C and --resume, the
same rows from the local pool and from Ray.

Real MuJoCo runs, kept short: the paper's four drones for 1 s, 3 samples x 2 controllers (one
local-pool sweep shared by several tests). The Ray test needs a loopback-only network namespace
(``unshare -n``, then ``ip link set lo up``: how ``.ci/run`` runs pytest); elsewhere it is skipped,
since a local Ray binds the machine's own address.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from ppfc_mj import ScenarioError, load_scenario, simulate
from ppfc_mj.cli import main
from ppfc_mj.outputs import OutputError
from ppfc_mj.sweep import read_sweep, run_sweep
from ppfc_mj.sweep.aggregate import wilson
from ppfc_mj.sweep.ray_executor import loopback_only
from ppfc_mj.sweep.run import SWEEP_JSON
from ppfc_mj.sweep.runner import (
    ATTEMPTS,
    KILL_HOOK,
    LOST_STATUSES,
    VERDICTS,
    WALL_COLUMNS,
    verdict_class,
)
from ppfc_mj.sweep.spec import sample_stream

ROOT = Path(__file__).resolve().parents[1]
PAPER_SAFE = ROOT / "scenarios" / "paper_safe.yaml"
VARY = """\
vary:
  funnel.rho0: {uniform: [2.6, 3.2]}
  truth.force[0].amplitude: {normal: [0.1, 0.03]}
  drones[1].position: {jitter: 0.1}
  sensors.velocity_noise: {choice: [0.0, 0.01, 0.03]}
  controller.kp2: {grid: [[10, 1, 0.4], [10, 2, 1]]}
"""


def _sweep_file(folder: Path, name: str = "small", samples: int = 3, duration: float = 1.0,
                controllers: str = "[ppfc, pid]", vary: str = VARY,
                extra: str = "") -> Path:  # fmt: skip
    """A sweep file in ``folder`` whose base is paper_safe.yaml, named relative to it."""
    base = os.path.relpath(PAPER_SAFE, folder)
    path = folder / f"{name}.yaml"
    path.write_text(f"base: {base}\nsamples: {samples}\nseed: 7\nduration: {duration}\n"
                    f"controllers: {controllers}\n{extra}{vary}")  # fmt: skip
    return path


def _rows(out: Path) -> list[dict]:
    return pq.read_table(out / "runs.parquet").to_pylist()


def _without_wall(rows: list[dict], also: tuple[str, ...] = ()) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in (*WALL_COLUMNS, *also)} for r in rows]


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    """The small sweep on the local pool (2 workers): (sweep file, output folder, outcome)."""
    folder = tmp_path_factory.mktemp("sweep")
    path = _sweep_file(folder)
    outcome = run_sweep(path, folder / "out", workers=2)
    return path, folder / "out", outcome


def test_sample_k_gets_child_k_whatever_the_sample_count(tmp_path):
    for k in (0, 3):
        child = np.random.SeedSequence(7).spawn(5)[k]
        assert (sample_stream(7, k).generate_state(4) == child.generate_state(4)).all()
    few = read_sweep(_sweep_file(tmp_path, "few", samples=4))
    many = read_sweep(_sweep_file(tmp_path, "many", samples=40))
    assert few.items() == many.items()[: len(few.items())]
    base = np.array(few.plan.base_data["drones"][1]["position"])
    grids = []
    for item in many.items()[::2]:  # every sample once (ppfc's items)
        v = dict(item.values)
        assert 2.6 <= v["funnel.rho0"] <= 3.2
        assert np.all(np.abs(np.array(v["drones[1].position"]) - base) <= 0.1)
        assert v["sensors.velocity_noise"] in (0.0, 0.01, 0.03)
        grids.append(v["controller.kp2"])
    assert grids[:4] == [[10, 1, 0.4], [10, 2, 1]] * 2  # the grid in turn
    assert len({i.seed for i in many.items()}) == 40  # a seed per sample, shared by controllers


@pytest.mark.parametrize(
    ("vary", "where", "fragment"),
    [
        ("vary:\n  funnel.rho00: {uniform: [2, 3]}\n", "vary.funnel.rho00",
         "unknown key 'rho00'; did you mean 'rho0'?"),
        ("vary:\n  funnel.rho0: {unifrom: [2, 3]}\n", "vary.funnel.rho0",
         "unknown distribution 'unifrom'; did you mean 'uniform'?"),
        ("vary:\n  funnel.rho0: {uniform: [3, 2]}\n", "vary.funnel.rho0", "low <= high"),
        ("vary:\n  sensors.velocity_noise: {choice: [0.0, -1]}\n", "vary.sensors.velocity_noise",
         "choice value -1 makes the base scenario invalid"),
        ("vary:\n  drones[9].position: {jitter: 0.1}\n", "vary.drones[9].position",
         "the base scenario has no such key"),
        ("vary:\n  controller.kind: {choice: [pid]}\n", "vary.controller.kind",
         "the sweep sets it"),
        ("sampels: 3\n", "", "unknown key 'sampels'; did you mean 'samples'?"),
    ],
)  # fmt: skip
def test_a_bad_sweep_fails_before_any_run_naming_the_key(tmp_path, capsys, vary, where,
                                                         fragment):  # fmt: skip
    path = _sweep_file(tmp_path, vary=vary)
    with pytest.raises(ScenarioError) as err:
        read_sweep(path)
    assert err.value.file == str(path) and err.value.key_path == where
    assert fragment in err.value.reason
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    stderr = capsys.readouterr().err.strip()
    assert stderr.count("\n") == 0 and fragment in stderr and not out.exists()


def test_rows_aggregates_plots_and_a_runnable_worst_sample(local_sweep):
    path, out, outcome = local_sweep
    sweep = outcome.sweep
    rows = _rows(out)
    assert [(r["sample"], r["controller"]) for r in rows] == [i.key for i in sweep.items()]
    for r, item in zip(rows, sweep.items(), strict=True):
        assert r["seed"] == item.seed and r["verdict"] in VERDICTS and r["attempts"] == 1
        v = dict(item.values)
        assert r["vary.funnel.rho0"] == v["funnel.rho0"]
        assert r["vary.drones[1].position[2]"] == v["drones[1].position"][2]
        assert r["vary.controller.kp2[1]"] == v["controller.kp2"][1]
        assert r["min_distance_m"] is not None and r["status"] == "completed"
    meta = json.loads(pq.read_table(out / "runs.parquet").schema.metadata[b"ppfc_mj.sweep"])
    assert meta["status"] == "completed" and meta["rows"] == 6
    assert not list((out / "shards").glob("*.parquet"))
    report = json.loads((out / SWEEP_JSON).read_text())
    for c in ("ppfc", "pid"):
        stats, mine = report["controllers"][c], [r for r in rows if r["controller"] == c]
        safe = sum(r["verdict"] == "safe" for r in mine)
        assert stats["counts"]["safe"] == safe and stats["decided"] == 3
        assert stats["wilson95"] == pytest.approx(list(wilson(safe, 3)))
        assert stats["min_distance_m"]["min"] == min(r["min_distance_m"] for r in mine)
        worst = stats["worst"]
        scenario = load_scenario(worst["file"])  # the file ppfc-mj run reads
        assert simulate(scenario).summary["min_distance_m"] == worst["min_distance_m"]
    paired = report["paired"]["ppfc - pid"]
    assert paired["pairs"] == 3 and paired["min_distance_difference_m"]["pairs"] == 3
    assert wilson(0, 10)[0] == 0.0 and wilson(10, 10)[1] == 1.0
    assert (out / "sweep.png").stat().st_size > 10_000 and (out / "sweep.html").exists()


def test_a_killed_worker_costs_only_its_run(local_sweep, monkeypatch, tmp_path):
    """Sample 1's worker is SIGKILLed on every attempt: a lost run, not a row, kept out of the
    aggregates and listed apart, then flown by --resume; sample 2's on its first attempt only:
    retried, the same row as without the kill; sample 0 untouched."""
    path, out, _ = local_sweep
    monkeypatch.setenv(KILL_HOOK, "1,2@1")
    killed = tmp_path / "killed"
    outcome = run_sweep(path, killed, workers=2, plots=False)
    rows, clean = _rows(killed), _rows(out)
    assert outcome.status == "incomplete" and "2 of 6 runs could not be flown" in outcome.note
    assert sorted((r["sample"], r["controller"]) for r in outcome.lost) == [(1, "pid"), (1, "ppfc")]
    assert all(r["status"] == "worker_died" and r["attempts"] == ATTEMPTS for r in outcome.lost)
    report = json.loads((killed / SWEEP_JSON).read_text())
    assert report["lost_runs"] == 2 and report["controllers"]["ppfc"]["runs"] == 2
    assert [r["sample"] for r in rows] == [0, 0, 2, 2]
    for r in rows:
        c = next(
            c for c in clean if (c["sample"], c["controller"]) == (r["sample"], r["controller"])
        )
        assert r["attempts"] == (2 if r["sample"] == 2 else 1)
        assert _without_wall([r], ("attempts",)) == _without_wall([c], ("attempts",))
    monkeypatch.delenv(KILL_HOOK)
    resumed = run_sweep(path, killed, workers=2, resume=True, plots=False)
    assert resumed.status == "completed" and resumed.skipped == 4 and not resumed.lost
    assert _without_wall(_rows(killed), ("attempts",)) == _without_wall(clean, ("attempts",))


def test_ctrl_c_keeps_the_finished_rows_and_resume_continues(tmp_path, capsys):
    """A real SIGINT to this process (what a terminal's Ctrl-C sends) once the first row is on
    disk, during ``ppfc-mj sweep`` on the local pool; then ``--resume`` finishes the sweep."""
    # 24 s flights: about 0.25 s each on the callback engine, so the sweep runs for seconds
    # after its first row, also on a busy machine (6 s flights ended it before the SIGINT came)
    path = _sweep_file(tmp_path, "long", samples=24, duration=24, controllers="[ppfc]",
                       vary="vary:\n  funnel.rho0: {uniform: [2.7, 3.0]}\n")  # fmt: skip
    out = tmp_path / "out"
    running = threading.Event()

    def interrupt() -> None:  # the sweep lasts seconds after its first row: no race with its end
        deadline = time.monotonic() + 600
        while not list(out.glob("shards/part-*.parquet")) and time.monotonic() < deadline:
            time.sleep(0.005)
        if running.is_set():
            os.kill(os.getpid(), signal.SIGINT)

    watcher = threading.Thread(target=interrupt, daemon=True)
    # Python's own Ctrl-C handler, also where this process inherited SIGINT ignored (a shell
    # starts background jobs so: nohup ... &), which the terminal's user never has
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        running.set()
        watcher.start()
        code = main(["sweep", str(path), "--out", str(out), "--workers", "2", "--no-plots"])
        running.clear()
        watcher.join()
    finally:
        signal.signal(signal.SIGINT, previous)
    assert code == 130
    assert "ppfc-mj sweep --resume continues it" in capsys.readouterr().err
    meta = json.loads(pq.read_table(out / "runs.parquet").schema.metadata[b"ppfc_mj.sweep"])
    kept = _rows(out)
    assert meta["status"] == "interrupted" and "interrupted by the user" in meta["note"]
    assert 0 < len(kept) < 24 and json.loads((out / SWEEP_JSON).read_text())["rows"] == len(kept)
    with pytest.raises(OutputError, match="already holds a sweep"):
        run_sweep(path, out, executor="serial")
    outcome = run_sweep(path, out, workers=2, resume=True, plots=False)
    assert outcome.skipped == len(kept) and outcome.status == "completed"
    rows = _rows(out)
    assert [r["sample"] for r in rows] == list(range(24))
    final = {r["sample"]: r for r in rows}
    assert all(final[r["sample"]] == r for r in kept)  # kept as they were, wall times too


def test_timeout_and_invalid_samples_are_rows(tmp_path):
    noisy = _sweep_file(tmp_path, "noisy", samples=6, controllers="[ppfc]",
                        vary="vary:\n  sensors.velocity_noise: {normal: [0.0, 1.0]}\n")  # fmt: skip
    rows = run_sweep(noisy, tmp_path / "noisy_out", executor="serial", plots=False).rows
    bad = [r for r in rows if r["verdict"] == "error"]
    assert bad and all(r["vary.sensors.velocity_noise"] < 0 for r in bad)
    assert all("invalid sample" in r["message"] and "velocity_noise" in r["message"] for r in bad)
    slow = _sweep_file(tmp_path, "slow", samples=1, controllers="[ppfc]", vary="",
                       extra="timeout: 0.001\n")  # fmt: skip
    (row,) = run_sweep(slow, tmp_path / "slow_out", executor="serial", plots=False).rows
    assert row["verdict"] == "timeout" and "wall limit of 0.001 s" in row["message"]


@pytest.mark.skipif(not loopback_only(), reason="Ray needs a loopback-only network namespace "
                    "here (unshare -n; ip link set lo up): a local Ray binds the machine's own "
                    "address")  # fmt: skip
def test_ray_gives_the_rows_of_the_local_pool(local_sweep, tmp_path):
    ray = pytest.importorskip("ray")
    path, out, _ = local_sweep
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        run_sweep(path, tmp_path / "ray", executor="ray", plots=False)
    finally:
        ray.shutdown()
    rows = _rows(tmp_path / "ray")
    assert _without_wall(rows) == _without_wall(_rows(out))
    assert {r["worker"] for r in rows} != {r["worker"] for r in _rows(out)}


def _descendant(pid: int, comm: str) -> int | None:
    """The first process named ``comm`` below ``pid`` (this test's own, not another's Ray)."""
    parents = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:
            continue
        name, rest = text[text.index("(") + 1 : text.rindex(")")], text[text.rindex(")") + 2 :]
        parents[int(stat.parent.name)] = (int(rest.split()[1]), name)
    for child, (_, name) in parents.items():
        up = child
        while up in parents and up != pid:
            up = parents[up][0]
        if up == pid and name == comm:
            return child
    return None


@pytest.mark.skipif(not loopback_only(), reason="Ray needs a loopback-only network namespace "
                    "here (unshare -n; ip link set lo up): a local Ray binds the machine's own "
                    "address")  # fmt: skip
def test_a_killed_raylet_loses_runs_not_rows_and_resume_flies_them(tmp_path):
    """``ppfc-mj sweep --executor ray`` whose local raylet is SIGKILLed once the first rows are
    on disk: exit 5 with the table and a last line saying how to resume, no row with a worker
    or node status; ``--resume`` on the local pool then flies every lost run."""
    pytest.importorskip("ray")
    # 30 s runs (a few tenths of a second each): the kill lands while most are still to fly.
    path = _sweep_file(tmp_path, "raylet", samples=16, controllers="[ppfc]", duration=30.0,
                       vary="vary:\n  funnel.rho0: {uniform: [2.7, 3.0]}\n")  # fmt: skip
    out = tmp_path / "out"
    sweep = subprocess.Popen(
        [sys.executable, "-m", "ppfc_mj.cli", "sweep", str(path), "--out", str(out),
         "--executor", "ray", "--workers", "2", "--no-plots"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 300
        while not list(out.glob("shards/part-*.parquet")) and time.monotonic() < deadline:
            assert sweep.poll() is None, sweep.stderr.read()
            time.sleep(0.05)
        raylet = _descendant(sweep.pid, "raylet")
        assert raylet is not None
        os.kill(raylet, signal.SIGKILL)
        stdout, stderr = sweep.communicate(timeout=300)
    finally:
        if sweep.poll() is None:
            sweep.kill()
    assert sweep.returncode == 5, stderr[-2000:]
    last = stderr.strip().splitlines()[-1]
    assert last.startswith("ppfc-mj sweep: incomplete: ")
    # Who notices first depends on timing: the driver (its node lost) or the parent (no node).
    assert "its Ray node was lost" in last or "no live node left" in last, last
    assert last.endswith(f"ppfc-mj sweep {path} --out {out} --resume")
    assert "safe fraction" in stdout  # the table of what was flown
    rows, report = _rows(out), json.loads((out / SWEEP_JSON).read_text())
    assert 0 < len(rows) < 16 and report["lost_runs"] == 16 - len(rows)
    assert not {r["status"] for r in rows} & set(LOST_STATUSES)
    assert report["controllers"]["ppfc"]["runs"] == len(rows)
    outcome = run_sweep(path, out, workers=2, resume=True, plots=False)
    assert outcome.status == "completed" and not outcome.lost
    rows = _rows(out)
    assert [r["sample"] for r in rows] == list(range(16))
    assert not {r["status"] for r in rows} & set(LOST_STATUSES)


def test_threads_give_the_rows_of_the_local_pool(local_sweep, tmp_path):
    """The callback engine's worlds in threads of this process: the pool's rows, run for run."""
    path, out, _ = local_sweep
    run_sweep(path, tmp_path / "threads", executor="threads", workers=2, plots=False)
    rows = _rows(tmp_path / "threads")
    assert _without_wall(rows) == _without_wall(_rows(out))
    assert {r["worker"] for r in rows} == {f"{socket.gethostname()}:{os.getpid()}"}


def test_an_obstacle_clearance_below_its_limit_is_unsafe():
    """The distance criteria of ``safe`` (drone pairs and obstacles alike) make ``unsafe``."""
    scenario = load_scenario(ROOT / "scenarios" / "obstacle_pass.yaml",
                             ["duration=0.3", "safety.obstacle_clearance=20"])  # fmt: skip
    summary = simulate(scenario).summary
    assert summary["obstacle_clearance_min_m"] < 20 and summary["safe"] is False
    assert not summary["collisions"] and not summary["funnel_breaches"]
    assert verdict_class(summary) == "unsafe"


def test_every_row_column_is_named_once():
    """Two metrics of one name make the row table unreadable (Arrow: "multiple matches")."""
    from ppfc_mj.sweep.runner import METRICS

    names = [name for name, _ in METRICS]
    assert len(names) == len(set(names)), sorted({n for n in names if names.count(n) > 1})
