"""The Ray executor: ``ray.init(address=...)`` (a running cluster), or a local Ray when no address
is given (or the one this process already runs, joined by its address).

The Ray driver runs in a child process of its own (spawned, in a process group of its own),
which sends the rows back over a pipe; this process writes them. Ray terminates a driver whose
local raylet dies (it loses its object store), so a killed raylet ends only the child: this
process then hands every run the child had not returned over as lost (``node_died``), cleans
up the child's process group and ends the sweep with its table.

Ray is imported here only (``pip install 'ppfc-mj[ray]'``). The plan goes to the object store
once; the items go out in chunks of several samples (runs of 0.1 s are short for a Ray task), all
submitted at once and collected with ``ray.wait`` in batches. Each Ray worker process warms a
controller's kernel once, before its first run of it. Ray retries no task (``max_retries=0``): a
chunk whose worker or node died is charged one attempt per item and its items go out again one
per task; a single item lost on its :data:`~ppfc_mj.sweep.runner.ATTEMPTS`-th attempt becomes a
lost record (never a row), as on the local pool. When the cluster has no live node left (the
local Ray's raylet killed, a head node gone), or Ray itself fails, every item not yet flown is
handed over as lost (``node_died`` / ``executor_failed``) and the sweep ends with the rows it
has; ``--resume`` (on any executor) flies the rest. Every node needs ppfc-mj installed (the same
version) and its numba cache warm or writable.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import sys
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from ppfc_mj.sweep.executors import OnRows, SweepExecutorError, died_every_time
from ppfc_mj.sweep.runner import ATTEMPTS, failed_row, lost_row, run_chunk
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
    try:
        ray.init(address=address, num_cpus=workers if local else None,
                 include_dashboard=False, log_to_driver=False)  # fmt: skip
    except Exception as exc:  # Ray could not start or join: nothing was flown
        raise SweepExecutorError(f"--executor ray: Ray did not start: {_first_line(exc)}") \
            from None  # fmt: skip
    return True


def run_ray(plan: Plan, items: Sequence[Item], controllers: Sequence[str], on_rows: OnRows,
            workers: int | None = None, address: str | None = None) -> None:  # fmt: skip
    """Every item on Ray, driven from a child process; ``workers`` caps the CPUs of a local Ray
    started there.

    Raises:
        SweepExecutorError: Ray missing, or it failed (after the rows it returned were handed
            over and the rest as lost).
    """
    import_ray()
    ray = sys.modules["ray"]
    if address is None and ray.is_initialized():  # this process's Ray: the child joins it
        address = ray.get_runtime_context().gcs_address
    ctx = multiprocessing.get_context("spawn")
    receive, send = ctx.Pipe(duplex=False)
    child = ctx.Process(target=_driver, args=(plan, list(items), workers, address, send),
                        name="ppfc-mj-ray-driver")  # fmt: skip
    child.start()
    send.close()
    pending = {item.key: item for item in items}
    failure, done = "", False
    try:
        while not done:
            try:
                if not receive.poll(1.0):
                    if child.is_alive():
                        continue
                    if not receive.poll(0):  # it ended without saying so: it was killed
                        break
                kind, payload = receive.recv()
            except (EOFError, OSError):  # the driver ended without saying so: it was killed
                break
            if kind == "rows":
                for r in payload:
                    pending.pop((r["sample"], r["controller"]), None)
                on_rows(payload)
            elif kind == "error":
                failure = payload
            else:
                done = True
    except KeyboardInterrupt:
        child.terminate()  # the driver cancels its tasks and shuts its Ray down
        raise
    finally:
        child.join(60)
        _reap(child)
    if pending and not failure:
        why = (f"the Ray driver process ended (exit {child.exitcode}) before these runs came "
               "back: its Ray node was lost (a killed raylet?)")  # fmt: skip
        on_rows([lost_row(item, "node_died", why) for item in pending.values()])
    if failure:
        if pending:
            on_rows([lost_row(item, "executor_failed", failure) for item in pending.values()])
        raise SweepExecutorError(failure)


def _reap(child: multiprocessing.process.BaseProcess) -> None:
    """End what is left of the driver's process group (a local Ray whose driver was killed)."""
    if child.is_alive():
        child.kill()
        child.join(10)
    if child.exitcode == 0:  # it shut its Ray down itself
        return
    try:
        os.killpg(child.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError, TypeError):
        pass


