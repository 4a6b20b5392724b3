"""One run of a sweep, in four small steps: build its spec, fly it, summarize it, make its row.

:func:`run_chunk` is the one function every executor's worker calls (the local pool, Ray, the
serial executor): ``build_spec -> fly -> row_of``. A faster engine replaces :func:`fly` for the
specs it supports in that one place. Workers never record and never write files; the parent
writes the rows (:mod:`ppfc_mj.sweep.store`).

The verdict class of a row (:func:`verdict_class`), first match wins:

- ``error``: the sample was invalid (e.g. a normal draw below a key's bound) or the run failed
  with an internal error; ``message`` says which;
- ``timeout``: the run took longer than the sweep's ``timeout`` (wall clock, checked about every
  1 % of the run);
- ``diverged``: the simulation diverged;
- ``unsafe``: a contact (drone-drone or drone-obstacle), the minimum distance at or below the
  safety distance, or an obstacle clearance at or below its limit
  (:func:`ppfc_mj.analysis.verdict.separation_lost`);
- ``breach``: the distances kept, but a funnel breach (the prescribed performance was lost);
- ``safe``: completed, and none of the above.

A run the infrastructure could not fly (its worker process died, its Ray node was lost, the
executor failed around it) has no verdict: it is flown again, up to :data:`ATTEMPTS` times in
all, and one that still could not be flown is a *lost* record (:func:`lost_row`, verdict
``lost``), never a row: the store keeps it apart from the rows, out of every aggregate, listed
in ``sweep.json``, and ``--resume`` flies it (:func:`is_lost` also recognizes the
``worker_died`` rows that older versions wrote as results).

Test hook (documented in docs/sweeps.md): when the environment variable
``PPFC_MJ_SWEEP_TEST_KILL`` of the process that starts the sweep holds ``K`` or ``K@A``
(comma-separated, several), the worker process kills itself with SIGKILL when it starts sample
``K`` (only on attempt ``A``): how the tests show that a dead worker costs only its run. It
travels to the workers in the plan (:attr:`Plan.test_kill`), whatever the executor.
"""

from __future__ import annotations

import os
import signal
import socket
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from ppfc_mj.analysis.verdict import separation_lost
from ppfc_mj.errors import ScenarioError
from ppfc_mj.sweep.spec import Item, Plan, scenario_of

if TYPE_CHECKING:
    from ppfc_mj.runspec import RunSpec
    from ppfc_mj.sim.result import RunResult

__all__ = [
    "VERDICTS",
    "METRICS",
    "HEAD",
    "WALL_COLUMNS",
    "RunTimeout",
    "build_spec",
    "fly",
    "row_of",
    "failed_row",
    "lost_row",
    "is_lost",
    "ATTEMPTS",
    "LOST",
    "LOST_STATUSES",
    "run_item",
    "run_chunk",
    "warm_up",
    "verdict_class",
    "KILL_HOOK",
]

VERDICTS = ("safe", "unsafe", "breach", "diverged", "error", "timeout")
LOST = "lost"  # the verdict of a run the infrastructure could not fly: never a row
LOST_STATUSES = ("worker_died", "node_died", "executor_failed")
"""The statuses of a lost run: its worker process died, its Ray node was lost, the executor
failed (the run itself may be fine)."""
ATTEMPTS = 3
"""How many times a run whose worker or node is lost is flown before it is given up as lost."""
DECIDED = ("safe", "unsafe", "breach", "diverged")  # the rows a safe fraction counts
KILL_HOOK = "PPFC_MJ_SWEEP_TEST_KILL"
HEAD = (("status", "string"), ("verdict", "string"), ("message", "string"),
        ("attempts", "int"))  # fmt: skip
