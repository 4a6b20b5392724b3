"""``ppfc-mj compare``: one scenario, several controllers, one table, JSON, CSV and recording.

Runs are short (1 s simulated). The shipped controllers are taken from ``BUILTIN_CONTROLLERS``
where a test needs every kind; the example's ``my_controller:FormationPD`` stands in for a second
controller, and small controllers written into a temporary module make runs that breach,
diverge, fail and are interrupted.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from ppfc_mj.compare import COLUMNS, compare_controllers, format_table
from ppfc_mj.record.compare import controller_path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
PAPER_SAFE = ROOT / "scenarios" / "paper_safe.yaml"
EXAMPLE_KIND = "my_controller:FormationPD"
SUBTREE = ("world/drones", "world/trail", "distance/minimum", "funnel_ratio", "position_error")

# Controllers that go wrong on purpose, after 0.1 s (an import from the example's module).
_TROUBLE = '''
import numpy as np
from my_controller import FormationPD


class Breaching(FormationPD):
    """Far too soft: it leaves the funnel (a breach is counted, the run goes on)."""

    @classmethod
    def params_from(cls, config):
        return super().params_from({**config, "params": {"kp": 0.5, "kd": 0.5}})


class NaNWrench(FormationPD):
    def compute(self, t, meas, desired):
        wrench = super().compute(t, meas, desired)
        return wrench * np.nan if t >= 0.1 else wrench


class Broken(FormationPD):
    def compute(self, t, meas, desired):
        if t >= 0.1:
            raise RuntimeError("a bug in my controller")
        return super().compute(t, meas, desired)


class CtrlC(FormationPD):
    def compute(self, t, meas, desired):
        if t >= 0.1:
            raise KeyboardInterrupt
        return super().compute(t, meas, desired)
'''


def cli(args: list, tmp: Path, *paths: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(map(str, [ROOT, *paths]))}
    return subprocess.run(
        [sys.executable, "-m", "ppfc_mj.cli", "compare", *map(str, args)],
        cwd=tmp, env=env, capture_output=True, text=True, timeout=timeout,
    )  # fmt: skip


@pytest.fixture(scope="module")
def trouble(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("trouble")
    (folder / "trouble.py").write_text(textwrap.dedent(_TROUBLE))
    return folder


@pytest.fixture(scope="module")
def two(tmp_path_factory):
    """``compare paper_safe --controllers ppfc my_controller:FormationPD --duration 1``."""
    tmp = tmp_path_factory.mktemp("two")
    out = tmp / "out"
    proc = cli([PAPER_SAFE, "--controllers", "ppfc", EXAMPLE_KIND, "--duration", "1",
                "--out", out, "--keep-runs"], tmp, EXAMPLES)  # fmt: skip
    return proc, out


def _rows(out: Path) -> list[dict]:
    return json.loads((out / "compare.json").read_text())["rows"]


def _table_rows(stdout: str) -> list[str]:
    """The table's body lines: after the dashes, up to the first indented line."""
    lines = stdout.splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith("----")) + 1
    body = []
    for line in lines[start:]:
        if line.startswith(" ") or not line:
            break
        body.append(line)
    return body


