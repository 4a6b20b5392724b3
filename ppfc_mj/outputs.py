"""Writing a run's outputs safely: temporary names renamed when complete, no silent overwrite."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from ppfc_mj.errors import PpfcError

__all__ = [
    "OutputError",
    "prepare_out_dir",
    "holds_run",
    "default_out_dir",
    "write_json_atomic",
    "write_text_atomic",
    "json_safe",
    "OUTPUT_FILES",
    "COMPARE_FILES",
    "CLAIMS_FILES",
]

COMPARE_FILES = ("compare.json", "compare.csv", "compare.rrd")  # what `ppfc-mj compare` writes
CLAIMS_FILES = ("claims.json", "claims.md")  # what `ppfc-mj claims` writes
OUTPUT_FILES = ("summary.json", "recording.rrd", "error.txt", "scenario.yaml", *COMPARE_FILES,
                *CLAIMS_FILES)  # fmt: skip
"""Files that mark a folder as holding an earlier run's (or comparison's) outputs."""


class OutputError(PpfcError):
    """The output folder cannot be used (it holds an earlier run, or is not writable)."""


def holds_run(out: Path) -> list[str]:
    """The run outputs already in ``out`` (empty: it holds no earlier run)."""
    return [name for name in OUTPUT_FILES if (out / name).exists()]


def prepare_out_dir(out: Path, force: bool) -> None:
    """Create ``out``; refuse when it already holds a run's outputs unless ``force``."""
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out}: exists and is not a directory")
    existing = holds_run(out)
    if existing and not force:
        raise OutputError(
            f"{out}: already holds an earlier run ({', '.join(existing)}); "
            "choose another --out or pass --force to overwrite"
        )
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{out}: cannot create the output folder: {exc.strerror}") from None
    if not os.access(out, os.W_OK):
        raise OutputError(f"{out}: the output folder is not writable")


def default_out_dir(base: Path, stem: str) -> Path:
    """``base/stem``, or ``base/stem-2``, ``-3``... if an earlier run already used that name."""
    out = base / stem
    k = 2
    while out.exists() and holds_run(out):
        out = base / f"{stem}-{k}"
        k += 1
    return out


def json_safe(value: Any) -> Any:
    """``value`` with every NaN or infinite float replaced by ``None`` (JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    """Write JSON to ``path.tmp`` and rename it over ``path`` once complete.

    Non-finite floats (a diverged run) are written as ``null``. An error or Ctrl-C part-way
    leaves ``path`` as it was and no temporary file behind.
    """
    write_text_atomic(path, json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n")


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path.tmp`` and rename it over ``path`` once complete (an error or
    Ctrl-C part-way leaves ``path`` as it was and no temporary file behind)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
        raise