"""The columns after the sample, controller, seed and sampled values."""
METRICS: tuple[tuple[str, str], ...] = (
    ("safe", "bool"), ("min_distance_m", "float"), ("min_distance_pair_i", "int"),
    ("min_distance_pair_j", "int"), ("min_distance_time_s", "float"),
    ("safety_distance_m", "float"), ("collisions", "int"), ("funnel_breaches", "int"),
    ("max_funnel_ratio", "float"), ("mse_position_m2", "float"), ("mse_attitude_rad2", "float"),
    ("mse_position_steady_m2", "float"), ("mse_attitude_steady_rad2", "float"),
    ("mse_attitude_command_rad2", "float"), ("mse_attitude_command_steady_rad2", "float"),
    ("final_position_error_m", "float"), ("mean_thrust_n", "float"),
    ("rms_position_steady_m", "float"), ("rms_thrust_deviation_n", "float"),
    ("convergence_time_s", "float"), ("observer_error_position", "float"),
    ("observer_error_attitude", "float"), ("network_output_max_position_ms2", "float"),
    ("network_output_max_attitude_rads2", "float"), ("certificate_holds", "bool"),
    ("peak_position_error_transient_m", "float"), ("obstacle_contacts", "int"),
    ("filter_acted_fraction", "float"), ("filter_correction_max_ms2", "float"),
    ("filter_fallbacks", "int"),
    ("n_drones", "int"), ("duration_s", "float"), ("simulated_s", "float"), ("steps", "int"),
    ("backend", "string"), ("wall_time_s", "float"), ("run_wall_s", "float"),
    ("worker", "string"),
)  # fmt: skip
"""Every summary metric of :func:`ppfc_mj.analysis.metrics.summarize` that is one number (the
pair as two columns, the certificate's verdict), then where and how long it ran."""
WALL_COLUMNS = ("wall_time_s", "run_wall_s", "worker")
"""Columns that say how long and where a run took: the only ones that differ between two runs of
the same sweep (on another executor, or another day)."""


_WARM: set[tuple[str, str]] = set()  # (base scenario, controller kind) warmed in this process


def _kind(plan: Plan, controller: str) -> str:
    """The controller kind an item's controller name flies (a tune's ``KIND#trial`` labels
    share their kind's kernel, warmed once)."""
    return str(dict(plan.controller_sets.get(controller, ())).get("controller.kind", controller))


class RunTimeout(BaseException):
    """A run past the sweep's wall limit (a BaseException: the loop's ``except Exception`` that
    turns a bug into an ``error`` status must let it through)."""


def build_spec(plan: Plan, item: Item) -> RunSpec:
    """The item's built run (schema, cross-checks, certificate where required).

    Raises:
        ScenarioError: a sampled value the scenario rejects.
    """
    from ppfc_mj.api import build_checked

    return build_checked(scenario_of(plan, item))


def fly(spec: RunSpec, timeout_s: float) -> RunResult:
    """:func:`ppfc_mj.simulate`, never recording, stopped by :class:`RunTimeout` past
    ``timeout_s`` seconds of wall time."""
    from ppfc_mj.api import simulate

    deadline = time.perf_counter() + timeout_s

    def guard(done: int, total: int) -> None:
        if time.perf_counter() > deadline:
            raise RunTimeout(f"past the per-run wall limit of {timeout_s:g} s at step "
                             f"{done} of {total}")  # fmt: skip

    return simulate(spec, progress=False, on_block=guard)


def verdict_class(summary: dict[str, Any]) -> str:
    """The row's verdict class from its summary (see the module docstring)."""
    status = summary["status"]
    if status in ("error", "diverged"):
        return status
    if separation_lost(summary):
        return "unsafe"
    if summary["funnel_breaches"] or status == "stopped_on_breach":
        return "breach"
    return "safe" if status == "completed" and summary["safe"] else "error"


def _worker() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def row_of(item: Item, result: RunResult, run_wall_s: float) -> dict[str, Any]:
    """The item's row: its summary's metrics and verdict class (summarizes where not done)."""
    from ppfc_mj.analysis.metrics import summarize

    s = result.summary if result.summary is not None else summarize(result)
    pair = s["min_distance_pair"] or (None, None)
    network = s.get("network_output_max") or {}
    metrics = {name: s.get(name) for name, _ in METRICS}
    metrics.update(
        min_distance_pair_i=pair[0], min_distance_pair_j=pair[1],
        network_output_max_position_ms2=network.get("position_ms2"),
        network_output_max_attitude_rads2=network.get("attitude_rads2"),
        certificate_holds=(s.get("a_priori_certificate") or {}).get("holds"),
        backend=result.spec.scenario.controller.backend, run_wall_s=run_wall_s, worker=_worker(),
    )  # fmt: skip
    return {**_head(item), "status": s["status"], "verdict": verdict_class(s),
            "message": s["reason"] or "", "attempts": item.attempt, **metrics}  # fmt: skip


