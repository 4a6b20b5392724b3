"""Where the shipped model and scenario files live, installed or in a source checkout."""

from __future__ import annotations

from pathlib import Path

__all__ = ["models_dir", "scenarios_dir", "suite_dir"]

_PKG = Path(__file__).resolve().parent


def _find(name: str) -> Path:
    # Installed: ppfc_mj/<name>/ (package-dir mapping). Source checkout: <repo>/<name>/.
    for candidate in (_PKG / name, _PKG.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"ppfc-mj data folder '{name}' not found next to {_PKG}")


def models_dir() -> Path:
    """Folder holding ``quadrotor.xml`` and ``arena.xml``."""
    return _find("models")


def scenarios_dir() -> Path:
    """Folder holding the shipped scenario YAML files."""
    return _find("scenarios")


def suite_dir() -> Path:
    """Folder holding the benchmark suite (``suite.yaml`` and its task scenarios): installed
    ``ppfc_mj/suite/``, in a source checkout ``<repo>/benchmark/``."""
    for candidate in (_PKG / "suite", _PKG.parent / "benchmark"):
        if (candidate / "suite.yaml").is_file():
            return candidate
    raise FileNotFoundError(f"ppfc-mj benchmark suite not found next to {_PKG}")
