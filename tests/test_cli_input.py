"""Bad input through the real command: one line on stderr, exit 2, no traceback, nothing touched.

Each case runs ``python -m ppfc_mj.cli`` in a subprocess, in its own scratch folder that holds an
"earlier run" (``out/summary.json`` with known bytes). The checks: exit code 2; stderr is exactly
one line ``ppfc-mj: error: FILE: KEY.PATH: reason`` naming the file, the key path and the reason;
no traceback; and the scratch folder, ``--out`` included, is byte-for-byte and timestamp-for-
timestamp as it was (nothing written, nothing created, no ``runs/`` folder). Most cases use
``validate`` (cheaper), a few ``run`` and one ``export-model``. ``tests/test_scenario.py`` covers
many more bad inputs through the Python API.

The subprocesses of all selected cases start together in a thread pool (each one spends most of
its time importing), so the module takes a few seconds, not one second per case.
"""

from __future__ import annotations

import copy
import math
import os
import subprocess
import sys
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.yaml"
EARLIER_RUN = b'{"scenario": "an earlier run", "safe": true}\n'  # out/summary.json beforehand
MARKER = "TAG_WAS_EXECUTED"  # the python-tag case would create this file if tags ran

Builder = Callable[[Path], Path]


def set_key(data: dict[str, Any], dotted: str, value: Any) -> None:
    """Set ``a.b[2].c`` in raw scenario data."""
    node: Any = data
    parts = dotted.replace("]", "").replace("[", ".").split(".")
    for part in parts[:-1]:
        node = node[int(part)] if part.isdigit() else node.setdefault(part, {})
    last = parts[-1]
    node[int(last) if last.isdigit() else last] = value


def edited(*changes: tuple[str, Any]) -> Builder:
    """paper.yaml with ``(key_path, value)`` changes, written as ``bad.yaml``."""

    def build(tmp: Path) -> Path:
        data = copy.deepcopy(yaml.safe_load(PAPER.read_text(encoding="utf-8")))
        for key, value in changes:
            set_key(data, key, value)
        path = tmp / "bad.yaml"
        path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
        return path

    return build


def text(content: str) -> Builder:
    def build(tmp: Path) -> Path:
        path = tmp / "bad.yaml"
        path.write_text(content.replace("{tmp}", str(tmp)), encoding="utf-8")
        return path

    return build


def paper_itself(tmp: Path) -> Path:
    return PAPER


def missing(tmp: Path) -> Path:
    return tmp / "no_such_scenario.yaml"


def directory(tmp: Path) -> Path:
    (tmp / "scenario_dir.yaml").mkdir()
    return tmp / "scenario_dir.yaml"


PYTHON_TAG = text(
    PAPER.read_text(encoding="utf-8").replace(
        "description: >-",
        'description: !!python/object/apply:os.system ["touch {tmp}/' + MARKER + '"]\nx: >-',
    )
)
WAYPOINTS = {"kind": "waypoints", "points": [[0, 2, 0], [1, 2, 1], [2, 2, 2]], "times": [0, 5, 5]}


@dataclass(frozen=True)
class Case:
    id: str
    command: str  # validate | run | export-model
    build: Builder
    key_path: str  # "" for errors about the file as a whole
    fragment: str  # part of the reason
    extra: tuple[str, ...] = ()  # more arguments after the scenario
    out: bool = True  # pass --out (run only)


