"""The grammar every ``ppfc-mj`` command follows: its shared arguments and its exit codes.

Every command that writes takes ``-o/--out``; every command that could overwrite a file takes
``--force`` (and refuses otherwise, exit 2); every command that flies, or estimates a flight,
takes ``--seed``, ``--duration`` and ``--set KEY=VALUE`` (repeatable); every command takes
``--quiet``. The helpers below add them with one wording, so that ``ppfc-mj COMMAND --help``
reads the same everywhere; ``tests/test_cli_grammar.py`` checks every registered command
against this grammar, a new one included. :data:`EXIT_CODES` is the one exit-code table
(``ppfc-mj --help`` prints it, ``docs/cli.md`` renders it).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

__all__ = [
    "EXIT_CODES",
    "EXIT_OK",
    "EXIT_UNSAFE",
    "EXIT_BAD_INPUT",
    "EXIT_DIVERGED",
    "EXIT_INTERNAL",
    "EXIT_INCOMPLETE",
    "EXIT_INTERRUPTED",
    "exit_code_epilog",
    "add_out",
    "add_force",
    "add_flight",
    "add_set",
    "add_quiet",
    "refuse_existing",
]

EXIT_OK, EXIT_UNSAFE, EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_INTERNAL = 0, 1, 2, 3, 4
EXIT_INCOMPLETE, EXIT_INTERRUPTED = 5, 130

EXIT_CODES: tuple[tuple[int, str], ...] = (
    (EXIT_OK, "done: the run completed and is safe; a measurement, a check or a file written"),
    (EXIT_UNSAFE, "a safety criterion failed (distance, contact, funnel breach); "
                  "bench --check: a speed target missed"),
    (EXIT_BAD_INPUT, "bad input: a file, key or argument (one line names it), an output that "
                     "exists without --force or that another ppfc-mj process is writing, a run "
                     "too big for the memory or the free disk; a full disk during a run"),
    (EXIT_DIVERGED, "the simulation diverged (partial results written, reason stated)"),
    (EXIT_INTERNAL, "internal error, a bug: one line on stderr, the traceback in a file"),
    (EXIT_INCOMPLETE, "incomplete: runs the infrastructure could not fly (a lost worker or "
                      "node) are not results; the last line says how to --resume them"),
    (EXIT_INTERRUPTED, "interrupted (Ctrl-C): partial results written"),
)  # fmt: skip
"""``(code, meaning)`` for every exit status of every command."""


def exit_code_epilog() -> str:
    """The exit-code table as plain lines, for an ``--help`` epilog (``RawDescription``)."""
    return "exit codes (every command):\n" + "\n".join(
        f"  {code:>3}  {meaning}" for code, meaning in EXIT_CODES
    )


def add_out(
    p: argparse.ArgumentParser,
    what: str,
    *,
    default: Path | None = None,
    required: bool = False,
    aliases: Sequence[str] = (),
    metavar: str = "DIR",
) -> None:
    """``-o/--out`` (``dest="out"``): ``what`` says what is written there, and the default.
    ``aliases``: earlier spellings kept working (``--output``, ``--json``), named deprecated
    in the help."""
    old = f" ({', '.join(aliases)}: the deprecated spelling)" if aliases else ""
    p.add_argument("-o", "--out", *aliases, dest="out", type=Path, default=default,
                   required=required, metavar=metavar, help=what + old)  # fmt: skip


def add_force(p: argparse.ArgumentParser, what: str = "an earlier result in --out") -> None:
    """``--force``: overwrite ``what``; without it the command refuses (exit 2)."""
    p.add_argument("--force", action="store_true",
                   help=f"overwrite {what} (without it the command refuses, exit 2)")  # fmt: skip


def add_flight(
    p: argparse.ArgumentParser,
    where: str = "the scenario",
    *,
    note: str = "",
    seed_help: str | None = None,
    duration_help: str | None = None,
    set_help: str | None = None,
) -> None:
    """``--seed``, ``--duration`` and ``--set KEY=VALUE`` (``dest="overrides"``), applied to
    ``where`` (e.g. "every controller's run"); ``note`` is added to each help text, the
    ``*_help`` arguments replace one."""
    tail = f"; {note}" if note else ""
    p.add_argument("--seed", type=int, default=None, metavar="N",
                   help=(seed_help or f"override the seed of {where}") + tail)  # fmt: skip
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help=(duration_help or f"override the simulated duration of {where} (s)")
                   + tail)  # fmt: skip
    action = add_set(p, where, set_help)
    action.help += tail


def add_set(
    p: argparse.ArgumentParser, where: str = "the scenario", text: str | None = None
) -> argparse.Action:
    """``--set KEY=VALUE`` alone (``dest="overrides"``), for a command that reads a scenario
    without flying it (``export-model``); returns its action."""
    return p.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
        help=text or f"override a scenario key of {where}, e.g. --set funnel.rho0=3.0 "
        "(repeatable; the value is YAML; key paths: docs/scenarios.md)",
    )  # fmt: skip


def add_quiet(p: argparse.ArgumentParser, what: str = "progress and tables") -> None:
    """``--quiet``: print only errors, warnings and safety failures on stderr."""
    p.add_argument("--quiet", "-q", action="store_true",
                   help=f"no {what}; errors and failed criteria still go to stderr")  # fmt: skip


def refuse_existing(path: Path, force: bool, option: str = "-o") -> None:
    """Raise :class:`~ppfc_mj.errors.PpfcError` (exit 2) when ``path`` exists and ``force`` is
    not set, or when it is a directory where a file is meant."""
    from ppfc_mj.errors import PpfcError

    if path.is_dir():
        raise PpfcError(f"{path}: is a directory, not a file name")
    if path.exists() and not force:
        raise PpfcError(f"{path}: already exists; choose another {option} or pass --force")
