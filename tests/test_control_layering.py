"""ppfc_mj.control is the pure-numpy layer: importing it must not pull in the simulator,
the configuration stack or the scenario module; only a controller's compiled step loads numba."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = ("mujoco", "dm_control", "pydantic", "yaml", "rerun", "ppfc_mj.scenario")
EXPECTED = {
    "base",
    "mixer",
    "topology",
    "laws.attitude",
    "laws.command_filter",
    "laws.coupling",
    "laws.funnel",
    "laws.network",
    "laws.observer",
    "laws.position",
    "laws.cascade",
    "laws.pid",
    "laws.sliding",
    "cascade",
    "cascade.controller",
    "cascade.compiled",
    "pid",
    "pid.controller",
    "pid.params",
    "pid.compiled",
    "smc",
    "smc.controller",
    "smc.params",
    "smc.compiled",
    "ppfc",
    "ppfc.controller",
    "ppfc.params",
    "ppfc.compiled",
    "laws.geometric",
    "geometric",
    "geometric.controller",
    "geometric.params",
    "geometric.compiled",
}
COMPILED = ".compiled"  # a controller's compiled step may load numba (and only these)
NUMBA_OWN = ("yaml",)  # numba reads its .numba_config.yaml itself

_PROBE = """
import importlib, json, pkgutil, sys
forbidden = {forbidden!r}

def loaded():
    return sorted(m for m in sys.modules
                  if any(m == f or m.startswith(f + ".") for f in forbidden))

before = loaded()
import ppfc_mj.control as pkg
report = {{"before": before, "modules": [], "pulled": {{}}, "numba": {{}}}}
names = sorted(i.name for i in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."))
names.sort(key=lambda name: name.endswith(".compiled"))  # the numba users last
for name in names:
    importlib.import_module(name)
    short = name[len(pkg.__name__) + 1:]
    report["modules"].append(short)
    report["pulled"][short] = loaded()
    report["numba"][short] = "numba" in sys.modules
print(json.dumps(report))
"""


def test_control_package_imports_no_simulator_or_config_stack() -> None:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    proc = subprocess.run(
        [sys.executable, "-c", _PROBE.format(forbidden=FORBIDDEN)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["before"] == []  # a fresh interpreter
    assert EXPECTED <= set(report["modules"]), report["modules"]
    # Modules are imported one after another: the first one that pulls in a forbidden module
    # is named here.
    offenders = {
        name: [m for m in mods if not name.endswith(COMPILED) or not m.startswith(NUMBA_OWN)]
        for name, mods in report["pulled"].items()
    }
    offenders = {name: mods for name, mods in offenders.items() if mods}
    assert not offenders, f"ppfc_mj.control modules import {offenders}"
    # The readable path needs no numba: modules are imported compiled ones last.
    with_numba = {n for n, on in report["numba"].items() if on and not n.endswith(COMPILED)}
    assert not with_numba, f"numpy-path modules import numba: {sorted(with_numba)}"
