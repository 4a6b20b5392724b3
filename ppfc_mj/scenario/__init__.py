"""Scenarios as data: the schema, reading YAML files with ``--set`` overrides, and formation
generation. Pure data (pydantic, PyYAML); the built parts come from :mod:`ppfc_mj.runspec`.
"""

from ppfc_mj.scenario.load import (
    apply_assignments,
    parse_scenario,
    read_scenario,
    scenario_files,
)
from ppfc_mj.scenario.schema import EXPECTABLE, Bound, Scenario

__all__ = [
    "Scenario",
    "Bound",
    "EXPECTABLE",
    "parse_scenario",
    "read_scenario",
    "apply_assignments",
    "scenario_files",
]
