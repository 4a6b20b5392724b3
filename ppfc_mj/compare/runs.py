"""The runs of a comparison: each controller's scenario built, then flown in turn."""

from __future__ import annotations

import dataclasses
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ppfc_mj.compare.columns import COLUMNS, SUMMARY_KEYS, VERDICT
from ppfc_mj.errors import PpfcError
from ppfc_mj.outputs import COMPARE_FILES

if TYPE_CHECKING:  # the heavy modules load when a comparison runs, not with the CLI's parser
    from ppfc_mj.record.compare import ControllerTrace
    from ppfc_mj.runspec import RunSpec
    from ppfc_mj.scenario import Scenario
    from ppfc_mj.sim.result import RunResult

__all__ = [
    "COMPARE_FILES",
    "PER_CONTROLLER",
    "FILTERS",
    "ABLATIONS",
    "CompareError",
    "ControllerRun",
    "Comparison",
    "plan_comparison",
    "tuned_blocks",
    "fly",
    "compare_controllers",
    "EXIT_DONE",
    "EXIT_DIVERGED",
    "EXIT_INTERNAL",
    "EXIT_INTERRUPTED",
]

EXIT_DONE, EXIT_DIVERGED, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 3, 4, 130
PER_CONTROLLER = ("controller.kind={kind}", "controller.on_breach=continue")
"""The overrides each controller's run adds after the user's ``--set`` (and, for a controller
without a compiled step on a numba scenario, ``controller.backend=numpy``)."""
FILTERS = {
    "none": (("", ("safety_filter.kind=none",)),),
    "cbf": (("", ("safety_filter.kind=cbf",)),),
    "both": (("", ("safety_filter.kind=none",)), ("+cbf", ("safety_filter.kind=cbf",))),
}
"""``--filter``: the runs of each controller, as (label suffix, overrides after
:data:`PER_CONTROLLER`); without ``--filter`` one run with the scenario's own setting."""
ABLATIONS = {
    "ppfc": (("-no-estimators", ("controller.observer.enabled=false",
                                 "controller.network.enabled=false")),),
    "pid": (("+observer", ("controller.pid.observer=true",)),),
    "smc": (("+observer", ("controller.smc.observer=true",)),),
    "geometric": (("+observer", ("controller.geometric.observer=true",)),),
}  # fmt: skip
"""``--ablations``: the extra run of each controller after its own, as (label suffix,
overrides): the PPF law without its observer and networks, each baseline with the PPF law's
position disturbance observer (the same law and gain). It separates the law from the
estimators."""


class CompareError(PpfcError):
    """Bad ``--controllers``: an unknown or unusable controller, one named twice (one line)."""


@dataclass
class ControllerRun:
    """One controller's run of the comparison.

    ``status`` is ``not run`` until it flies, then the run's status (``completed``,
    ``diverged``, ``error``, ``interrupted``); ``row`` is its line of the table, ``trace`` what
    the recording shows of it, ``result`` the whole result only where asked to keep it.
    """

    kind: str
    backend: str
    spec: RunSpec
    label: str = ""  # the row's name: the kind, ``KIND+cbf`` for the filtered run of --filter both
    status: str = "not run"
    reason: str = ""
    summary: dict[str, Any] | None = None
    row: dict[str, Any] | None = None
    trace: ControllerTrace | None = None
    result: RunResult | None = None
    traceback: str = ""

    def __post_init__(self) -> None:
        self.label = self.label or self.kind

    @property
    def finished(self) -> bool:
        """It flew to its end (completed, diverged or failed there) and has a summary."""
        return self.summary is not None and self.status != "interrupted"


