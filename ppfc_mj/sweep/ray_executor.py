"""The Ray executor: ``ray.init(address=...)`` (a running cluster), or a local Ray when no address
is given (and none is running in this process already).

Ray is imported here only (``pip install 'ppfc-mj[ray]'``). The plan goes to the object store
once; the items go out in chunks of several samples (runs of 0.1 s are short for a Ray task), all
submitted at once and collected with ``ray.wait`` in batches. Each Ray worker process warms a
controller's kernel once, before its first run of it. Ray retries no task (``max_retries=0``): a
chunk whose worker died is charged one attempt per item and its items go out again one per
task; a single item whose worker dies on its second attempt becomes an ``error`` row, as on the
local pool. Every node needs ppfc-mj installed (the same version) and its numba cache warm or
writable.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from ppfc_mj.sweep.executors import OnRows, SweepExecutorError, died_twice
from ppfc_mj.sweep.runner import failed_row, run_chunk
from ppfc_mj.sweep.spec import Item, Plan

__all__ = ["run_ray", "start_ray", "import_ray", "chunk_size", "loopback_only"]


def import_ray():
    """``ray``, or a one-line error saying how to install it."""
    try:
        import ray
    except ImportError:
        raise SweepExecutorError(
            "--executor ray needs Ray: pip install 'ppfc-mj[ray]' (or pip install 'ray>=2.40')"
        ) from None
    return ray


def chunk_size(n_items: int, cpus: int) -> int:
    """Items per Ray task: about four tasks per CPU, 1 to 16 items each."""
    return max(1, min(16, math.ceil(n_items / (4 * max(1, cpus)))))


def _chunk(plan: Plan, items: Sequence[Item]) -> list[dict[str, Any]]:
    """What a Ray task runs: the items' rows (a worker process warms each kernel once)."""
    return run_chunk(plan, items)


def start_ray(workers: int | None = None, address: str | None = None) -> bool:
    """``ray.init`` where Ray is not running yet: a local Ray of ``workers`` CPUs, unless
    ``address`` (or ``RAY_ADDRESS``) names a cluster; True when it started one here."""
    ray = import_ray()
    if ray.is_initialized():
        return False
    local = address is None and not os.environ.get("RAY_ADDRESS")
    ray.init(address=address, num_cpus=workers if local else None,
             include_dashboard=False, log_to_driver=False)  # fmt: skip
    return True


def run_ray(plan: Plan, items: Sequence[Item], controllers: Sequence[str], on_rows: OnRows,
            workers: int | None = None, address: str | None = None) -> None:  # fmt: skip
    """Every item on Ray; ``workers`` caps the CPUs of a local Ray started here."""
    ray = import_ray()
    started = start_ray(workers, address)
    try:
        _run(ray, plan, items, controllers, on_rows)
    finally:
        if started:
            ray.shutdown()


def _run(ray, plan: Plan, items: Sequence[Item], controllers: Sequence[str],
         on_rows: OnRows) -> None:  # fmt: skip
    task = ray.remote(_chunk).options(max_retries=0, num_cpus=1)
    plan_ref = ray.put(plan)
    cpus = int(ray.cluster_resources().get("CPU", 1))
    size = chunk_size(len(items), cpus)
    refs: dict[Any, list[Item]] = {}

    def submit(chunk: list[Item]) -> None:
        refs[task.remote(plan_ref, chunk)] = chunk

    for start in range(0, len(items), size):
        submit(list(items[start : start + size]))
    try:
        while refs:
            ready, _ = ray.wait(list(refs), num_returns=len(refs), timeout=0.2)
            for ref in ready:
                chunk = refs.pop(ref)
                try:
                    on_rows(ray.get(ref))
                except ray.exceptions.RayTaskError as exc:  # a bug inside the task
                    message = f"internal error: {str(exc).splitlines()[0]}"
                    on_rows([failed_row(item, "error", message) for item in chunk])
                except ray.exceptions.RayError:  # the worker died (killed, out of memory)
                    for item in chunk:
                        if len(chunk) == 1 and item.attempt >= 2:
                            on_rows([died_twice(item)])
                        else:
                            submit([replace(item, attempt=item.attempt + 1)])
    except KeyboardInterrupt:
        for ref in refs:
            ray.cancel(ref, force=True)
        raise


def loopback_only() -> bool:
    """No network interface but ``lo`` in this process's network namespace: where a local Ray
    on these machines keeps all its traffic on 127.0.0.1 (docs/sweeps.md)."""
    import socket

    return [name for _, name in socket.if_nameindex()] == ["lo"]
