"""The threaded executor (``--executor threads``): the runs the callback engine can fly are
stepped in this process, several worlds at a time in C threads
(:func:`ppfc_mj.sim.batch.run_batch`: each world's ``mj_step`` and closed-loop step run without
the GIL); the others (a controller without a compiled step, a scene the engine does not fly) go
to the local process pool (:func:`ppfc_mj.sweep.executors.run_local`).

Each row is the one :func:`ppfc_mj.sweep.runner.run_item` makes of the same item (the same
build, the same :func:`~ppfc_mj.sweep.runner.row_of`), so the rows equal the other executors'
but for the wall-time columns. Every item's spec is built first (a spec is small); a world's
model, data and log exist only while it flies, ``workers`` at a time, and each result is made
into its row and dropped as it lands, so memory stays bounded by the worlds in flight.

What it does not have: the per-run wall limit (``timeout``: a world in a C thread is not stopped
from Python) and the isolation of worker processes (a crash of MuJoCo ends the
sweep; its finished rows are kept, ``--resume`` continues).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

from ppfc_mj.errors import ScenarioError
from ppfc_mj.sweep.runner import build_spec, failed_row, row_of
from ppfc_mj.sweep.spec import Item, Plan

__all__ = ["run_threads"]


def run_threads(plan: Plan, items: Sequence[Item], controllers: Sequence[str],
                on_rows: Callable[[list[dict[str, Any]]], None],
                workers: int | None = None) -> None:  # fmt: skip
    """Every item: the callback engine's in ``workers`` threads (default: every core), the rest
    in a local pool of ``workers`` processes."""
    from ppfc_mj.sim.batch import batch_unsupported, run_batch
    from ppfc_mj.sweep.executors import run_local

    threads = max(1, workers or os.cpu_count() or 1)
    slow: list[Item] = []
    fast: list[tuple[Item, Any]] = []
    for item in items:  # a spec is small: the world's model, data and log are made as it flies
        try:
            spec = build_spec(plan, item)
        except ScenarioError as exc:
            on_rows([failed_row(item, "error", f"invalid sample: {exc}", 0.0)])
            continue
        if batch_unsupported(spec) is None:
            fast.append((item, spec))
        else:
            slow.append(item)

    def done(k: int, result: Any) -> None:
        on_rows([row_of(fast[k][0], result, result.wall_time_s)])

    if fast:  # one batch: no thread waits for the slowest world of a chunk
        run_batch([spec for _, spec in fast], threads=threads, on_done=done, keep=False)
    if slow:
        run_local(plan, slow, controllers, on_rows, workers)