# fmt: off
CASES = [
    # --- validate: the cheap command, most cases
    Case("empty_file", "validate", text(""), "", "the file is empty"),
    Case("yaml_syntax_error", "validate", text("name: x\ndrones: [1, 2\n"), "",
         "YAML syntax error at line 3"),
    Case("top_level_list", "validate", text("- name: paper\n- seed: 1\n"), "",
         "must hold a mapping of scenario keys, it is a list"),
    Case("unknown_key_did_you_mean", "validate", edited(("controller.obsever", {})),
         "controller.obsever", "unknown key 'obsever'; did you mean 'observer'?"),
    Case("wrong_type", "validate", edited(("duration", "long")), "duration", "valid number"),
    Case("nan", "validate", edited(("drones[3].velocity", [0.1, math.nan, 0])),
         "drones[3].velocity[1]", "finite number"),
    Case("vec3_two_entries", "validate", edited(("drones[1].position", [1.7, 1.7])),
         "drones[1].position", "must be a list of 3 numbers [x, y, z], got 2"),
    Case("inertia_triangle_inequality", "validate", edited(("platform.inertia", [1, 1, 3])),
         "platform.inertia", "triangle inequality"),
    Case("thrust_min_ge_max", "validate",
         edited(("platform.thrust_min", 7.0), ("platform.thrust_max", 6.0)),
         "platform.thrust_min", "must be below thrust_max"),
    Case("control_rate_not_dividing", "validate", edited(("physics.control_rate", 300)),
         "physics.control_rate", "divided by a whole number"),
    Case("command_filter_too_fast", "validate",
         edited(("controller.command_filter.natural_frequency", 950)),
         "controller.command_filter.natural_frequency", "stable filter"),
    Case("pinning_count", "validate", edited(("topology.pinning", [1, 1, 0, 1, 0])),
         "topology.pinning", "5 entries for 4 drones"),
    Case("edge_to_nonexistent_drone", "validate",
         edited(("topology.edges", [{"receiver": 1, "sender": 2}, {"receiver": 9, "sender": 0}])),
         "topology.edges[1].receiver", "drone 9 does not exist"),
    Case("edge_self_loop", "validate", edited(("topology.edges", [{"receiver": 2, "sender": 2}])),
         "topology.edges[0]", "cannot be its own neighbour"),
    Case("unreachable_topology", "validate",
         edited(("topology.pinning", [1, 0, 0, 0]), ("topology.edges", [])),
         "topology", "no path from a pinned drone"),
    Case("waypoints_not_increasing", "validate", edited(("reference.path", WAYPOINTS)),
         "reference.path.times", "strictly increasing"),
    Case("unknown_reference_kind", "validate", edited(("reference.path.kind", "spiral")),
         "reference.path.kind", "'spiral'"),
    Case("rho_inf_above_rho0", "validate", edited(("funnel.rho_inf", 3.0)), "funnel.rho_inf",
         "must not exceed rho0"),
    Case("unknown_expect_metric", "validate", edited(("expect.min_distanse_m", {"max": 1})),
         "expect.min_distanse_m", "unknown metric; did you mean 'min_distance_m'?"),
    Case("expect_safe_3", "validate", edited(("expect.safe", 3)), "expect.safe",
         "must be true or false"),
    Case("set_bad_key_validate", "validate", paper_itself, "funnel.rh0", "did you mean 'rho0'?",
         extra=("--set", "funnel.rh0=3.0")),
    # --- run: bad input stops before anything is written
    Case("missing_file_no_out", "run", missing, "", "no such file", out=False),
    Case("directory", "run", directory, "", "is a directory"),
    Case("python_tag_not_executed", "run", PYTHON_TAG, "description",
         "could not determine a constructor for the tag"),
    Case("initial_error_outside_funnel", "run", edited(("funnel.rho0", 2.0)), "funnel.rho0",
         "the funnel must contain the initial formation error"),
    Case("drone_platform_override", "run", edited(("drones[2].platform", {"mass": -1.0})),
         "drones[2].platform.mass", "must be a finite value > 0"),
    Case("set_bad_key_run", "run", paper_itself, "funnel.rho00", "did you mean 'rho0'?",
         extra=("--set", "funnel.rho00=3.0")),
    Case("seed_negative", "run", paper_itself, "seed", "must be >= 0", extra=("--seed", "-1")),
    Case("duration_nan", "run", paper_itself, "duration", "finite",
         extra=("--duration", "nan")),
    # --- export-model: no model file written
    Case("export_bad_scenario", "export-model", edited(("platform.mass", 0)), "platform.mass",
         "must be a finite value > 0"),
]
# fmt: on


