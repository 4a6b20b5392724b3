"""The README's minimal scenario and the controller tutorial, executed as a user would run them.

The minimal scenario flies for its full 10 s and must end as the README says. Every
``PYTHONPATH=examples ppfc-mj ...`` command of docs/tutorial-controller.md is read from the page
and run through the real command, shortened (``--duration``) and into a temporary folder, so a
command that stops working fails here. The tutorial's compiled controller must fly the numpy
trajectory on its compiled step. That the files shown in the README and the tutorial are the
files in ``examples/`` is checked by ``tests/test_docs.py`` (their rendered blocks).
"""

from __future__ import annotations

import json
import re
import shlex
import sys
from pathlib import Path

import numpy as np
import pytest

from ppfc_mj.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
TUTORIAL = ROOT / "docs" / "tutorial-controller.md"
PREFIX = "PYTHONPATH=examples ppfc-mj "


@pytest.fixture
def on_path(monkeypatch):
    """``PYTHONPATH=examples``: for this process and the sweep's workers."""
    monkeypatch.syspath_prepend(str(EXAMPLES))
    monkeypatch.setenv("PYTHONPATH", f"{EXAMPLES}:{ROOT}")
    monkeypatch.chdir(ROOT)
    yield
    for name in ("my_controller", "my_cascade"):
        sys.modules.pop(name, None)


def test_the_minimal_scenario_flies_as_the_readme_says(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    said = re.search(r"ppfc-mj run examples/minimal\.yaml .*# exit (\d), min distance ([\d.]+) m",
                     readme)  # fmt: skip
    assert said, "the README's tour no longer says what the minimal scenario gives"
    out = tmp_path / "minimal"
    code = main(["run", "examples/minimal.yaml", "-o", str(out), "--quiet", "--no-record"])
    summary = json.loads((out / "summary.json").read_text())
    assert code == int(said[1]) == 0 and summary["safe"] is True
    assert summary["duration_s"] == summary["simulated_s"] == 10.0
    assert f"{summary['min_distance_m']:.3f}" == said[2]
    assert summary["funnel_breaches"] == 0 and summary["collisions"] == 0


def _tutorial_commands() -> list[str]:
    text = TUTORIAL.read_text(encoding="utf-8")
    blocks = re.findall(r"```bash\n(.*?)```", text, re.S)
    return [line[len(PREFIX):] for b in blocks for line in b.splitlines()
            if line.startswith(PREFIX)]  # fmt: skip


COMMANDS = _tutorial_commands()


def test_the_tutorial_shows_every_step():
    kinds = [c.split()[0] for c in COMMANDS]
    assert kinds.count("run") >= 3 and "compare" in kinds and "sweep" in kinds, kinds
    assert any("safety_filter.kind=cbf" in c for c in COMMANDS)
    assert any("controller.backend=numpy" in c for c in COMMANDS)


@pytest.mark.parametrize("command", COMMANDS, ids=[c.split(" -o ")[0][:60] for c in COMMANDS])
def test_every_tutorial_command_runs(command, tmp_path, on_path):
    argv = shlex.split(command)
    k = argv.index("-o")
    argv[k + 1] = str(tmp_path / Path(argv[k + 1]).name)
    argv += ["--duration", "0.3", "--quiet"]
    if argv[0] in ("run", "compare"):
        argv.append("--no-record")
    if argv[0] == "sweep":
        argv += ["--executor", "serial", "--no-plots"]
    code = main(argv)
    out = Path(argv[k + 1])
    if argv[0] == "run":  # 0 safe or 1 unsafe: a verdict, not a failure of the command
        assert code in (0, 1), command
        summary = json.loads((out / "summary.json").read_text())
        assert summary["status"] == "completed" and summary["simulated_s"] == 0.3
        if "safety_filter.kind=cbf" in command:
            assert summary["safety_filter"] == "cbf"
    else:
        assert code == 0, command
        assert any(out.iterdir())


def test_the_compiled_step_flies_the_numpy_trajectory(on_path):
    import ppfc_mj

    runs = {}
    for backend in ("numpy", "numba"):
        s = ppfc_mj.load_scenario(ROOT / "scenarios" / "paper_safe.yaml", [
            "controller.kind=my_cascade:CascadePD", f"controller.backend={backend}",
            "duration=0.5"])  # fmt: skip
        runs[backend] = ppfc_mj.simulate(s, progress=False)
    a, b = runs["numpy"], runs["numba"]
    assert a.status == b.status == "completed"
    assert np.abs(a.position - b.position).max() < 1e-9
    assert np.abs(a.series["formation_error"] - b.series["formation_error"]).max() < 1e-9
