"""What ``pip install .`` ships: every package of the source tree, and the data folders."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_is_installed() -> None:
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    block = re.search(r"^packages = \[(.*?)\]", text, re.S | re.M)
    assert block, "pyproject.toml lists no packages"
    listed = set(re.findall(r'"([^"]+)"', block.group(1)))
    on_disk = {
        ".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "ppfc_mj").rglob("__init__.py")
    }
    assert on_disk <= listed, f"not installed: {sorted(on_disk - listed)}"
    data = {"ppfc_mj.models", "ppfc_mj.scenarios"}
    assert listed - on_disk == data, sorted(listed - on_disk)