@dataclass
class Outcome:
    case: Case
    workdir: Path
    scenario: Path
    argv: list[str]
    before: dict[str, Any]
    proc: subprocess.CompletedProcess | None = None
    after: dict[str, Any] = field(default_factory=dict)


def snapshot(folder: Path) -> dict[str, Any]:
    """Every path under ``folder`` with its bytes, mtime and inode (a rewrite changes them)."""
    out: dict[str, Any] = {}
    for p in sorted(folder.rglob("*")):
        st = p.stat()
        content = p.read_bytes() if p.is_file() else None
        out[str(p.relative_to(folder))] = (content, st.st_mtime_ns, st.st_ino)
    return out


def cli(args: list[str], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "ppfc_mj.cli", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def _prepare(case: Case, workdir: Path) -> Outcome:
    out = workdir / "out"
    out.mkdir()
    (out / "summary.json").write_bytes(EARLIER_RUN)
    scenario = case.build(workdir)
    argv = [case.command, str(scenario)]
    if case.command == "run":
        argv += ["--out", str(out)] if case.out else []
        argv += ["--no-record"]
    elif case.command == "export-model":
        argv += ["-o", str(workdir / "model.xml")]
    argv += list(case.extra)
    return Outcome(case, workdir, scenario, argv, snapshot(workdir))


@pytest.fixture(scope="module")
def outcomes(request, tmp_path_factory) -> dict[str, Outcome]:
    """Run every selected case's command, all at once."""
    selected = {
        item.callspec.id
        for item in request.session.items
        if item.module is request.module and hasattr(item, "callspec")
    }
    todo = [_prepare(c, tmp_path_factory.mktemp(c.id)) for c in CASES if c.id in selected]

    def go(o: Outcome) -> Outcome:
        o.proc = cli(o.argv, cwd=o.workdir)
        o.after = snapshot(o.workdir)
        return o

    with ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 2)) as pool:
        return {o.case.id: o for o in pool.map(go, todo)}


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_cli(case: Case, outcomes: dict[str, Outcome]):
    o = outcomes[case.id]
    proc = o.proc
    context = f"argv={o.argv}\nstdout={proc.stdout!r}\nstderr={proc.stderr!r}"
    assert proc.returncode == 2, context
    assert "Traceback" not in proc.stderr + proc.stdout, context
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and proc.stderr.endswith("\n"), context
    line = lines[0]
    assert line.startswith("ppfc-mj: error: "), context
    where = f"{o.scenario}: {case.key_path}: " if case.key_path else f"{o.scenario}: "
    assert where in line, context
    assert case.fragment in line, context
    assert proc.stdout == "", context
    # Nothing touched: the earlier run in --out byte-identical, nothing created anywhere.
    assert o.after == o.before
    assert (o.workdir / "out" / "summary.json").read_bytes() == EARLIER_RUN
    assert not (o.workdir / MARKER).exists()
    assert not (o.workdir / "runs").exists()


def test_at_least_15_cli_cases():
    assert len({c.id for c in CASES}) == len(CASES) >= 25
    assert len({c.key_path for c in CASES}) >= 20
    assert sum(c.command == "run" for c in CASES) >= 5


