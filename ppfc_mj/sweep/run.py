"""A sweep from start to end: plan, skip what a resumed folder holds, fly the rest on an
executor, write the rows as they finish, merge, aggregate, write the outputs."""

from __future__ import annotations

import os
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ppfc_mj.sweep.executors import (
    EXECUTORS,
    LocalPool,
    SweepExecutorError,
    run_local,
    run_serial,
)
from ppfc_mj.sweep.runner import KILL_HOOK
from ppfc_mj.sweep.spec import Item, Plan, Sweep, read_sweep
from ppfc_mj.sweep.store import Store

__all__ = ["SweepOutcome", "SweepInterrupted", "run_sweep", "execute_items", "progress_printer",
           "SWEEP_JSON"]  # fmt: skip

SWEEP_JSON = "sweep.json"


@dataclass
class SweepOutcome:
    """What a sweep left: its folder, rows (as dicts), aggregates and the files written."""

    sweep: Sweep
    out: Path
    status: str  # completed | interrupted
    rows: list[dict[str, Any]]
    aggregates: dict[str, Any]
    files: list[Path] = field(default_factory=list)
    skipped: int = 0  # rows a resumed folder already held
    wall_s: float = 0.0


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep, after the partial outputs were written (``.outcome``)."""

    def __init__(self, outcome: SweepOutcome, note: str) -> None:
        super().__init__(note)
        self.outcome = outcome


def run_sweep(
    sweep: Sweep | str | Path,
    out: str | Path,
    *,
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    resume: bool = False,
    force: bool = False,
    plots: bool = True,
    on_progress: Callable[[int, int, Counter], None] | None = None,
) -> SweepOutcome:
    """Run a sweep into ``out``; Ctrl-C keeps the rows finished and writes a partial
    ``runs.parquet`` and ``sweep.json`` (status ``interrupted``), then raises
    :class:`SweepInterrupted` (a KeyboardInterrupt) holding them.

    Args:
        executor: ``local`` (process pool), ``ray``, ``serial`` (this process, one run after
            the other) or ``threads`` (this process, the callback engine's worlds in threads).
        workers: pool size, or the CPUs of a local Ray (default: every core).
        address: a Ray cluster's address (``ray`` only; default: a local Ray).
        on_progress: ``on_progress(done, total, verdict_counts)`` as rows come in.

    Raises:
        ScenarioError: a bad sweep file or base scenario (before any run).
        OutputError: ``out`` holds another sweep (without ``resume``/``force``).
        SweepExecutorError: an unknown executor, Ray missing, workers that keep dying.
    """
    if executor not in EXECUTORS:
        raise SweepExecutorError(
            f"--executor: unknown {executor!r} (one of {', '.join(EXECUTORS)})"
        )
    if address is not None and executor != "ray":
        raise SweepExecutorError("--address needs --executor ray")
    if executor == "ray":
        from ppfc_mj.sweep.ray_executor import import_ray

        import_ray()  # fail before anything is written
    if not isinstance(sweep, Sweep):
        sweep = read_sweep(sweep)
    out = Path(out)
    store = Store(out, sweep, resume=resume, force=force)
    done = store.finished() if resume else set()
    items = [i for i in sweep.items() if i.key not in done]
    total = sweep.config.samples * len(sweep.controllers)
    counts: Counter = Counter()
    finished = [len(done)]

    def on_rows(rows: list[dict[str, Any]]) -> None:
        store.add(rows)
        counts.update(r["verdict"] for r in rows)
        finished[0] += len(rows)
        if on_progress is not None:
            on_progress(finished[0], total, counts)

    t0 = time.perf_counter()
    status, note = "completed", ""
    try:
        if items:
            _execute(executor, sweep, items, on_rows, workers, address)
    except KeyboardInterrupt:
        status = "interrupted"
        note = (f"interrupted by the user after {finished[0]} of {total} rows; "
                "ppfc-mj sweep --resume continues it")  # fmt: skip
        outcome = _finish(sweep, store, status, note, len(done), time.perf_counter() - t0, plots)
        raise SweepInterrupted(outcome, note) from None
    return _finish(sweep, store, status, note, len(done), time.perf_counter() - t0, plots)


def _execute(executor, sweep: Sweep, items, on_rows, workers, address) -> None:
    plan = replace(sweep.plan, test_kill=os.environ.get(KILL_HOOK, ""))
    execute_items(executor, plan, items, sweep.controllers, on_rows, workers, address)


def execute_items(executor: str, plan: Plan, items: Sequence[Item], controllers: Sequence[str],
                  on_rows: Callable[[list[dict[str, Any]]], None], workers: int | None = None,
                  address: str | None = None, pool: LocalPool | None = None) -> None:  # fmt: skip
    """Fly ``items`` of ``plan`` on ``executor``, each finished row handed to ``on_rows`` (the
    one dispatch of every sweep, and of every trial of ``ppfc-mj tune``); ``pool``: a local
    pool kept open between calls (``local`` only)."""
    if executor == "serial":
        run_serial(plan, items, controllers, on_rows)
    elif executor == "local":
        run_local(plan, items, controllers, on_rows, workers, pool)
    elif executor == "threads":
        from ppfc_mj.sweep.thread_executor import run_threads

        run_threads(plan, items, controllers, on_rows, workers)
    else:
        from ppfc_mj.sweep.ray_executor import run_ray

        run_ray(plan, items, controllers, on_rows, workers, address)


def _finish(sweep: Sweep, store: Store, status: str, note: str, skipped: int, wall: float,
            plots: bool) -> SweepOutcome:  # fmt: skip
    from ppfc_mj.outputs import json_safe, write_json_atomic
    from ppfc_mj.provenance import VERSION, versions
    from ppfc_mj.sweep.aggregate import aggregate, write_worst

    table = store.merge(status, note)
    rows = table.to_pylist()
    agg = aggregate(sweep, rows)
    out = store.out
    files = [out / "runs.parquet", *write_worst(sweep, agg, out)]
    report = {
        "sweep": sweep.name, "sweep_file": str(sweep.file), "base": sweep.plan.base_file,
        "status": status, "note": note, "samples": sweep.config.samples,
        "seed": sweep.config.seed, "controllers": list(sweep.controllers),
        "paired": sweep.paired, "rows": len(rows),
        "expected_rows": sweep.config.samples * len(sweep.controllers),
        "resumed_rows": skipped, "wall_s": round(wall, 3), "notes": list(sweep.notes),
        "vary": {k: {d.kind: d.args} for k, d in sweep.config.vary.items()},
        "ppfc_mj_version": VERSION, "versions": versions(), **agg,
    }  # fmt: skip
    write_json_atomic(out / SWEEP_JSON, json_safe(report))
    files.append(out / SWEEP_JSON)
    if plots and rows:
        from ppfc_mj.sweep.plots import write_html, write_png

        files.append(write_png(sweep, rows, out / "sweep.png"))
        files.append(write_html(sweep, rows, report, out / "sweep.html"))
    return SweepOutcome(sweep, out, status, rows, agg, files, skipped, wall)


def progress_printer(stream=None) -> Callable[[int, int, Counter], None]:
    """A progress bar on a terminal (tqdm), else a line every 10 %: done/total, safe, unsafe."""
    stream = stream or sys.stderr
    bar: list[Any] = []
    step = [0]

    def show(done: int, total: int, counts: Counter) -> None:
        other = sum(v for k, v in counts.items() if k not in ("safe", "unsafe"))
        text = f"safe {counts['safe']}, unsafe {counts['unsafe']}, other {other}"
        if stream.isatty():
            if not bar:
                from tqdm import tqdm

                bar.append(tqdm(total=total, file=stream, unit="run",
                                desc="ppfc-mj sweep"))  # fmt: skip
            bar[0].update(done - bar[0].n)
            bar[0].set_postfix_str(text)
            if done >= total:
                bar[0].close()
        elif done * 10 // total > step[0] or done == total:
            step[0] = done * 10 // total
            print(f"ppfc-mj sweep: {done}/{total} runs ({text})", file=stream, flush=True)

    return show