@dataclass
class Comparison:
    """The scenario as every controller flies it (overrides applied) and each controller's run."""

    scenario: Scenario
    runs: list[ControllerRun]
    interrupted: bool = False
    notes: list[str] = field(default_factory=list)  # e.g. a controller moved to numpy
    filter: str | None = None  # --filter: none, cbf, both; None the scenario's own setting
    ablations: bool = False  # --ablations: each controller's ABLATIONS run too

    @property
    def finished(self) -> list[ControllerRun]:
        return [r for r in self.runs if r.finished]

    def exit_code(self) -> int:
        """130 interrupted, 4 a run failed (internal error), 3 a run diverged, else 0."""
        statuses = {r.status for r in self.runs}
        if self.interrupted:
            return EXIT_INTERRUPTED
        if "error" in statuses:
            return EXIT_INTERNAL
        return EXIT_DIVERGED if "diverged" in statuses else EXIT_DONE

    def to_json(self) -> dict[str, Any]:
        """``compare.json``: what ran, the table's rows and every controller's full summary."""
        from ppfc_mj.provenance import VERSION, machine, versions

        s = self.scenario
        return {
            "scenario": s.name, "source_file": s.source_file, "seed": s.seed,
            "duration_s": s.duration, "n_drones": s.n_drones, "overrides": list(s.overrides),
            "per_controller_overrides": list(PER_CONTROLLER),
            "filter": self.filter,
            "ablations": self.ablations,
            "ablation_overrides": {k + s: list(a) for k, rows in ABLATIONS.items()
                                   for s, a in rows} if self.ablations else {},
            "filter_overrides": {"KIND" + suffix: list(extra) for suffix, extra in
                                 FILTERS.get(self.filter or "", ())},
            "controllers": [r.label for r in self.runs],
            "ppfc_mj_version": VERSION, "versions": versions(), "machine": machine(),
            "status": "interrupted" if self.interrupted else "completed",
            "notes": list(self.notes),
            "columns": {c.key: {"label": c.label, "unit": c.unit} for c in COLUMNS},
            "rows": [r.row for r in self.finished],
            "summaries": {r.label: r.summary for r in self.finished},
            "not_finished": [
                {"controller": r.label, "status": r.status, "reason": r.reason}
                for r in self.runs if not r.finished
            ],
        }  # fmt: skip


def tuned_blocks(folder: str | Path) -> dict[str, str]:
    """Each ``tuned_<kind>.yaml`` of a ``ppfc-mj tune`` folder: its ``controller`` block as JSON
    text (an override's value), by kind in the shipped kinds' order, then by name.

    Raises:
        CompareError: no such folder, or no tuned file in it.
    """
    import json

    from ppfc_mj.scenario.load import read_yaml
    from ppfc_mj.scenario.schema import BUILTIN_CONTROLLERS

    files = sorted(Path(folder).glob("tuned_*.yaml")) if Path(folder).is_dir() else []
    if not files:
        raise CompareError(f"--tuned: {folder} holds no tuned_<controller>.yaml (ppfc-mj tune "
                           "writes them)")  # fmt: skip
    blocks = {}
    for f in files:
        data, _ = read_yaml(f)
        block = data.get("controller") if isinstance(data, dict) else None
        if not isinstance(block, dict) or "kind" not in block:
            raise CompareError(f"--tuned: {f} has no controller mapping with a kind")
        blocks[block["kind"]] = json.dumps(block)
    order = {k: i for i, k in enumerate(BUILTIN_CONTROLLERS)}
    return dict(sorted(blocks.items(), key=lambda kv: (order.get(kv[0], len(order)), kv[0])))


def plan_comparison(
    path: str | Path,
    controllers: Sequence[str] | None = None,
    *,
    overrides: Sequence[str] = (),
    seed: int | None = None,
    duration: float | None = None,
    filter: str | None = None,
    tuned: str | Path | None = None,
    ablations: bool = False,
) -> Comparison:
    """Read and build the scenario once per controller (twice with ``filter="both"``: without
    and with the safety filter, labels ``KIND`` and ``KIND+cbf``; with ``ablations`` each
    controller's :data:`ABLATIONS` run after its own); nothing flies yet.

    Args:
        controllers: kinds (shipped names or ``module:Class``); ``None`` = every shipped kind.
        filter: ``none`` or ``cbf`` sets ``safety_filter.kind`` for every run, ``both`` flies
            each controller without and with it; ``None`` keeps the scenario's setting.
        tuned: a ``ppfc-mj tune`` folder: each controller with a ``tuned_<kind>.yaml`` there
            flies with that file's ``controller`` block (then ``overrides``); without
            ``controllers``, the kinds of the folder's files.

    Raises:
        ScenarioError: a bad scenario or override; PpfcError: a bad controller name (one line,
            with did-you-mean).
    """
    from ppfc_mj.api import build_checked
    from ppfc_mj.control.base import ControllerLookupError, controller_class, has_compiled_step
    from ppfc_mj.errors import ScenarioError
    from ppfc_mj.scenario import read_scenario
    from ppfc_mj.scenario.schema import BUILTIN_CONTROLLERS

    blocks = tuned_blocks(tuned) if tuned is not None else {}
    default = list(blocks) if tuned is not None else BUILTIN_CONTROLLERS
    kinds = list(default if controllers is None else controllers)
    if not kinds:
        raise CompareError("--controllers: name at least one controller")
    if filter is not None and filter not in FILTERS:
        raise CompareError(f"--filter: {filter!r} is not one of {', '.join(FILTERS)}")
    variants = FILTERS.get(filter or "", (("", ()),))
    twice = sorted({k for k in kinds if kinds.count(k) > 1})
    if twice:
        raise CompareError(f"--controllers: {', '.join(twice)} named twice")
    base = read_scenario(path, overrides).with_overrides(seed=seed, duration=duration)
    runs, notes = [], [f"{k}: the gains of {tuned}/tuned_{k}.yaml" for k in kinds if k in blocks]

    def variants_of(kind: str) -> list[tuple[str, tuple[str, ...]]]:
        extra = ABLATIONS.get(kind, ()) if ablations else ()
        return [*variants, *((s + f, (*c, *a)) for s, a in extra for f, c in variants)]

    for kind, (suffix, chosen) in ((k, v) for k in kinds for v in variants_of(k)):
        extra = [*(p.format(kind=kind) for p in PER_CONTROLLER), *chosen]
        mine = [f"controller={blocks[kind]}"] if kind in blocks else []
        try:
            s = read_scenario(path, [*mine, *overrides, *extra])
            if s.controller.backend == "numba" and not has_compiled_step(controller_class(kind)):
                note = f"{kind} has no compiled step: it flies on the numpy backend"
                notes += [note] if note not in notes else []
                s = read_scenario(path, [*mine, *overrides, *extra, "controller.backend=numpy"])
            spec = build_checked(s.with_overrides(seed=seed, duration=duration))
        except ControllerLookupError as exc:
            raise CompareError(f"--controllers: {exc}") from None
        except ScenarioError as exc:
            if exc.key_path == "controller.kind":
                raise CompareError(f"--controllers: {exc.reason}") from None
            raise
        backend = "numpy" if spec.estimator is not None else spec.scenario.controller.backend
        runs.append(ControllerRun(kind, backend, spec, kind + suffix))  # numpy: the estimator's
    return Comparison(base, runs, notes=notes, filter=filter, ablations=ablations)


