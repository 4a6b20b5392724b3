"""A sweep from start to end: plan, skip what a resumed folder holds, fly the rest on an
executor, write the rows as they finish, merge, aggregate, write the outputs.

The output folder is held (:func:`ppfc_mj.outputs.lock_out_dir`) from the start to the end: a
second sweep, run or compare given the same folder is refused. Runs the infrastructure could not
fly (:data:`ppfc_mj.sweep.runner.LOST_STATUSES`), and every run not flown when the executor
itself failed, are *lost*: out of the rows and the aggregates, listed in ``sweep.json``
(``lost``), and the outcome's status is ``incomplete`` with a note saying how many and how to
resume. A write that fails (a full disk) ends the sweep with
:class:`~ppfc_mj.outputs.OutputError`: the shards written so far are complete and kept, and
``--resume`` continues once there is room.
"""

from __future__ import annotations

import os
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ppfc_mj.outputs import OutputError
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
    status: str  # completed | incomplete (runs lost) | interrupted
    rows: list[dict[str, Any]]
    aggregates: dict[str, Any]
    files: list[Path] = field(default_factory=list)
    skipped: int = 0  # rows a resumed folder already held
    wall_s: float = 0.0
    lost: list[dict[str, Any]] = field(default_factory=list)  # runs not flown (not rows)
    note: str = ""  # why it is incomplete or interrupted, and how to resume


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
    on_start: Callable[[], None] | None = None,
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
        on_start: called once every input is checked and the folder is ready, before the
            first run (``ppfc-mj sweep`` announces the sweep there: a bad input stays one line).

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
    from ppfc_mj.outputs import lock_out_dir

    Store.check(out, sweep, resume=resume, force=force)  # a refusal touches nothing
    with lock_out_dir(out):  # one writer in the folder, from the first file to the last
        return _sweep_in(sweep, out, executor, workers, address, resume, force, plots,
                         on_progress, on_start)  # fmt: skip


def _sweep_in(sweep: Sweep, out: Path, executor: str, workers: int | None, address: str | None,
              resume: bool, force: bool, plots: bool,
              on_progress: Callable[[int, int, Counter], None] | None,
              on_start: Callable[[], None] | None) -> SweepOutcome:  # fmt: skip
    from ppfc_mj.sweep.runner import is_lost, lost_row

    store = Store(out, sweep, resume=resume, force=force)
    if on_start is not None:
        on_start()
    done = store.finished() if resume else set()
    items = [i for i in sweep.items() if i.key not in done]
    total = sweep.config.samples * len(sweep.controllers)
    counts: Counter = Counter()
    finished = [len(done)]

    def on_rows(rows: list[dict[str, Any]]) -> None:
        store.add(rows)
        counts.update(r["verdict"] for r in rows)
        finished[0] += sum(not is_lost(r) for r in rows)
        if on_progress is not None:
            on_progress(finished[0], total, counts)

    t0 = time.perf_counter()
    status, note, failure = "completed", "", ""
    try:
        if items:
            _execute(executor, sweep, items, on_rows, workers, address)
    except KeyboardInterrupt:
        status = "interrupted"
        note = (f"interrupted by the user after {finished[0]} of {total} rows; "
                "ppfc-mj sweep --resume continues it")  # fmt: skip
        outcome = _finish(sweep, store, status, note, len(done), time.perf_counter() - t0, plots)
        raise SweepInterrupted(outcome, note) from None
    except SweepExecutorError as exc:  # the executor failed part-way: the rows so far count
        failure = str(exc)
        flown = store.finished()
        store.add([lost_row(i, "executor_failed", failure) for i in items
                   if i.key not in flown and i.key not in store.lost])  # fmt: skip
    except OutputError as exc:  # a full disk: no merge (it would not fit either); shards kept
        raise OutputError(
            f"{exc}; the {finished[0] - len(done)} rows written before are kept in "
            f"{out / 'shards'}: ppfc-mj sweep --resume continues once there is room"
        ) from None
    missing = total - len(store.finished())
    if missing:
        status = "incomplete"
        why = failure or "; ".join(sorted({r["message"] for r in store.lost.values()}))
        note = (f"{missing} of {total} runs could not be flown ({why}); they are not rows "
                "and not in the aggregates; ppfc-mj sweep --resume (any executor) flies "
                "them")  # fmt: skip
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
    from ppfc_mj.provenance import VERSION, machine, versions
    from ppfc_mj.sweep.aggregate import aggregate, write_worst

    table = store.merge(status, note)
    rows = table.to_pylist()
    lost = [{k: r.get(k) for k in ("sample", "controller", "seed", "status", "message",
                                   "attempts")} for r in store.lost.values()]  # fmt: skip
    agg = aggregate(sweep, rows)
    out = store.out
    files = [out / "runs.parquet", *write_worst(sweep, agg, out)]
    report = {
        "sweep": sweep.name, "sweep_file": str(sweep.file), "base": sweep.plan.base_file,
        "status": status, "note": note, "samples": sweep.config.samples,
        "seed": sweep.config.seed, "controllers": list(sweep.controllers),
        "paired": sweep.paired, "rows": len(rows), "lost_runs": len(lost), "lost": lost,
        "expected_rows": sweep.config.samples * len(sweep.controllers),
        "resumed_rows": skipped, "wall_s": round(wall, 3), "notes": list(sweep.notes),
        "vary": {k: {d.kind: d.args} for k, d in sweep.config.vary.items()},
        "ppfc_mj_version": VERSION, "versions": versions(), "machine": machine(), **agg,
    }  # fmt: skip
    write_json_atomic(out / SWEEP_JSON, json_safe(report))
    files.append(out / SWEEP_JSON)
    if plots and rows:
        from ppfc_mj.sweep.plots import write_html, write_png

        files.append(write_png(sweep, rows, out / "sweep.png"))
        files.append(write_html(sweep, rows, report, out / "sweep.html"))
    return SweepOutcome(sweep, out, status, rows, agg, files, skipped, wall, lost, note)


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