def failed_row(item: Item, verdict: str, message: str, run_wall_s: float | None = None,
               status: str | None = None) -> dict[str, Any]:  # fmt: skip
    """A row without a run's summary (``error`` or ``timeout``): every metric empty."""
    row = {**_head(item), "status": status or verdict, "verdict": verdict, "message": message,
           "attempts": item.attempt, **{name: None for name, _ in METRICS}}  # fmt: skip
    row.update(run_wall_s=run_wall_s, worker=_worker())
    return row


def lost_row(item: Item, status: str, message: str) -> dict[str, Any]:
    """The record of a run the infrastructure could not fly (``status`` one of
    :data:`LOST_STATUSES`): verdict ``lost``, kept apart from the rows by the store."""
    assert status in LOST_STATUSES, status
    return failed_row(item, LOST, message, status=status)


def is_lost(row: dict[str, Any]) -> bool:
    """Whether ``row`` records a lost run rather than a result (``worker_died`` rows of older
    versions included)."""
    return row.get("verdict") == LOST or row.get("status") in LOST_STATUSES


def _head(item: Item) -> dict[str, Any]:
    return {"sample": item.sample, "controller": item.controller, "seed": item.seed,
            "values": dict(item.values)}  # fmt: skip


def run_item(plan: Plan, item: Item) -> dict[str, Any]:
    """Build, fly and summarize one item into its row; every failure becomes a row. The first
    run of a controller in a process warms its kernel first (:func:`warm_up`).

    Raises:
        KeyboardInterrupt: Ctrl-C inside the run (the serial executor; workers ignore SIGINT).
    """
    if plan.test_kill:
        _test_kill_hook(plan.test_kill, item)
    if (plan.base_file, _kind(plan, item.controller)) not in _WARM:  # not in the run's wall time
        warm_up(plan, [item.controller])
    t0 = time.perf_counter()
    try:
        spec = build_spec(plan, item)
    except ScenarioError as exc:
        return failed_row(item, "error", f"invalid sample: {exc}", time.perf_counter() - t0)
    try:
        result = fly(spec, plan.timeout_s)
    except RunTimeout as exc:
        return failed_row(item, "timeout", str(exc), time.perf_counter() - t0)
    except Exception as exc:  # outside the loop (parts, summary): a bug, named in the row
        return failed_row(item, "error", f"internal error: {type(exc).__name__}: {exc}",
                          time.perf_counter() - t0)  # fmt: skip
    if result.status == "interrupted":
        raise KeyboardInterrupt(result.reason)
    return row_of(item, result, time.perf_counter() - t0)


def run_chunk(
    plan: Plan, items: Sequence[Item], on_row: Callable[[dict[str, Any]], None] | None = None
) -> list[dict[str, Any]]:
    """The rows of several items, in order (the function every worker calls)."""
    rows = []
    for item in items:
        rows.append(run_item(plan, item))
        if on_row is not None:
            on_row(rows[-1])
    return rows


def warm_up(plan: Plan, controllers: Sequence[str]) -> None:
    """Load (or compile) each controller's kernel: a few steps of the base scenario. Each process
    does it once per controller, before its first run of that controller (:func:`run_item`)."""
    from ppfc_mj.api import build_checked, simulate

    for kind in controllers:
        _WARM.add((plan.base_file, _kind(plan, kind)))
        item = Item(0, kind, 0, (("duration", 0.01),))
        try:
            simulate(build_checked(scenario_of(plan, item)), progress=False)
        except Exception:  # noqa: S110 - the real runs report whatever this would have met
            pass


def _test_kill_hook(spec: str, item: Item) -> None:
    """``K[@A],...``: SIGKILL this process on sample K (on attempt A only, where given)."""
    for part in spec.split(","):
        sample, _, attempt = part.strip().partition("@")
        if int(sample) == item.sample and (not attempt or int(attempt) == item.attempt):
            os.kill(os.getpid(), signal.SIGKILL)
