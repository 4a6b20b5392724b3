"""``ppfc-mj tune``: every controller tuned with the same budget on a distribution of scenarios,
then checked on held-out samples of it.

A tune file (docs/tune.md) names the sweep that defines the tuning distribution, each
controller's search space (default: ``spaces.yaml`` here), the objective, the sampler and the
budget. :mod:`.spec` reads and plans it (every check before any run), :mod:`.study` flies the
trials as small sweeps on the sweep's executors and keeps the Optuna studies in a journal file,
:mod:`.run` ties the rounds, the pick and the held-out check together, :mod:`.report` writes
``tuned_<kind>.yaml``, ``tune.json``, ``tune.png`` and ``tune.html``; :mod:`.command` is
``ppfc-mj tune``.

From Python::

    from ppfc_mj.tune import read_tune, run_tune
    outcome = run_tune(read_tune("tunes/paper_robust.yaml", trials=8), "runs/tune", workers=2)
    print(outcome.controllers["pid"]["test"])
"""

from typing import Any

from ppfc_mj.tune.command import COMMAND, DESCRIPTION, EPILOG, HELP, add_arguments, run_from_args

_LAZY = {"run_tune": "run", "TuneOutcome": "run", "TuneInterrupted": "run",
         "read_tune": "spec", "Tune": "spec"}  # fmt: skip

__all__ = [
    "run_tune",
    "read_tune",
    "Tune",
    "TuneOutcome",
    "TuneInterrupted",
    "COMMAND",
    "HELP",
    "DESCRIPTION",
    "EPILOG",
    "add_arguments",
    "run_from_args",
]


def __getattr__(name: str) -> Any:
    """The API loads Optuna, numpy and the scenario schema on first use, not with the CLI's
    parser (which needs only the command's strings)."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"ppfc_mj.tune.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'ppfc_mj.tune' has no attribute {name!r}")