def _driver(plan: Plan, items: list[Item], workers: int | None, address: str | None,
            send) -> None:  # fmt: skip
    """The child process: start or join Ray, fly ``items``, send ``("rows", rows)`` as they come,
    then ``("done", None)`` (``("error", text)`` first when Ray failed)."""
    os.setpgrp()  # its Ray's processes in its group: the parent can end them all
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's

    def on_term(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_term)
    try:
        _drive(plan, items, workers, address, lambda rows: send.send(("rows", rows)))
    except SweepExecutorError as exc:
        send.send(("error", str(exc)))
    except KeyboardInterrupt:
        return
    send.send(("done", None))


def _drive(plan: Plan, items: Sequence[Item], workers: int | None, address: str | None,
           on_rows: OnRows) -> None:  # fmt: skip
    ray = import_ray()
    started = start_ray(workers, address)
    try:
        _run(ray, plan, items, on_rows)
    finally:
        if started:
            try:
                ray.shutdown()
            except Exception:  # noqa: S110 - a cluster already gone has nothing left to shut
                pass


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}"


def _alive(ray) -> bool:
    """Whether the cluster still has a live node (False also when Ray cannot say)."""
    try:
        return any(n.get("Alive") for n in ray.nodes())
    except Exception:
        return False


def _run(ray, plan: Plan, items: Sequence[Item], on_rows: OnRows) -> None:
    task = ray.remote(_chunk).options(max_retries=0, num_cpus=1)
    plan_ref = ray.put(plan)
    cpus = int(ray.cluster_resources().get("CPU", 1))
    size = chunk_size(len(items), cpus)
    refs: dict[Any, list[Item]] = {}

    def submit(chunk: list[Item]) -> None:
        refs[task.remote(plan_ref, chunk)] = chunk

    def give_up(status: str, why: str) -> None:  # every item not flown yet: lost, not rows
        lost = [lost_row(item, status, why) for chunk in refs.values() for item in chunk]
        refs.clear()
        if lost:
            on_rows(lost)

    for start in range(0, len(items), size):
        submit(list(items[start : start + size]))
    try:
        while refs:
            try:
                ready, _ = ray.wait(list(refs), num_returns=len(refs), timeout=0.2)
            except ray.exceptions.RayError as exc:  # Ray itself failed (its node, its GCS)
                give_up("executor_failed", f"Ray failed during the sweep: {_first_line(exc)}")
                break
            died = False
            for ref in ready:
                chunk = refs.pop(ref)
                try:
                    on_rows(ray.get(ref))
                except ray.exceptions.RayTaskError as exc:  # a bug inside the task
                    message = f"internal error: {str(exc).splitlines()[0]}"
                    on_rows([failed_row(item, "error", message) for item in chunk])
                except ray.exceptions.RayError:  # the worker or its node died
                    died = True
                    for item in chunk:
                        if len(chunk) == 1 and item.attempt >= ATTEMPTS:
                            on_rows([died_every_time(item, "Ray worker")])
                        else:
                            submit([replace(item, attempt=item.attempt + 1)])
            if died and not _alive(ray):  # the results that came in are kept, the rest lost
                give_up("node_died", "the Ray cluster has no live node left (its raylet or "
                        "head node died)")  # fmt: skip
    except KeyboardInterrupt:
        for ref in refs:
            ray.cancel(ref, force=True)
        raise


def loopback_only() -> bool:
    """No network interface but ``lo`` in this process's network namespace: where a local Ray
    on these machines keeps all its traffic on 127.0.0.1 (docs/sweeps.md)."""
    import socket

    return [name for _, name in socket.if_nameindex()] == ["lo"]
