"""The command's good paths: help, validate, export-model and short runs of shipped scenarios.

Runs are short (1-2 s simulated, ``--no-record``); the full-length runs of the shipped scenarios
belong to the safety-gate tests. The short runs start together in a thread pool.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.yaml"))
PAPER = ROOT / "scenarios" / "paper.yaml"
PAPER_SAFE = ROOT / "scenarios" / "paper_safe.yaml"
TABLE3 = {  # label printed by `run` -> the paper's value (Table 3)
    "MSE position": "0.005",
    "MSE attitude": "0.003",
    "Minimum inter-drone distance": "0.42",
    "Average thrust": "12.5",
    "Convergence time": "2",
}


def cli(args: list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ppfc_mj.cli", *map(str, args)],
        cwd=cwd,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=timeout,
    )


# --- help


@pytest.mark.parametrize(
    ("args", "mentions"),
    [
        pytest.param([], ["run", "validate", "export-model", "docs/scenarios.md"], id="top"),
        pytest.param(
            ["run"],
            "scenario --out --seed --duration --set --no-record --force codes".split(),
            id="run",
        ),
        pytest.param(["validate"], ["scenarios", "--set", "certificate"], id="validate"),
        pytest.param(
            ["export-model"], ["scenario", "-o", "--out", "--output", "MJCF"], id="export-model"
        ),
    ],
)
def test_help(tmp_path, args, mentions):
    proc = cli([*args, "--help"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("usage: ppfc-mj")
    for word in mentions:
        assert word in proc.stdout, word
    assert proc.stderr == ""


# --- validate


@pytest.fixture(scope="module")
def validated(tmp_path_factory) -> subprocess.CompletedProcess:
    return cli(["validate", *SCENARIOS], cwd=tmp_path_factory.mktemp("validate"))


def test_validate_all_shipped_scenarios_exits_0(validated):
    assert validated.returncode == 0, validated.stderr
    assert "error" not in validated.stderr


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_shipped_scenario_is_valid(validated, path):
    lines = validated.stdout.splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith(f"{path}: valid ("))
    block = lines[first : first + 4]
    assert "drones, " in block[0]
    assert block[1].strip().startswith("estimated run: peak memory ~")
    assert block[2].strip().startswith("paper condition d < |h_i - h_j| - sum(rho):")
    assert block[3].strip().startswith("graph bound (H^-1):")


# --- export-model


def test_export_model_writes_a_loadable_mjcf(tmp_path):
    import mujoco

    out = tmp_path / "paper.xml"
    proc = cli(["export-model", PAPER, "-o", out], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert str(out) in proc.stdout
    model = mujoco.MjModel.from_xml_path(str(out))
    free = int((model.jnt_type == mujoco.mjtJoint.mjJNT_FREE).sum())
    assert (free, model.njnt, model.nu) == (4, 4, 16)
    assert model.opt.timestep == pytest.approx(0.001)


# --- short runs

NOISE = ["--set", "sensors.position_noise=0.002", "--set", "sensors.velocity_noise=0.01"]
RUNS: dict[str, list[Any]] = {
    # Sensor noise makes the seed matter; same seed twice, then another seed.
    "seed7_a": [PAPER_SAFE, "--duration", "1", "--seed", "7", *NOISE],
    "seed7_b": [PAPER_SAFE, "--duration", "1", "--seed", "7", *NOISE],
    "seed8": [PAPER_SAFE, "--duration", "1", "--seed", "8", *NOISE],
    "paper_safe": [PAPER_SAFE, "--duration", "2"],
    "rho0_3": [PAPER_SAFE, "--duration", "2", "--set", "funnel.rho0=3.0"],
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, tuple[subprocess.CompletedProcess, dict[str, Any]]]:
    base = tmp_path_factory.mktemp("runs")

    def go(name: str):
        out = base / name
        proc = cli(["run", *RUNS[name], "--out", out, "--no-record"], cwd=base)
        summary_path = out / "summary.json"
        summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
        return name, (proc, summary)

    with ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 2)) as pool:
        return dict(pool.map(go, RUNS))


def _without_wall_time(summary: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in summary.items() if k != "wall_time_s"}


def test_same_seed_same_summary(runs):
    (pa, a), (pb, b) = runs["seed7_a"], runs["seed7_b"]
    assert pa.returncode == pb.returncode
    assert pa.returncode in (0, 1), pa.stderr
    assert "wall_time_s" in a and a["status"] == "completed"
    assert _without_wall_time(a) == _without_wall_time(b)


def test_seed_and_duration_overrides_show_in_summary(runs):
    (_, a), (_, c) = runs["seed7_a"], runs["seed8"]
    assert (a["seed"], a["duration_s"], a["simulated_s"]) == (7, 1.0, pytest.approx(1.0))
    assert (c["seed"], c["duration_s"]) == (8, 1.0)
    assert a["steps"] == c["steps"] == 1000
    assert a["mse_position_m2"] != c["mse_position_m2"]  # another noise sequence


def test_paper_safe_prints_table3(runs):
    proc, summary = runs["paper_safe"]
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert summary["status"] == "completed" and summary["safe"] is True
    assert (summary["seed"], summary["duration_s"]) == (0, 2.0)
    lines = proc.stdout.splitlines()
    header = next(line for line in lines if "metric" in line.split())
    assert header.split() == ["metric", "measured", "paper", "unit"]
    for label, paper in TABLE3.items():
        row = next(line for line in lines if line.strip().startswith(label))
        assert paper in row[len(label) + 2 :].split(), row
    assert "verdict: SAFE" in proc.stdout


def test_set_changes_the_run(runs):
    (p0, base), (p1, wider) = runs["paper_safe"], runs["rho0_3"]
    assert p0.returncode == p1.returncode == 0, p1.stderr
    # A wider initial funnel: a smaller worst |E|/rho, another trajectory, another certificate.
    assert wider["max_funnel_ratio"] < base["max_funnel_ratio"]
    assert wider["min_distance_m"] != base["min_distance_m"]
    assert wider["a_priori_certificate"] != base["a_priori_certificate"]