def test_validate_reports_each_bad_file_and_still_checks_the_good_ones(tmp_path):
    bad = edited(("topology.pinning", [1, 1]))(tmp_path)
    proc = cli(["validate", str(PAPER), str(bad)], cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [
        f"ppfc-mj: error: {bad}: topology.pinning: has 2 entries for 4 drones"
    ]
    assert f"{PAPER}: valid (4 drones, 40 s)" in proc.stdout
    assert "Traceback" not in proc.stdout + proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        pytest.param(["run", str(PAPER), "--seed", "abc"], "--seed: invalid int", id="seed_abc"),
        pytest.param(["run", str(PAPER), "--duration", "x"], "--duration", id="duration_x"),
        pytest.param(["validate"], "required: scenarios", id="validate_no_file"),
        pytest.param(["fly"], "invalid choice", id="unknown_command"),
    ],
)
def test_usage_errors_are_one_line_exit_2(args, fragment, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(
        [sys.executable, "-m", "ppfc_mj.cli", *args],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert fragment in lines[0] and "Traceback" not in proc.stderr
    assert list(tmp_path.iterdir()) == []  # nothing written


# --- the other commands' files and flags: sweep, compare, claims --------------------------------
SAFE = ROOT / "scenarios" / "paper_safe.yaml"
VARY = "vary:\n  funnel.rho0: {uniform: [2.7, 3.0]}\n"


def _sweep_text(body: str) -> Callable[[Path], None]:
    def build(tmp: Path) -> None:
        (tmp / "s.yaml").write_text(f"base: {SAFE}\n{body}", encoding="utf-8")

    return build


def _held(name: str, content: str = "{}") -> Callable[[Path], None]:
    """``tmp/held/NAME``: a folder that holds an earlier result (and a good sweep file)."""

    def build(tmp: Path) -> None:
        (tmp / "held").mkdir()
        (tmp / "held" / name).write_text(content, encoding="utf-8")
        _sweep_text(f"samples: 2\ncontrollers: [ppfc]\n{VARY}")(tmp)

    return build


GOOD_SWEEP = _sweep_text(f"samples: 2\ncontrollers: [ppfc]\n{VARY}")


@dataclass(frozen=True)
class ToolCase:
    id: str
    argv: tuple[str, ...]  # "{tmp}" is the case's scratch folder
    build: Callable[[Path], None]
    fragment: str  # in the one line, after "ppfc-mj: error: "


# fmt: off
TOOL_CASES = [
    ToolCase("sweep_missing_file", ("sweep", "{tmp}/none.yaml"), lambda tmp: None,
             "{tmp}/none.yaml: no such file"),
    ToolCase("sweep_yaml_syntax", ("sweep", "{tmp}/s.yaml"), _sweep_text("samples: [2\n"),
             "{tmp}/s.yaml: YAML syntax error at line"),
    ToolCase("sweep_vary_unknown_key", ("sweep", "{tmp}/s.yaml"),
             _sweep_text("samples: 2\nvary:\n  funnel.rh0: {uniform: [2.7, 3.0]}\n"),
             "{tmp}/s.yaml: vary.funnel.rh0: unknown key 'rh0'; did you mean 'rho0'?"),
    ToolCase("sweep_uniform_reversed", ("sweep", "{tmp}/s.yaml"),
             _sweep_text("samples: 2\nvary:\n  funnel.rho0: {uniform: [3.0, 2.7]}\n"),
             "{tmp}/s.yaml: vary.funnel.rho0: uniform: [low, high] needs low <= high"),
    ToolCase("sweep_samples_zero", ("sweep", "{tmp}/s.yaml"), _sweep_text(f"samples: 0\n{VARY}"),
             "{tmp}/s.yaml: samples: Input should be greater than or equal to 1"),
    ToolCase("sweep_unknown_controller", ("sweep", "{tmp}/s.yaml"),
             _sweep_text(f"samples: 2\ncontrollers: [ppcf]\n{VARY}"),
             "{tmp}/s.yaml: controllers[0]: unknown controller kind 'ppcf'"),
    ToolCase("sweep_base_missing", ("sweep", "{tmp}/s.yaml"),
             lambda tmp: (tmp / "s.yaml").write_text(f"base: none.yaml\nsamples: 2\n{VARY}"),
             "{tmp}/s.yaml: base: no such scenario file"),
    ToolCase("sweep_workers_zero", ("sweep", "{tmp}/s.yaml", "--workers", "0"), GOOD_SWEEP,
             "--workers: must be >= 1 (got 0)"),
    ToolCase("sweep_address_without_ray", ("sweep", "{tmp}/s.yaml", "--address", "auto"),
             GOOD_SWEEP, "--address needs --executor ray"),
    ToolCase("sweep_out_is_a_file", ("sweep", "{tmp}/s.yaml", "--out", "{tmp}/s.yaml"),
             GOOD_SWEEP, "{tmp}/s.yaml: exists and is not a directory"),
    ToolCase("sweep_out_holds_a_sweep", ("sweep", "{tmp}/s.yaml", "--out", "{tmp}/held"),
             _held("manifest.json", '{"fingerprint": "another"}'),
             "{tmp}/held: already holds a sweep (manifest.json); --resume continues it"),
    ToolCase("sweep_resume_another_sweep",
             ("sweep", "{tmp}/s.yaml", "--out", "{tmp}/held", "--resume"),
             _held("manifest.json", '{"fingerprint": "another"}'),
             "{tmp}/held: holds another sweep"),
    ToolCase("compare_unknown_controller",
             ("compare", str(SAFE), "--controllers", "ppcf", "--out", "{tmp}/c"), lambda tmp: None,
             "--controllers: unknown kind 'ppcf'; did you mean 'ppfc'?"),
    ToolCase("compare_out_holds_a_compare",
             ("compare", str(SAFE), "--controllers", "ppfc", "--out", "{tmp}/held"),
             _held("compare.json"), "{tmp}/held: already holds an earlier run (compare.json)"),
    ToolCase("compare_duration_nan",
             ("compare", str(SAFE), "--controllers", "ppfc", "--duration", "nan"),
             lambda tmp: None, f"{SAFE}: duration: must be a finite value"),
    ToolCase("compare_set_unknown_key",
             ("compare", str(SAFE), "--controllers", "ppfc", "--set", "funnel.rh0=3"),
             lambda tmp: None, f"{SAFE}: funnel.rh0: unknown key 'rh0'; did you mean 'rho0'?"),
    ToolCase("compare_bad_scenario", ("compare", "{tmp}/bad.yaml", "--controllers", "ppfc"),
             lambda tmp: edited(("platform.mass", 0))(tmp),
             "{tmp}/bad.yaml: platform.mass: must be a finite value > 0"),
    ToolCase("claims_out_holds_claims", ("claims", "--out", "{tmp}/held"), _held("claims.json"),
             "{tmp}/held: already holds an earlier run (claims.json)"),
]
# fmt: on


@pytest.fixture(scope="module")
def tool_outcomes(request, tmp_path_factory) -> dict[str, tuple[Path, Any, Any, Any]]:
    """Every selected tool case's command, all at once: (scratch, before, process, after)."""
    selected = {
        item.callspec.id
        for item in request.session.items
        if item.module is request.module and hasattr(item, "callspec")
    }
    todo = []
    for c in TOOL_CASES:
        if c.id in selected:
            tmp = tmp_path_factory.mktemp(c.id)
            c.build(tmp)
            todo.append((c, tmp, snapshot(tmp)))

    def go(job):
        c, tmp, before = job
        proc = cli([a.replace("{tmp}", str(tmp)) for a in c.argv], cwd=tmp)
        return c.id, (tmp, before, proc, snapshot(tmp))

    with ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 2)) as pool:
        return dict(pool.map(go, todo))


@pytest.mark.parametrize("case", TOOL_CASES, ids=[c.id for c in TOOL_CASES])
def test_bad_input_of_the_other_commands(case: ToolCase, tool_outcomes):
    """One line ``ppfc-mj: error: ...`` naming the file (and key) or the flag, exit 2, no
    traceback, and the scratch folder exactly as it was (no output folder made, the earlier
    result, the lock file not left, not even a folder's mtime changed)."""
    tmp, before, proc, after = tool_outcomes[case.id]
    context = f"stdout={proc.stdout!r}\nstderr={proc.stderr!r}"
    assert proc.returncode == 2, context
    assert "Traceback" not in proc.stderr + proc.stdout, context
    (line,) = proc.stderr.splitlines()
    assert line.startswith("ppfc-mj: error: "), context
    assert case.fragment.replace("{tmp}", str(tmp)) in line, context
    assert after == before and not (tmp / "runs").exists()
