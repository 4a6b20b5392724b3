"""``ppfc-mj sweep``: Monte-Carlo sweeps: how often is a formation safe, and where does it break?

A sweep file (docs/sweeps.md) names a base scenario, a number of samples, a seed, the keys to
vary and their distributions, and optionally several controllers that fly every sample (paired).
:mod:`.spec` reads and plans it (every check before any run), :mod:`.runner` turns one sample
into one row (build, fly, summarize: the seam a faster engine plugs into), :mod:`.executors`
and :mod:`.ray_executor` fly the rows (this process, a local process pool, Ray),
:mod:`.store` writes them as they finish (Parquet shards, merged into ``runs.parquet``;
``--resume``), :mod:`.aggregate` computes what they say (Wilson intervals, quantiles, the paired
difference, the worst sample as a runnable scenario), :mod:`.plots` draws them and :mod:`.run`
ties it together; :mod:`.command` is ``ppfc-mj sweep``.

From Python::

    from ppfc_mj.sweep import run_sweep
    outcome = run_sweep("sweeps/paper_robustness.yaml", "runs/robustness", workers=2)
    print(outcome.aggregates["controllers"]["ppfc"]["safe_fraction"])
"""

from typing import Any

from ppfc_mj.sweep.command import COMMAND, DESCRIPTION, EPILOG, HELP, add_arguments, run_from_args

_LAZY = {"run_sweep": "run", "SweepOutcome": "run", "SweepInterrupted": "run",
         "read_sweep": "spec", "Sweep": "spec", "Item": "spec", "Plan": "spec"}  # fmt: skip

__all__ = [
    "run_sweep",
    "read_sweep",
    "Sweep",
    "SweepOutcome",
    "SweepInterrupted",
    "Item",
    "Plan",
    "COMMAND",
    "HELP",
    "DESCRIPTION",
    "EPILOG",
    "add_arguments",
    "run_from_args",
]


def __getattr__(name: str) -> Any:
    """The API loads numpy, pydantic and the scenario schema on first use, not with the CLI's
    parser (which needs only the command's strings)."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"ppfc_mj.sweep.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'ppfc_mj.sweep' has no attribute {name!r}")
