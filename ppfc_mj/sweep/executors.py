"""Where a sweep's runs fly: in this process (``serial``), in a local process pool (``local``,
the default, all cores) or on Ray (``ray``, :mod:`ppfc_mj.sweep.ray_executor`).

Every executor calls :func:`ppfc_mj.sweep.runner.run_chunk` in its workers and hands each
finished row to ``on_rows`` in this process (which writes it at once), so the rows depend on
neither the executor nor the number of workers.

The local pool is a standard :class:`concurrent.futures.ProcessPoolExecutor`, one item per task
(runs last 0.1 s and more; a task costs well under a millisecond). Each worker ignores SIGINT
(Ctrl-C is the parent's to handle), warms a controller's kernel before its first run of it
(:func:`ppfc_mj.sweep.runner.run_item`) and notes the item it is flying in a file of its own
(``<tmp>/<pid>``). A worker that dies (SIGKILL, out of memory) breaks the pool: the others are
terminated by the pool (they remove their note on SIGTERM), so the notes left name the item the
dead worker was flying. That item is charged an attempt and the unfinished items go to a fresh
pool (see below for an item whose worker keeps dying). Ctrl-C cancels
the runs not started, waits for those in flight (their rows are kept; a second Ctrl-C abandons
them) and raises KeyboardInterrupt.

An item whose worker dies on each of its :data:`~ppfc_mj.sweep.runner.ATTEMPTS` attempts is
handed over as a lost record (:func:`died_every_time`), never a row; a pool that keeps breaking
outside any run raises :class:`SweepExecutorError` (the sweep then ends with what it has).
"""

from __future__ import annotations

import multiprocessing
import os
import shutil
import signal
import sys
import tempfile
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import replace
from pathlib import Path
from typing import Any

from ppfc_mj.errors import PpfcError
from ppfc_mj.sweep.runner import ATTEMPTS, lost_row, run_chunk, run_item
from ppfc_mj.sweep.spec import Item, Plan

__all__ = [
    "EXECUTORS",
    "run_serial",
    "run_local",
    "LocalPool",
    "died_every_time",
    "SweepExecutorError",
]

EXECUTORS = ("local", "ray", "serial", "threads")
OnRows = Callable[[list[dict[str, Any]]], None]
_MAX_BLIND_BREAKS = 3  # pool breaks that no note explains, before giving up
_STATE: dict[str, Any] = {}  # a pool worker's plan and note file


class SweepExecutorError(PpfcError):
    """An executor that cannot run the sweep (Ray missing, workers that keep dying)."""


def died_every_time(item: Item, where: str = "worker process") -> dict[str, Any]:
    """The lost record of an item whose worker died on every one of its attempts."""
    return lost_row(item, "worker_died", f"the {where} died during this run on each of its "
                    f"{item.attempt} attempts (killed, or out of memory?)")  # fmt: skip


def run_serial(plan: Plan, items: Sequence[Item], controllers: Sequence[str],
               on_rows: OnRows) -> None:  # fmt: skip
    """Every item in this process, in order (Ctrl-C stops it after the rows written so far)."""
    run_chunk(plan, items, on_row=lambda row: on_rows([row]))


_PRELOAD = ["ppfc_mj.sweep.runner", "ppfc_mj.api", "ppfc_mj.sim.loop", "ppfc_mj.sim.compiled"]
"""What the fork server imports once (MuJoCo, numba: seconds), so that each worker it forks,
also after a worker died, starts in a fraction of a second."""