def fly(
    comparison: Comparison,
    *,
    on_start: Callable[[int, ControllerRun], None] | None = None,
    on_done: Callable[[int, ControllerRun, float], None] | None = None,
    keep_results: bool = False,
) -> Comparison:
    """Fly every controller's run in turn (``on_done`` gets the wall time, s). Ctrl-C ends the
    comparison there: the runs before it keep their results, ``interrupted`` is set."""
    from ppfc_mj.api import simulate
    from ppfc_mj.record.compare import ControllerTrace

    current: ControllerRun | None = None
    try:
        for k, run in enumerate(comparison.runs):
            current = run
            if on_start is not None:
                on_start(k, run)
            t0 = time.perf_counter()
            try:
                result = simulate(run.spec, progress=False)
            except Exception as exc:  # outside the loop (parts, summary): no result at all
                run.status, run.reason = "error", f"internal error: {type(exc).__name__}: {exc}"
                run.traceback = traceback.format_exc()
            else:
                run.status, run.reason = result.status, result.reason
                run.traceback = result.traceback
                if result.status == "interrupted":  # Ctrl-C inside the loop
                    raise KeyboardInterrupt
                trace = dataclasses.replace(ControllerTrace.from_result(result), kind=run.label)
                row = _row(run, result)
                run.row, run.trace, run.summary = row, trace, result.summary  # finished now
                run.result = result if keep_results else None
            if on_done is not None:
                on_done(k, run, time.perf_counter() - t0)
    except KeyboardInterrupt:
        comparison.interrupted = True
        if current is not None and not current.finished:
            current.status = "interrupted"
            current.reason = current.reason or "interrupted by the user"
    return comparison


def compare_controllers(
    path: str | Path,
    controllers: Sequence[str] | None = None,
    *,
    overrides: Sequence[str] = (),
    seed: int | None = None,
    duration: float | None = None,
    keep_results: bool = True,
    filter: str | None = None,
    ablations: bool = False,
) -> Comparison:
    """:func:`plan_comparison` and :func:`fly`: the Python API of ``ppfc-mj compare``."""
    comparison = plan_comparison(
        path,
        controllers,
        overrides=overrides,
        seed=seed,
        duration=duration,
        filter=filter,
        ablations=ablations,
    )
    return fly(comparison, keep_results=keep_results)


def _row(run: ControllerRun, result: RunResult) -> dict[str, Any]:
    import numpy as np

    s = result.summary or {}
    row: dict[str, Any] = {"controller": run.label, **{k: s.get(k) for k in SUMMARY_KEYS}}
    command = np.abs(np.asarray(result.rotor_command, dtype=float))
    finite = command[np.isfinite(command)]
    row["peak_rotor_command_n"] = float(finite.max()) if finite.size else None
    status = s.get("status")  # a run that did not complete: its status, not a verdict
    row["verdict"] = VERDICT[s.get("safe")] if status == "completed" else str(status).upper()
    row["backend"] = run.backend
    return row
