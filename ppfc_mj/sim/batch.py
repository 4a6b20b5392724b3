"""Many runs of one scene at once: the callback engine's worlds, stepped in threads.

:func:`run_batch` flies a batch of specs (one scene structure; parameters, initial states, seeds
and durations may differ) on :mod:`ppfc_mj.sim.callback`: each world keeps its own ``MjModel``
and ``MjData`` (so a rotor fault or a sampled mass stays in its world) and is stepped in chunks
by compiled code that calls ``mj_step`` without holding the GIL, so ``threads`` worlds advance
at once on as many cores; between chunks its thread samples the next block of inputs in Python.
Memory: ``threads`` worlds are alive at a time (each logs at the logging rate into its own
buffers), plus the results kept (``keep=False`` keeps none: ``on_done`` takes each). The results
equal :func:`ppfc_mj.sim.loop.run`'s on the compiled backend for the same specs (the same kernel
in the same order; ``tests/test_callback.py``). A spec the engine cannot fly
(:func:`batch_unsupported`) is run by :func:`ppfc_mj.sim.loop.run` in the calling thread.
"""

from __future__ import annotations

import os
import queue
import threading
import time
from collections.abc import Callable, Sequence

from ppfc_mj.control.base import controller_class, has_compiled_step
from ppfc_mj.runspec import RunSpec
from ppfc_mj.sim import callback
from ppfc_mj.sim.result import RunResult

__all__ = ["batch_unsupported", "run_batch"]


def batch_unsupported(spec: RunSpec) -> str | None:
    """None when the spec can run on the threaded callback engine, else the reason."""
    if not has_compiled_step(controller_class(spec.controller_kind)):
        return f"controller '{spec.controller_kind}' has no compiled step"
    return callback.unsupported(spec)


def run_batch(
    specs: Sequence[RunSpec],
    *,
    threads: int | None = None,
    on_done: Callable[[int, RunResult], None] | None = None,
    keep: bool = True,
) -> list[RunResult]:
    """Fly every spec; results in the order of ``specs`` (no summary: the caller calls
    :func:`ppfc_mj.analysis.metrics.summarize`), never recorded.

    Args:
        specs: the runs (built specs).
        threads: worlds stepped at once (default: the CPU count).
        on_done: ``on_done(k, result)`` as spec ``k`` finishes, in the calling thread.
        keep: False: the returned list holds ``None`` (``on_done`` took each result).

    Ctrl-C stops every world at its next chunk and raises ``KeyboardInterrupt`` once they have.
    """
    from ppfc_mj.sim.loop import run

    out: list[RunResult | None] = [None] * len(specs)

    def finish(k: int, result: RunResult) -> None:
        if on_done is not None:
            on_done(k, result)
        if keep:
            out[k] = result

    todo = []
    for k, spec in enumerate(specs):
        if batch_unsupported(spec) is None:
            todo.append(k)
        else:
            finish(k, run(spec))
    if not todo:
        return out  # type: ignore[return-value]
    threads = max(1, min(threads or os.cpu_count() or 1, len(todo)))
    work: queue.SimpleQueue[int] = queue.SimpleQueue()
    for k in todo:
        work.put(k)
    done: queue.SimpleQueue[tuple[int, RunResult | None, BaseException | None]] = (
        queue.SimpleQueue()
    )
    stop = threading.Event()
    alive: set[callback.World] = set()

    def worker() -> None:
        while not stop.is_set():
            try:
                k = work.get_nowait()
            except queue.Empty:
                return
            try:
                world = callback.World(specs[k])
                alive.add(world)
                if stop.is_set():
                    world.cancel.set()
                t0 = time.perf_counter()
                world.fly()
                alive.discard(world)
                result = None if world.overflowed else world.result(time.perf_counter() - t0)
                done.put((k, result, None))
            except BaseException as exc:  # reported in the calling thread
                done.put((k, None, exc))

    with callback.installed():
        pool = [threading.Thread(target=worker, daemon=True) for _ in range(threads)]
        for t in pool:
            t.start()
        try:
            for _ in todo:
                k, result, exc = done.get()
                if exc is not None:
                    raise exc
                finish(k, result if result is not None else run(specs[k]))  # overflow: the loop
        except BaseException:
            stop.set()
            for world in list(alive):
                world.cancel.set()
            for t in pool:
                t.join()
            raise
        for t in pool:
            t.join()
    return out  # type: ignore[return-value]