def _context() -> multiprocessing.context.BaseContext:
    """forkserver where there is one (no fork of a parent that may hold threads; the server
    preloads :data:`_PRELOAD`), else spawn."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(_PRELOAD)
    return ctx


def _init_worker(notes: str) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    note = Path(notes) / str(os.getpid())
    _STATE.update(note=note)

    def on_term(signum: int, frame: Any) -> None:  # the pool ends the others after a death
        note.unlink(missing_ok=True)
        os._exit(0)

    signal.signal(signal.SIGTERM, on_term)


def _pool_task(plan: Plan, item: Item) -> dict[str, Any]:
    note: Path = _STATE["note"]
    note.write_text(f"{item.sample}\t{item.controller}")
    row = run_item(plan, item)
    note.unlink(missing_ok=True)
    return row


def _left_notes(notes: Path) -> set[tuple[int, str]]:
    found = set()
    for f in notes.iterdir():
        sample, _, controller = f.read_text().partition("\t")
        if sample.isdigit() and controller:
            found.add((int(sample), controller))
        f.unlink()
    return found


class LocalPool:
    """A local process pool that outlives one :func:`run_local` call (``ppfc-mj tune`` flies
    many small batches: its workers keep their warmed kernels between them). A pool a worker's
    death broke, or one left by Ctrl-C, is replaced by a fresh one on the next use."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)
        self.notes = Path(tempfile.mkdtemp(prefix="ppfc-mj-sweep-"))
        self._pool: ProcessPoolExecutor | None = None

    def get(self, size: int) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max(1, min(self.workers, size)), mp_context=_context(),
                initializer=_init_worker, initargs=(str(self.notes),),
            )  # fmt: skip
        return self._pool

    def discard(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def close(self) -> None:
        self.discard()
        shutil.rmtree(self.notes, ignore_errors=True)

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def run_local(plan: Plan, items: Sequence[Item], controllers: Sequence[str], on_rows: OnRows,
              workers: int | None = None, pool: LocalPool | None = None) -> None:  # fmt: skip
    """Every item in a local process pool of ``workers`` processes (default: every core), or
    in ``pool`` (kept open for the next call; ``workers`` is then the pool's)."""
    own = pool is None
    lp = LocalPool(workers) if pool is None else pool
    pending = {item.key: item for item in items}
    notes = lp.notes
    blind = 0
    try:
        while pending:
            broken = _one_pool(plan, pending, controllers, on_rows, lp, own)
            if not broken:
                continue
            culprits = _left_notes(notes) & pending.keys()
            blind = 0 if culprits else blind + 1
            if blind > _MAX_BLIND_BREAKS:
                raise SweepExecutorError(
                    f"the pool's worker processes died {blind} times outside any run (at "
                    "start-up? a script that starts a sweep needs if __name__ == '__main__':); "
                    "try --executor serial to see why"
                )
            for key in sorted(culprits):
                item = pending[key]
                if item.attempt >= ATTEMPTS:
                    on_rows([died_every_time(item)])
                    del pending[key]
                else:
                    pending[key] = replace(item, attempt=item.attempt + 1)
    finally:
        if own:
            lp.close()


def _one_pool(plan: Plan, pending: dict[tuple[int, str], Item], controllers: Sequence[str],
              on_rows: OnRows, lp: LocalPool, own: bool) -> bool:  # fmt: skip
    """Submit every pending item to the pool; True when a worker death broke it (the broken
    pool is discarded). A pool of this call only (``own``) is shut down at the end."""
    broken = False
    pool = lp.get(len(pending) if own else lp.workers)
    keep = False
    try:
        futures = {pool.submit(_pool_task, plan, item): item.key for item in pending.values()}
        todo = set(futures)
        try:
            while todo:
                done, todo = wait(todo, return_when=FIRST_COMPLETED)
                broken |= _collect(done, futures, pending, on_rows)
        except KeyboardInterrupt:
            running = [f for f in todo if not f.cancel()]
            if running:
                print(
                    f"ppfc-mj sweep: interrupted; finishing the {len(running)} run(s) in "
                    "flight (Ctrl-C again to abandon them)",
                    file=sys.stderr,
                    flush=True,
                )
                try:
                    _collect(wait(running)[0], futures, pending, on_rows)
                except KeyboardInterrupt:
                    for child in multiprocessing.active_children():
                        child.terminate()
            raise
        keep = not broken and not own
    finally:
        if not keep:
            lp.discard()
    return broken


def _collect(done, futures, pending, on_rows: OnRows) -> bool:
    broken = False
    for f in done:
        if f.cancelled():
            continue
        try:
            row = f.result()
        except BrokenProcessPool:
            broken = True
            continue
        pending.pop(futures[f], None)
        on_rows([row])
    return broken