def test_ppfc_alone_writes_the_table_json_csv_and_recording(tmp_path):
    out = tmp_path / "out"
    proc = cli([PAPER_SAFE, "--controllers", "ppfc", "--duration", "1", "--out", out], tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    body = _table_rows(proc.stdout)
    assert len(body) == 1 and body[0].split()[0] == "ppfc" and body[0].endswith("SAFE")
    header = proc.stdout.splitlines()[1]
    for column in COLUMNS:
        assert column.label in header, column.label
    rows = _rows(out)
    assert [r["controller"] for r in rows] == ["ppfc"]
    assert rows[0]["status"] == "completed" and rows[0]["peak_rotor_command_n"] > 0
    with open(out / "compare.csv", newline="") as f:
        csv_rows = list(csv.DictReader(f))
    assert [r["controller"] for r in csv_rows] == ["ppfc"]
    assert float(csv_rows[0]["min_distance_m"]) == pytest.approx(rows[0]["min_distance_m"])
    verify = subprocess.run(
        [sys.executable, "-m", "rerun_cli", "rrd", "verify", str(out / "compare.rrd")],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert verify.returncode == 0, verify.stdout + verify.stderr
    assert sorted(p.name for p in out.iterdir()) == ["compare.csv", "compare.json", "compare.rrd"]


def test_two_controllers_two_rows_and_two_subtrees(two):
    proc, out = two
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert [line.split()[0] for line in _table_rows(proc.stdout)] == ["ppfc", EXAMPLE_KIND]
    data = json.loads((out / "compare.json").read_text())
    assert data["controllers"] == ["ppfc", EXAMPLE_KIND] and len(data["rows"]) == 2
    assert data["scenario"] == "paper_safe" and data["seed"] == 0
    assert data["overrides"] == ["duration=1.0"] and "mujoco" in data["versions"]
    for kind, summary in data["summaries"].items():
        assert summary["controller"] == kind
        assert {f"controller.kind={kind}", "controller.on_breach=continue"} <= set(
            summary["overrides"]
        )
    assert [r["backend"] for r in data["rows"]] == ["numba", "numpy"]
    store = RrdReader(out / "compare.rrd").store()
    paths = set(store.schema().entity_paths())
    for kind in ("ppfc", EXAMPLE_KIND):
        base = controller_path(kind)
        assert {f"{base}/{leaf}" for leaf in SUBTREE} <= paths, sorted(paths)
    assert controller_path(EXAMPLE_KIND) == "/controller/my_controller.FormationPD"
    assert {"/safety/distance", "/slots", "/compare/table"} <= paths
    assert RrdReader(out / "compare.rrd").blueprints()
    assert (out / "my_controller.FormationPD" / "summary.json").exists()  # --keep-runs


def test_filter_both_flies_every_controller_without_and_with_the_filter(tmp_path):
    """``--filter both``: rows KIND, KIND+cbf in the table, JSON, CSV and the recording, on the
    same scenario and seed; paper.yaml's contact at 0.6 s is gone in the filtered ppfc row."""
    out = tmp_path / "out"
    proc = cli([ROOT / "scenarios" / "paper.yaml", "--controllers", "ppfc", "pid", "--duration",
                "1", "--filter", "both", "--out", out, "--keep-runs"], tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    labels = ["ppfc", "ppfc+cbf", "pid", "pid+cbf"]
    assert [line.split()[0] for line in _table_rows(proc.stdout)] == labels
    assert "without and with the safety filter" in proc.stdout.splitlines()[0]
    data = json.loads((out / "compare.json").read_text())
    assert data["controllers"] == labels and data["filter"] == "both"
    rows = {r["controller"]: r for r in data["rows"]}
    assert [rows[k]["safety_filter"] for k in labels] == ["none", "cbf", "none", "cbf"]
    assert rows["ppfc"]["collisions"] == 1 and rows["ppfc+cbf"]["collisions"] == 0
    assert (
        rows["ppfc+cbf"]["filter_acted_fraction"] > 0
        and rows["pid"]["filter_acted_fraction"] is None
    )
    for label, summary in data["summaries"].items():
        kind, _, cbf = label.partition("+")
        assert summary["controller"] == kind and summary["seed"] == 0
        assert f"safety_filter.kind={cbf or 'none'}" in summary["overrides"]
    with open(out / "compare.csv", newline="") as f:
        assert [r["controller"] for r in csv.DictReader(f)] == labels
    paths = set(RrdReader(out / "compare.rrd").store().schema().entity_paths())
    assert controller_path("ppfc+cbf") == "/controller/ppfc_cbf"
    for label in labels:
        assert {f"{controller_path(label)}/{leaf}" for leaf in SUBTREE} <= paths, sorted(paths)
    assert (out / "pid_cbf" / "summary.json").exists()  # --keep-runs


def test_progress_is_one_line_as_each_controller_starts_and_finishes(two):
    proc, _ = two
    lines = [line for line in proc.stderr.splitlines() if "] " in line]
    assert len(lines) == 4, proc.stderr
    assert lines[0].startswith("ppfc-mj compare: [1/2] ppfc: flying paper_safe for 1 s")
    assert "[2/2] my_controller:FormationPD: completed, SAFE in " in lines[3]
    assert lines[3].endswith(" s")
    assert "has no compiled step: it flies on the numpy backend" in proc.stderr


def test_every_controller_flies_the_same_scenario(monkeypatch):
    """Same start and same reference; ``on_breach: continue`` for each, so a breach does not
    shorten one run against the others."""
    monkeypatch.syspath_prepend(str(EXAMPLES))
    comparison = compare_controllers(PAPER_SAFE, ["ppfc", EXAMPLE_KIND], duration=0.5)
    a, b = (run.result for run in comparison.runs)
    np.testing.assert_array_equal(a.position[0], b.position[0])
    np.testing.assert_array_equal(a.desired_position, b.desired_position)
    assert a.t.size == b.t.size
    for run in comparison.runs:
        assert run.spec.scenario.controller.on_breach == "continue"
    assert comparison.exit_code() == 0 and "ppfc" in format_table(comparison)


def test_a_breach_is_counted_not_a_stop(tmp_path, trouble):
    out = tmp_path / "out"
    proc = cli([PAPER_SAFE, "--controllers", "trouble:Breaching", "--duration", "1.5",
                "--out", out, "--no-record"], tmp_path, EXAMPLES, trouble)  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr  # a measurement: UNSAFE is no error
    (row,) = _rows(out)
    assert row["status"] == "completed" and row["funnel_breaches"] > 0
    assert row["verdict"] == "UNSAFE" and row["max_funnel_ratio"] > 1
    assert not (out / "compare.rrd").exists()


def test_diverged_and_failed_runs_are_named_and_the_others_written(tmp_path, trouble):
    out = tmp_path / "out"
    kinds = ["ppfc", "trouble:NaNWrench", "trouble:Broken"]
    proc = cli([PAPER_SAFE, "--controllers", *kinds, "--duration", "0.5", "--out", out,
                "--no-record"], tmp_path, EXAMPLES, trouble)  # fmt: skip
    assert proc.returncode == 4, proc.stdout + proc.stderr  # an internal error outranks 3
    assert "trouble:NaNWrench diverged: non-finite rotor thrust" in proc.stderr
    assert "trouble:Broken error: internal error at t = 0.100 s: RuntimeError" in proc.stderr
    rows = {r["controller"]: r for r in _rows(out)}
    assert rows["ppfc"]["status"] == "completed"
    assert rows["trouble:NaNWrench"]["status"] == "diverged"
    assert "a bug in my controller" in (out / "error.txt").read_text()
    proc = cli([PAPER_SAFE, "--controllers", "ppfc", "trouble:NaNWrench", "--duration", "0.5",
                "--out", out, "--no-record", "--force"], tmp_path, EXAMPLES, trouble)  # fmt: skip
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert not (out / "error.txt").exists()  # the earlier compare's, gone with --force


def test_interrupted_writes_what_finished(tmp_path, trouble):
    out = tmp_path / "out"
    proc = cli([PAPER_SAFE, "--controllers", "ppfc", "trouble:CtrlC", EXAMPLE_KIND,
                "--duration", "0.5", "--out", out], tmp_path, EXAMPLES, trouble)  # fmt: skip
    assert proc.returncode == 130, proc.stdout + proc.stderr
    data = json.loads((out / "compare.json").read_text())
    assert data["status"] == "interrupted" and [r["controller"] for r in data["rows"]] == ["ppfc"]
    assert [(r["controller"], r["status"]) for r in data["not_finished"]] == [
        ("trouble:CtrlC", "interrupted"), (EXAMPLE_KIND, "not run")
    ]  # fmt: skip
    assert "interrupted; writing what finished (ppfc)" in proc.stderr
    assert (out / "compare.rrd").exists()


def test_an_earlier_compare_is_not_overwritten_without_force(two, tmp_path):
    _, out = two
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    proc = cli([PAPER_SAFE, "--controllers", "ppfc", "--duration", "0.2", "--out", out], tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "already holds an earlier run" in proc.stderr
    assert "--force" in proc.stderr
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


def test_a_bad_controller_name_is_one_line_with_did_you_mean(tmp_path):
    proc = cli([PAPER_SAFE, "--controllers", "ppfc", "ppcf", "--out", tmp_path / "o"], tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1, proc.stderr
    assert "--controllers: unknown kind 'ppcf'; did you mean 'ppfc'?" in proc.stderr
    assert not (tmp_path / "o").exists()  # refused before anything is written
    proc = cli([PAPER_SAFE, "--controllers", "ppfc", "ppfc"], tmp_path)
    assert proc.returncode == 2 and "ppfc named twice" in proc.stderr


def test_help_names_the_outputs_and_exit_codes(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "200"}
    proc = subprocess.run(
        [sys.executable, "-m", "ppfc_mj.cli", "compare", "--help"],
        env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0
    for words in ("--controllers", "module:Class", "on_breach: continue", "compare.json",
                  "compare.csv", "compare.rrd", "--force", "Exit status: 0", "130",
                  "docs/compare.md"):  # fmt: skip
        assert words in proc.stdout, words


def test_ablations_add_the_law_without_estimators_and_each_baseline_with_the_observer():
    """``--ablations``: after each controller's run its ablation, same scenario; nothing flies."""
    from ppfc_mj.compare import plan_comparison

    c = plan_comparison(PAPER_SAFE, None, duration=0.1, ablations=True)
    assert [r.label for r in c.runs] == [
        "ppfc", "ppfc-no-estimators", "pid", "pid+observer", "smc", "smc+observer",
        "geometric", "geometric+observer",
    ]  # fmt: skip
    ctrl = {r.label: r.spec.scenario.controller for r in c.runs}
    assert not ctrl["ppfc-no-estimators"].observer.enabled
    assert not ctrl["ppfc-no-estimators"].network.enabled
    assert ctrl["ppfc"].observer.enabled and ctrl["ppfc"].network.enabled
    for kind in ("pid", "smc", "geometric"):
        assert getattr(ctrl[kind + "+observer"], kind).observer
        assert not getattr(ctrl[kind], kind).observer
    extra = c.to_json()["ablation_overrides"]
    assert extra["geometric+observer"] == ["controller.geometric.observer=true"]
