"""Shared fixtures. ``scenario_run`` runs each scenario once per session, for every test file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from ppfc_mj.sim.result import RunResult


@pytest.fixture(scope="session")
def scenario_run():
    """``scenario_run(path, **overrides) -> RunResult``, cached for the whole session.

    ``overrides`` go to ``Scenario.with_overrides`` (``seed``, ``duration``). The key is the
    resolved path plus the overrides, so the safety gate and the closed-loop tests share one run
    of each scenario. Treat the result as read-only: other tests get the same object.
    """
    from ppfc_mj import load_scenario, simulate

    cache: dict[tuple, RunResult] = {}

    def run(path: str | Path, **overrides: Any) -> RunResult:
        overrides = {k: v for k, v in overrides.items() if v is not None}
        key = (str(Path(path).resolve()), tuple(sorted(overrides.items())))
        if key not in cache:
            scenario = load_scenario(path).with_overrides(**overrides)
            result = simulate(scenario, progress=False)
            if result.status == "interrupted":  # Ctrl-C: stop the session, cache nothing
                raise KeyboardInterrupt(result.reason)
            cache[key] = result
        return cache[key]

    return run
