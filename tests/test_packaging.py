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
    data = {"ppfc_mj.models", "ppfc_mj.scenarios", "ppfc_mj.tunes", "ppfc_mj.suite"}
    assert listed - on_disk == data, sorted(listed - on_disk)


def _declared() -> set[str]:
    """Distribution names in pyproject's dependencies and optional dependencies."""
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    names = set()
    for block in re.findall(r"^(?:dependencies|test) = \[(.*?)\]", text, re.S | re.M):
        for spec in re.findall(r'"([^"]+)"', block):
            names.add(re.split(r"[<>=!~\[ ;]", spec, maxsplit=1)[0].lower().replace("_", "-"))
    return names


def test_every_third_party_import_is_declared() -> None:
    """Each module the package imports (anywhere, also inside functions) is installed by a
    distribution that pyproject.toml declares; pytest only for the pytest plugin, which pytest
    itself loads."""
    import ast
    import importlib.metadata as md
    import sys

    providers = md.packages_distributions()
    declared = _declared()
    missing = {}
    for f in sorted((ROOT / "ppfc_mj").rglob("*.py")):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                tops = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                tops = [node.module.split(".")[0]]
            else:
                continue
            for top in tops:
                if top in sys.stdlib_module_names or top == "ppfc_mj":
                    continue
                if top == "pytest" and f.name == "pytest_plugin.py":
                    continue
                dists = {d.lower().replace("_", "-") for d in providers.get(top, [top])}
                if not dists & declared:
                    missing.setdefault(top, set()).add(f.relative_to(ROOT).as_posix())
    assert not missing, f"imported but not declared in pyproject.toml: {missing}"
