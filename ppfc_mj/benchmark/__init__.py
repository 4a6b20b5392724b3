"""``ppfc-mj benchmark``: the formation-safety benchmark, a versioned suite of sweeps.

The suite (``benchmark/suite.yaml``, :mod:`.suite`) names about ten tasks, each a sweep of a
base scenario; :mod:`.run` flies every task for every controller (paired samples) and filter
mode on the sweep's executors (:mod:`ppfc_mj.sweep`), :mod:`.report` scores the rows and writes
``benchmark.json``, ``runs.parquet`` and the leaderboards, :mod:`.command` is the command.

From Python::

    from ppfc_mj.benchmark import Options, read_suite, run_benchmark
    suite = read_suite()  # the shipped suite
    runs = run_benchmark(suite, "runs/bench", Options(controllers=("ppfc", "pid"), quick=True))
"""

from typing import Any

from ppfc_mj.benchmark.command import (
    COMMAND,
    DESCRIPTION,
    EPILOG,
    HELP,
    add_arguments,
    run_from_args,
)

_LAZY = {"read_suite": "suite", "Suite": "suite", "run_benchmark": "run", "Options": "run",
         "TaskRun": "run", "write_outputs": "report"}  # fmt: skip

__all__ = [
    "read_suite",
    "Suite",
    "run_benchmark",
    "Options",
    "TaskRun",
    "write_outputs",
    "COMMAND",
    "HELP",
    "DESCRIPTION",
    "EPILOG",
    "add_arguments",
    "run_from_args",
]


def __getattr__(name: str) -> Any:
    """The API loads the sweep machinery on first use, not with the CLI's parser."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"ppfc_mj.benchmark.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'ppfc_mj.benchmark' has no attribute {name!r}")
