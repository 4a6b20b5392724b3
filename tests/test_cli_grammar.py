"""One grammar for every command, read from the real parser of ``ppfc-mj``.

Every registered command is checked, so a command added to ``ppfc_mj/cli.py`` is held to the
grammar without a change here; a command may leave out a part only where it is listed below with
the reason (a command that writes nothing has no ``-o``; one that flies nothing no ``--seed``).
The rules (``ppfc_mj.arguments``, docs/cli.md): ``-o/--out`` on every command that writes,
``--force`` beside it, ``--seed``, ``--duration`` and ``--set`` on every command that flies or
estimates a flight, ``--quiet`` on every command, help text on every argument, one exit-code
table in ``ppfc-mj --help``. Then the behaviour behind the options: an existing output is
refused without ``--force`` (exit 2, the file untouched), old spellings still parse, and every
command that flies applies ``--set`` (an unknown key is answered with its name, exit 2).
"""

from __future__ import annotations

import argparse
import contextlib
import io
from pathlib import Path

import pytest

from ppfc_mj.arguments import EXIT_BAD_INPUT, EXIT_CODES
from ppfc_mj.cli import _parser, main

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.yaml"

WRITES_NOTHING = {"validate": "checks files and prints; writes nothing"}
FLIES_NOTHING = {
    "snapshot": "reads a recording; flies nothing",
    "export-model": "composes the model; flies nothing (it takes --set: it reads a scenario)",
}


def _commands() -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


COMMANDS = _commands()


def _options(p: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    return {s: a for a in p._actions for s in a.option_strings}


def test_the_commands_are_the_expected_ones_at_least():
    shipped = {"run", "validate", "export-model", "snapshot", "compare", "claims", "sweep",
               "bench"}  # fmt: skip
    assert shipped <= set(COMMANDS), sorted(shipped - set(COMMANDS))
    assert set(WRITES_NOTHING) | set(FLIES_NOTHING) <= set(COMMANDS)


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_a_command_that_writes_has_out_and_force(name):
    if name in WRITES_NOTHING:
        assert "--out" not in _options(COMMANDS[name]), f"{name} writes nothing, yet has --out"
        return
    opts = _options(COMMANDS[name])
    assert "-o" in opts and "--out" in opts, f"{name}: no -o/--out"
    assert opts["-o"] is opts["--out"] and opts["--out"].dest == "out", name
    assert "--force" in opts and opts["--force"].nargs == 0, f"{name}: no --force"


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_a_command_that_flies_has_seed_duration_and_set(name):
    opts = _options(COMMANDS[name])
    if name in FLIES_NOTHING:
        assert "--seed" not in opts, f"{name} flies nothing, yet has --seed"
        return
    for flag, dest in (("--seed", "seed"), ("--duration", "duration"), ("--set", "overrides")):
        assert flag in opts and opts[flag].dest == dest, f"{name}: no {flag}"
    assert isinstance(opts["--set"], argparse._AppendAction), f"{name}: --set is not repeatable"
    assert opts["--set"].default == [] and opts["--set"].metavar == "KEY=VALUE"


def test_export_model_reads_a_scenario_so_it_takes_set():
    assert _options(COMMANDS["export-model"])["--set"].dest == "overrides"


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_command_has_quiet_and_help_on_every_argument(name):
    p = COMMANDS[name]
    assert "--quiet" in _options(p), f"{name}: no --quiet"
    assert p.description, f"{name}: no description"
    for a in p._actions:
        if isinstance(a, argparse._HelpAction):
            continue
        label = "/".join(a.option_strings) or a.dest
        assert a.help and a.help != argparse.SUPPRESS, f"{name} {label}: no help text"


def test_one_exit_code_table_in_the_top_level_help():
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as done:
        main(["--help"])
    assert done.value.code == 0
    text = out.getvalue()
    assert "exit codes (every command):" in text
    for code, meaning in EXIT_CODES:
        assert f"{code:>3}  {meaning}" in text, code
    assert [c for c, _ in EXIT_CODES] == [0, 1, 2, 3, 4, 5, 130]


def _err(argv: list[str], capsys) -> tuple[int, str]:
    code = main(argv)
    return code, capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["export-model", str(PAPER), "-o", "{f}"],
        ["export-model", str(PAPER), "--output", "{f}"],  # the deprecated spelling
        ["snapshot", "{d}", "-o", "{f}"],
        ["bench", "--drones", "4", "--quick", "-o", "{f}"],
        ["bench", "--drones", "4", "--quick", "--json", "{f}"],  # the deprecated spelling
    ],
    ids=["export-model", "export-model --output", "snapshot", "bench", "bench --json"],
)
def test_an_existing_output_file_is_refused_without_force(argv, tmp_path, capsys):
    f = tmp_path / "earlier.out"
    f.write_bytes(b"an earlier result\n")
    before = f.stat().st_mtime_ns
    argv = [a.format(f=f, d=tmp_path) for a in argv]
    code, err = _err(argv, capsys)
    assert code == EXIT_BAD_INPUT
    assert err.count("\n") == 1 and "already exists" in err and "--force" in err, err
    assert f.read_bytes() == b"an earlier result\n" and f.stat().st_mtime_ns == before


def test_export_model_writes_with_out_and_set(tmp_path, capsys):
    f = tmp_path / "model.xml"
    code = main(["export-model", str(PAPER), "-o", str(f), "--set", "formation=null",
                 "--quiet"])  # fmt: skip
    assert code == 0 and f.read_text().startswith("<mujoco")
    assert capsys.readouterr().out == ""  # --quiet
    assert main(["export-model", str(PAPER), "-o", str(f), "--force"]) == 0


@pytest.mark.parametrize(
    "argv",
    [
        ["run", str(PAPER), "-o", "{d}/run"],
        ["validate", str(PAPER)],
        ["compare", str(PAPER), "--controllers", "ppfc", "-o", "{d}/cmp"],
        ["sweep", str(ROOT / "sweeps" / "paper_robustness.yaml"), "-o", "{d}/sw"],
        ["claims", "-o", "{d}/claims"],
        ["bench", "--drones", "4", "--quick"],
        ["export-model", str(PAPER), "-o", "{d}/m.xml"],
    ],
    ids=lambda a: a[0],
)
def test_every_command_that_reads_a_scenario_applies_set(argv, tmp_path, capsys):
    """An unknown key is refused naming it: the override reached the scenario, before any
    flight (each case ends within a second)."""
    argv = [a.format(d=tmp_path) for a in argv] + ["--set", "funnel.rhoo=3"]
    code, err = _err(argv, capsys)
    assert code == EXIT_BAD_INPUT, err
    assert "funnel.rhoo" in err and "Traceback" not in err, err


def test_validate_applies_seed_and_duration(capsys):
    assert main(["validate", str(PAPER), "--duration", "2", "--seed", "3"]) == 0
    assert "valid (4 drones, 2 s)" in capsys.readouterr().out
    assert main(["validate", str(PAPER), "--quiet"]) == 0
    assert capsys.readouterr().out == ""
