"""The documentation stays true: it builds, its numbers are its result files', its links resolve.

- ``mkdocs build --strict`` passes: every warning is an error, a link to a missing page or
  anchor and a page left out of the nav included (mkdocs.yml's ``validation``), and the API
  reference is generated from the docstrings (mkdocstrings imports every module it documents).
- Every rendered block of README.md and docs/ (``<!-- table: NAME -->``, ``<!-- example: FILE
  -->``) equals what ``benchmarks/render_docs.py`` makes from its source now: a result file
  measured again, or an example edited, without rendering and committing fails here.
- The README stays a short introduction (at most 250 lines), names no development history, and
  its relative links point at files that exist; LICENSE and CITATION.cff say what pyproject says.
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").rglob("*.md"))


def _render_docs():
    spec = importlib.util.spec_from_file_location(
        "render_docs", ROOT / "benchmarks" / "render_docs.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_mkdocs_build_strict(tmp_path):
    pytest.importorskip("mkdocs", reason="the docs extra is not installed: pip install '.[docs]'")
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
        env={"NO_MKDOCS_2_WARNING": "1", **__import__("os").environ},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    reference = (tmp_path / "site" / "reference" / "index.html").read_text(encoding="utf-8")
    for name in (
        "ppfc_mj.api.simulate",
        "ppfc_mj.control.base.Controller",
        "ppfc_mj.runspec.build",
    ):
        assert f'id="{name}"' in reference, name


def test_every_rendered_block_equals_its_source():
    render = _render_docs()
    stale = []
    for doc in render.documents():
        text = doc.read_text(encoding="utf-8")
        _, changed = render.render_file(text, str(doc.relative_to(ROOT)))
        stale += changed
    assert not stale, (
        "rendered blocks differ from their sources; run `python benchmarks/render_docs.py` "
        f"and commit: {stale}"
    )


def test_every_table_is_shown_somewhere_and_every_block_is_known():
    render = _render_docs()
    shown = set()
    for doc in render.documents():
        for m in render.BLOCK.finditer(doc.read_text(encoding="utf-8")):
            if m["kind"] == "table":
                assert m["name"] in render.TABLES, (doc.name, m["name"])
                shown.add(m["name"])
            else:
                assert (ROOT / m["name"]).is_file(), (doc.name, m["name"])
    assert shown == set(render.TABLES), sorted(set(render.TABLES) - shown)


def test_a_stale_table_is_caught(tmp_path):
    render = _render_docs()
    text = "<!-- table: exit_codes -->\n| exit | meaning |\n|---|---|\n<!-- /table -->\n"
    new, changed = render.render_file(text, "x.md")
    assert changed == ["x.md: table exit_codes"] and "internal error" in new
    assert render.render_file(new, "x.md")[1] == []


def test_the_readme_is_short_and_names_no_development_history():
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 250, len(lines)
    history = re.compile(r"\bissue \d|\bissue's\b|\bthis session\b|\bother sessions\b", re.I)
    for path in [README, *DOCS]:
        for k, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            assert not history.search(line), f"{path.relative_to(ROOT)}:{k}: {line}"


def test_the_readmes_links_resolve():
    text = README.read_text(encoding="utf-8")
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
        if "://" in target:
            continue
        assert (ROOT / target).exists(), target


def test_licence_and_citation_agree_with_the_package():
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert 'license = { text = "MIT" }' in pyproject
    assert (ROOT / "LICENSE").read_text(encoding="utf-8").startswith("MIT License")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert cff["cff-version"] == "1.2.0" and cff["license"] == "MIT"
    assert all(cff[k] for k in ("message", "title", "authors", "version"))
    version = re.search(r'VERSION = "([^"]+)"', (ROOT / "ppfc_mj" / "provenance.py").read_text())
    assert cff["version"] == version[1]
    paper = cff["preferred-citation"]
    assert paper["title"] in README.read_text(encoding="utf-8") and paper["authors"]
    assert (ROOT / "CHANGELOG.md").is_file()
