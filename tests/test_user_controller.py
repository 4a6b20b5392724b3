"""A user's own controller, ``controller.kind: module:Class``: found on the Python path, checked
with one-line errors at ``controller.kind``, its ``params`` reaching it, and the worked example
(``examples/my_controller.py``) flying ``paper_safe`` through the API and the CLI."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from ppfc_mj import ScenarioError, load_scenario, simulate
from ppfc_mj.control.base import REQUIRED_TELEMETRY, ControllerLookupError, controller_class

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
PAPER_SAFE = ROOT / "scenarios" / "paper_safe.yaml"
EXAMPLE = EXAMPLES / "my_controller.yaml"
KIND = "my_controller:FormationPD"
_EXAMPLE_IMPORT = "from my_controller import FormationPD\n"


@pytest.fixture
def on_path(monkeypatch, tmp_path):
    """``write(name, source)``: a module ``name`` importable from a fresh folder on sys.path
    (the example's folder is on it too)."""
    monkeypatch.syspath_prepend(str(EXAMPLES))
    monkeypatch.syspath_prepend(str(tmp_path))

    def write(name: str, source: str) -> None:
        (tmp_path / f"{name}.py").write_text(textwrap.dedent(source))
        monkeypatch.delitem(sys.modules, name, raising=False)

    return write


def _load(kind: str, *more: str):
    return load_scenario(
        PAPER_SAFE, [f"controller.kind={kind}", "controller.backend=numpy", "duration=0.2", *more]
    )


def _error(kind: str, *more: str) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        _load(kind, *more)
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(PAPER_SAFE)), message
    return info.value


def test_no_such_module_says_how_modules_are_found():
    err = _error("no_such_module_here:Thing")
    assert err.key_path == "controller.kind"
    assert "no module named 'no_such_module_here' on the Python path" in err.reason
    assert "PYTHONPATH" in err.reason and "not searched" in err.reason


def test_no_such_class_offers_the_modules_controllers(on_path):
    on_path("pd_one", _EXAMPLE_IMPORT + "Other = 3\n")
    err = _error("pd_one:FormationDP")
    assert err.key_path == "controller.kind"
    assert "has no 'FormationDP'; did you mean 'FormationPD'?" in err.reason


def test_not_a_controller_subclass(on_path):
    on_path("pd_two", "class NotOne:\n    pass\n\n\ndef helper():\n    pass\n")
    assert "is a class, not a subclass of ppfc_mj.control.base.Controller" in (
        _error("pd_two:NotOne").reason
    )
    assert "is a function, not a subclass" in _error("pd_two:helper").reason


def test_an_exception_while_importing_is_named(on_path):
    on_path("pd_three", "import math\nvalue = 1 / 0\n")
    err = _error("pd_three:Anything")
    assert err.reason == (
        "pd_three:Anything: importing module 'pd_three' raised ZeroDivisionError: division by zero"
    )
    on_path("pd_four", "import a_dependency_that_is_not_installed\n")
    err = _error("pd_four:Anything")  # a missing import inside the module is not "no module"
    assert "importing module 'pd_four' raised ModuleNotFoundError" in err.reason


def test_an_abstract_class_and_a_broken_telemetry_contract(on_path):
    on_path(
        "pd_five",
        """
        from ppfc_mj.control.base import Controller

        class Half(Controller):
            def reset(self):
                pass
        """,
    )
    assert "does not implement" in _error("pd_five:Half").reason
    on_path("pd_six", _EXAMPLE_IMPORT + "class Quiet(FormationPD):\n    telemetry_widths = {}\n")
    err = _error("pd_six:Quiet")
    assert "telemetry_widths must hold " + ", ".join(REQUIRED_TELEMETRY) in err.reason


def test_a_controller_without_a_compiled_step_needs_the_numpy_backend(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))
    err = _error(KIND, "controller.backend=numba")
    assert err.key_path == "controller.backend"
    assert err.reason == f"controller '{KIND}' has no compiled step: use controller.backend: numpy"


def test_params_reach_the_class_and_its_errors_name_the_key(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))
    spec_gains = _spec_params("controller.params={kp: [1, 2, 3], attitude_kd: 7}")
    np.testing.assert_array_equal(spec_gains.kp, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(spec_gains.attitude_kd, [7.0, 7.0, 7.0])
    np.testing.assert_array_equal(spec_gains.kd, [8.0, 8.0, 8.0])  # the example's default
    assert spec_gains.max_tilt_deg == 75.0  # the shared keys arrive too (the whole block)
    err = _error(KIND, "controller.params={kq: 1}")
    assert err.key_path == "controller" and "params: unknown key 'kq'" in err.reason


def _spec_params(override: str):
    from ppfc_mj.runspec import build

    return build(_load(KIND, override)).controller_params


def test_the_lookup_error_is_one_line_for_an_unknown_builtin():
    with pytest.raises(ControllerLookupError, match="unknown controller kind 'nope'"):
        controller_class("nope")


def test_the_example_flies_paper_safe_through_the_api(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))
    scenario = load_scenario(EXAMPLE).with_overrides(duration=1.0)
    result = simulate(scenario, progress=False)
    s = result.summary
    assert result.status == "completed" and s["controller"] == KIND
    assert set(REQUIRED_TELEMETRY) <= set(result.series)
    assert "d_hat_position" not in result.series and s["observer_error_position"] is None
    assert s["funnel_breaches"] == 0 and s["min_distance_m"] > s["safety_distance_m"]
    # The PD closes the formation error: the largest |E| shrinks by more than half in 1 s.
    e = np.abs(result.formation_error)
    assert e[-1].max() < 0.5 * e[0].max()


def test_the_example_runs_through_the_cli(tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(EXAMPLES)])}
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "ppfc_mj.cli", "run", str(EXAMPLE), "--duration", "1",
         "--out", str(out), "--no-record"],
        env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controller"] == KIND and summary["status"] == "completed"
    assert "verdict: SAFE" in proc.stdout
    # Without the example on the path: one line, exit 2.
    env["PYTHONPATH"] = str(ROOT)
    proc = subprocess.run(
        [sys.executable, "-m", "ppfc_mj.cli", "validate", str(EXAMPLE)],
        env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "no module named 'my_controller'" in proc.stderr
