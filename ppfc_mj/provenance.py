"""What made a run: the ppfc-mj version and the versions of the packages its numbers depend on.

``summary.json`` records both (``ppfc_mj_version``, ``versions``) and ``ppfc-mj --version`` prints
them, so two runs can be told apart and a result traced to the code that made it.
"""

from __future__ import annotations

import os
import platform
from functools import cache
from importlib import metadata

__all__ = ["VERSION", "DEPENDENCIES", "versions", "describe", "cpu_model", "machine"]

VERSION = "0.1.0"
"""The ppfc-mj version (``pyproject.toml`` reads it from here)."""

DEPENDENCIES = ("mujoco", "numpy", "numba", "dm-control", "rerun-sdk", "pydantic", "pyarrow")
"""The installed packages whose versions a run records: physics, numerics, compiler, recording."""


@cache
def versions() -> dict[str, str | None]:
    """``{"python": ..., package: version or None when it is not installed}``."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in DEPENDENCIES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def cpu_model() -> str:
    """The processor's name as the operating system reports it (``/proc/cpuinfo``'s
    ``model name`` on Linux, else :func:`platform.processor`), ``"unknown"`` when neither says."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def machine() -> dict[str, object]:
    """Where a measurement was made, for the result files of ``bench`` and ``claims``: the CPU
    model, the cores this process may use, the 1-minute load average at the time (a loaded
    machine's timings are slower), the platform and :func:`versions`."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count()
    try:
        load = round(os.getloadavg()[0], 2)
    except (AttributeError, OSError):
        load = None
    return {"cpu_model": cpu_model(), "cpus": cores, "load_1min": load,
            "platform": platform.platform(), **versions()}  # fmt: skip


def describe() -> str:
    """``ppfc-mj 0.1.0 (python 3.11.7, mujoco 3.3.7, ...)``: the ``--version`` line."""
    deps = ", ".join(f"{k} {v or 'not installed'}" for k, v in versions().items())
    return f"ppfc-mj {VERSION} ({deps})"
