"""What a new user meets in the first hour (issue 13): starts that are unsafe at t = 0, runs that
explain themselves, the report's words, error messages for misspellings, the Python API's
result, and an export that never overwrites.

CLI cases run ``python -m ppfc_mj.cli`` in a subprocess on real scenario files; runs are short.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import ppfc_mj
from ppfc_mj.provenance import DEPENDENCIES, VERSION

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.yaml"
PAPER_SAFE = ROOT / "scenarios" / "paper_safe.yaml"
V8 = ROOT / "scenarios" / "v_formation_8.yaml"
DOCS = ROOT / "docs" / "scenarios.md"


def cli(*args: object, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ppfc_mj.cli", *map(str, args)],
        cwd=cwd,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=300,
    )


def _write(tmp_path: Path, data: dict, name: str = "s.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _two_drones(gap: float, **safety: object) -> dict:
    """Two hovering paper drones ``gap`` m apart along x."""
    return {
        "name": "two",
        "duration": 0.2,
        "truth": {"force": [], "torque": []},
        "reference": {
            "path": {"kind": "hover", "position": [0, 0, 1]},
            "yaw": {"kind": "constant"},
        },
        "drones": [
            {"position": [0, 0, 1]},
            {"position": [-gap, 0, 1], "offset": [-gap, 0, 0]},
        ],
        "topology": {"pinning": [1, 1]},
        "safety": {"distance": 0.25, **safety},
    }


# --- safety at t = 0 ---------------------------------------------------------------------------


def test_validate_refuses_drones_starting_closer_than_the_safety_distance(tmp_path: Path) -> None:
    path = _write(tmp_path, _two_drones(0.1))
    proc = cli("validate", path, cwd=tmp_path)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert "drones[1].position" in lines[0]
    assert "drone0 and drone1 start 0.100 m apart" in lines[0]
    assert "safety.allow_close_start" in lines[0]


def test_overlapping_hulls_are_refused_even_below_a_small_safety_distance() -> None:
    # 0.2 m apart, safety distance 0.1 m: the distance is fine, the 0.125 m hulls overlap.
    data = _two_drones(0.2)
    data["safety"]["distance"] = 0.1
    with pytest.raises(ppfc_mj.ScenarioError, match="drone0 and drone1 .*hulls overlap"):
        ppfc_mj.parse_scenario(data)
    # Stacked 0.1 m apart vertically, level: the flat hulls (0.02 m half height) do not touch.
    data["drones"][1] = {"position": [0, 0, 1.1], "offset": [0, 0, 0.1]}
    ppfc_mj.parse_scenario(data)
    # ... tilted by 60 degrees, the lower one's hull reaches up into the other's.
    data["drones"][0]["attitude_deg"] = [60, 0, 0]
    with pytest.raises(ppfc_mj.ScenarioError, match="hulls overlap"):
        ppfc_mj.parse_scenario(data)


def test_a_scenario_that_means_a_close_start_says_so() -> None:
    scenario = ppfc_mj.parse_scenario(_two_drones(0.1, allow_close_start=True))
    result = ppfc_mj.simulate(scenario, progress=False)
    assert result.summary["safe"] is False
    assert result.summary["min_distance_m"] == pytest.approx(0.1, abs=1e-3)


# --- runs that explain themselves ----------------------------------------------------------------


def test_version_flag_prints_the_version_and_the_main_dependencies(tmp_path: Path) -> None:
    proc = cli("--version", cwd=tmp_path)
    assert proc.returncode == 0
    line = proc.stdout.strip()
    assert line.startswith(f"ppfc-mj {ppfc_mj.__version__} (") and "\n" not in line
    assert VERSION == ppfc_mj.__version__
    for name in DEPENDENCIES:
        assert f"{name} " in line


def test_effective_scenario_reruns_to_the_same_summary(tmp_path: Path) -> None:
    """``DIR/scenario.yaml`` (overrides applied, the formation expanded, every key spelt out)
    runs again to the same summary; ``summary.json`` records overrides and versions."""
    first, second = tmp_path / "first", tmp_path / "second"
    proc = cli(
        "run", V8, "--out", first, "--no-record", "--quiet", "--duration", "1.5", "--seed", "3",
        "--set", "funnel.rho0=3.1", "--set", "drones[1].position=[-0.5, 0.5, 0.0]",
        cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    written = first / "scenario.yaml"
    text = written.read_text()
    assert "funnel.rho0=3.1" in text.splitlines()[1]  # the header names the overrides
    data = yaml.safe_load(text)
    assert data["funnel"]["rho0"] == [3.1, 3.1, 3.1] and data["seed"] == 3
    assert data["drones"][1]["position"] == [-0.5, 0.5, 0.0]
    assert data["duration"] == 1.5 and "formation" not in data
    proc = cli("run", written, "--out", second, "--no-record", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    a = json.loads((first / "summary.json").read_text())
    b = json.loads((second / "summary.json").read_text())
    assert a["overrides"] == [
        "funnel.rho0=3.1", "drones[1].position=[-0.5, 0.5, 0.0]", "seed=3", "duration=1.5"
    ]  # fmt: skip
    assert b["overrides"] == [] and b["source_file"] == str(written)
    assert a["ppfc_mj_version"] == VERSION and set(a["versions"]) == {"python", *DEPENDENCIES}
    provenance = {"wall_time_s", "overrides", "source_file"}
    assert {k: v for k, v in a.items() if k not in provenance} == {
        k: v for k, v in b.items() if k not in provenance
    }


@pytest.mark.parametrize(("name", "count"), [("grid_64", 64), ("ring_7", 7)])
def test_a_generated_formation_is_expanded_in_the_effective_scenario(name: str, count: int) -> None:
    """The expanded drones and topology mean the same run (ring_7 turns with its path: the
    heading survives the expansion, it is a reference key)."""
    from ppfc_mj.runspec import build
    from ppfc_mj.scenario.load import effective_yaml

    scenario = ppfc_mj.load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    again = ppfc_mj.parse_scenario(yaml.safe_load(effective_yaml(scenario)))
    assert again.formation is None and again.n_drones == count
    assert again.model_dump(exclude={"formation"}) == scenario.model_dump(exclude={"formation"})
    assert build(again).reference.turns == build(scenario).reference.turns


def test_every_summary_key_is_documented(tmp_path: Path) -> None:
    result = ppfc_mj.simulate(ppfc_mj.load_scenario(PAPER).with_overrides(duration=0.2))
    table = DOCS.read_text().split("## `summary.json`", 1)[1]
    documented = set(re.findall(r"`([a-z0-9_]+)`", table))
    missing = sorted(set(result.summary) - documented)
    assert not missing, f"summary.json keys missing from docs/scenarios.md: {missing}"


# --- the report --------------------------------------------------------------------------------


def test_paper_column_only_where_the_scenario_reproduces_the_paper(tmp_path: Path) -> None:
    paper = cli("run", PAPER_SAFE, "--out", tmp_path / "a", "--no-record", "--duration", "1",
                cwd=tmp_path)  # fmt: skip
    other = cli("run", V8, "--out", tmp_path / "b", "--no-record", "--duration", "1", cwd=tmp_path)
    assert paper.returncode == 0 and other.returncode == 0, paper.stderr + other.stderr
    header = next(x for x in paper.stdout.splitlines() if x.strip().startswith("metric"))
    assert header.split() == ["metric", "measured", "paper", "unit"]
    assert "12.5" in paper.stdout
    header = next(x for x in other.stdout.splitlines() if x.strip().startswith("metric"))
    assert header.split() == ["metric", "measured", "unit"]
    assert "12.5" not in other.stdout and "0.42" not in other.stdout


def test_an_expected_unsafe_run_says_so_and_why(tmp_path: Path) -> None:
    proc = cli("run", PAPER, "--out", tmp_path / "p", "--no-record", "--duration", "1",
               cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 1  # unsafe is unsafe, whatever was expected
    because = ppfc_mj.load_scenario(PAPER).expect["because"]
    verdict = next(x for x in proc.stdout.splitlines() if "verdict:" in x)
    assert verdict.strip() == f"verdict: UNSAFE, as expected: {because}"
    words = next(x for x in proc.stdout.splitlines() if "a-priori certificate" in x)
    assert "never guaranteed" in words and "margin" not in words


def test_expect_because_must_be_a_sentence() -> None:
    data = yaml.safe_load(PAPER.read_text())
    data["expect"]["because"] = 3
    with pytest.raises(ppfc_mj.ScenarioError, match=r"expect\.because: must be a sentence"):
        ppfc_mj.parse_scenario(data)


# --- errors --------------------------------------------------------------------------------------


def test_a_misspelt_top_level_key_is_named_before_the_key_it_hides(tmp_path: Path) -> None:
    data = yaml.safe_load(PAPER.read_text())
    data["topolgy"] = data.pop("topology")
    proc = cli("validate", _write(tmp_path, data), cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().endswith("topolgy: unknown key 'topolgy'; did you mean 'topology'?")


@pytest.mark.parametrize(
    ("key", "value", "expected"),
    [
        (
            ("reference", "path"), {"kind": "waypoint"},
            "reference.path.kind: unknown kind 'waypoint'; did you mean 'waypoints'? "
            "(kinds: helix, hover, line, waypoints)",
        ),
        (("reference", "yaw"), {"kind": "sin"}, "did you mean 'sine'?"),
        (
            ("controller", "kind"), "ppf",
            "controller.kind: unknown kind 'ppf'; did you mean 'ppfc'? (kinds: ppfc",
        ),
    ],
)  # fmt: skip
def test_a_misspelt_kind_lists_the_kinds(key: tuple, value: object, expected: str) -> None:
    data = yaml.safe_load(PAPER.read_text())
    data[key[0]][key[1]] = value
    with pytest.raises(ppfc_mj.ScenarioError) as err:
        ppfc_mj.parse_scenario(data, file="s.yaml")
    assert expected in str(err.value) and "Input tag" not in str(err.value)


def test_validate_takes_folders(tmp_path: Path) -> None:
    folder = tmp_path / "mine"
    (folder / "sub").mkdir(parents=True)
    (folder / "good.yaml").write_text(PAPER_SAFE.read_text())
    (folder / "sub" / "bad.yml").write_text("name: bad\n")
    (folder / "notes.txt").write_text("not a scenario")
    proc = cli("validate", folder, cwd=tmp_path)
    assert proc.returncode == 2
    assert f"{folder / 'good.yaml'}: valid" in proc.stdout
    assert f"{folder / 'sub' / 'bad.yml'}: drones: required key is missing" in proc.stderr
    assert "notes.txt" not in proc.stdout + proc.stderr
    (tmp_path / "empty").mkdir()
    proc = cli("validate", tmp_path / "empty", cwd=tmp_path)
    assert proc.returncode == 2 and "no *.yaml or *.yml scenario file" in proc.stderr


def test_validate_and_the_gate_read_a_folder_alike(tmp_path: Path) -> None:
    from ppfc_mj import pytest_plugin
    from ppfc_mj.scenario import load

    assert pytest_plugin.SUFFIXES == load.SUFFIXES
    (tmp_path / "a.yaml").write_text("name: a\n")
    (tmp_path / "b.yml").write_text("name: b\n")
    (tmp_path / "c.txt").write_text("")
    assert pytest_plugin._scenario_files(tmp_path) == load.scenario_files(tmp_path)
    assert [p.name for p in load.scenario_files(tmp_path)] == ["a.yaml", "b.yml"]


# --- the Python API ------------------------------------------------------------------------------


def test_run_result_has_a_short_repr_and_a_position_error_series() -> None:
    result = ppfc_mj.simulate(ppfc_mj.load_scenario(PAPER).with_overrides(duration=0.3))
    text = repr(result)
    assert text.startswith("<RunResult 'paper' completed: 4 drones, 31 samples over 0.30 s")
    assert "min distance" in text and len(text) < 600 and "\n" not in text
    err = result.position_error
    assert err.shape == result.position.shape == (31, 4, 3)
    assert (err == result.position - result.desired_position).all()
    slot = result.spec.reference.sample(0.0).position + [-0.4, 0.0, 0.0]  # Table 2, follower 1
    assert err[0, 1] == pytest.approx([1.7, 1.7, 0.0] - slot)


def test_api_doc_names_every_series() -> None:
    result = ppfc_mj.simulate(ppfc_mj.load_scenario(PAPER).with_overrides(duration=0.05))
    doc = (ROOT / "docs" / "api.md").read_text()
    missing = [name for name in result.series if f"`{name}`" not in doc]
    assert not missing, f"series missing from docs/api.md: {missing}"


# --- export-model --------------------------------------------------------------------------------


def test_export_model_never_overwrites_without_force(tmp_path: Path) -> None:
    out = tmp_path / "model.xml"
    out.write_text("<mujoco/>")  # someone's file
    proc = cli("export-model", PAPER, "-o", out, cwd=tmp_path)
    assert proc.returncode == 2 and "already exists" in proc.stderr and "--force" in proc.stderr
    assert out.read_text() == "<mujoco/>"
    proc = cli("export-model", PAPER, "-o", out, "--force", cwd=tmp_path)
    assert proc.returncode == 0 and "<mujoco" in out.read_text() and len(out.read_text()) > 100
