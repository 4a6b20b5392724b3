"""The Python API: load a scenario (schema and every cross-check), run it, get its summary.

::

    import ppfc_mj
    scenario = ppfc_mj.load_scenario("scenarios/paper.yaml")   # raises ppfc_mj.ScenarioError
    result = ppfc_mj.simulate(scenario)
    print(result.summary["min_distance_m"])
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ppfc_mj.analysis.certificate import certify
from ppfc_mj.analysis.metrics import summarize
from ppfc_mj.errors import ScenarioError
from ppfc_mj.runspec import RunSpec, build
from ppfc_mj.scenario import Scenario, read_scenario
from ppfc_mj.scenario import parse_scenario as _parse
from ppfc_mj.sim.result import RunResult

__all__ = ["load_scenario", "parse_scenario", "build_checked", "simulate"]


def build_checked(scenario: Scenario) -> RunSpec:
    """:func:`~ppfc_mj.runspec.build` plus ``safety.require_certificate``.

    Raises:
        ScenarioError: a cross-field problem, or a required certificate that fails.
    """
    spec = build(scenario)
    if scenario.safety.require_certificate:
        cert = certify(spec)
        if not cert.holds:
            raise ScenarioError(
                scenario.source_file, "safety.require_certificate",
                f"the a-priori certificate fails: {cert.reason}",
            )  # fmt: skip
    return spec


def load_scenario(path: str | Path, overrides: Sequence[str] = ()) -> Scenario:
    """Read and validate a scenario YAML file, with optional ``key.path=value`` overrides.

    Raises:
        ScenarioError: for every bad input (missing file, directory, empty file, YAML syntax,
            unknown keys, wrong types, NaN, out-of-range or meaningless values, |E(0)| >= rho0,
            an unreachable topology, counts that do not match the drones).
    """
    scenario = read_scenario(path, overrides)
    build_checked(scenario)
    return scenario


def parse_scenario(data: Any, file: str | None = None, text: str = "") -> Scenario:
    """Validate a mapping (e.g. from YAML) into a scenario, with every cross-check."""
    scenario = _parse(data, file=file, text=text)
    build_checked(scenario)
    return scenario


def simulate(
    scenario: Scenario | RunSpec,
    *,
    progress: bool | None = None,
    on_block: Callable[[int, int], None] | None = None,
    on_rows: Callable[[Any, dict[str, Any]], None] | None = None,
) -> RunResult:
    """Run a scenario headless and return its :class:`RunResult`, ``.summary`` included.

    Args:
        scenario: a validated scenario (see :func:`load_scenario`) or its built
            :class:`~ppfc_mj.runspec.RunSpec`.
        progress: show a progress bar on stderr; ``None`` = only when stderr is a terminal.
        on_block: called as ``on_block(steps_done, steps_total)`` about every 1 % of the run.
        on_rows: called with ``on_block`` as ``on_rows(t, series)``, the rows logged so far
            (``ppfc_mj.record.live`` streams them to a viewer).
    """
    import sys

    from ppfc_mj.sim.loop import run  # MuJoCo loads with the first simulation

    spec = scenario if isinstance(scenario, RunSpec) else build_checked(scenario)
    result = run(spec, progress=sys.stderr.isatty() if progress is None else progress,
                 on_block=on_block, on_rows=on_rows)  # fmt: skip
    result.summary = summarize(result)
    return result
