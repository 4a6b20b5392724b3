"""A benchmark from start to end: every task of the suite, for every filter mode, as one paired
sweep of every controller (:func:`ppfc_mj.sweep.run_sweep`: its executors, its Parquet store,
its ``--resume``), then the rows merged and scored (:mod:`.report`).

Each task and filter mode gets ``DIR/tasks/<task>-<filter>/``: ``base.yaml`` (the task's base
scenario with its ``set`` keys, the ``--quick`` keys and ``safety_filter.kind`` applied, as it
runs), ``sweep.yaml`` (the task as a sweep file of that base) and the sweep's own outputs. A
task whose base the safety filter refuses (docs/safety_filter.md, "The formation's room") is
recorded as ``refused`` with the reason, and flies nothing. ``DIR/manifest.json`` names what
the folder holds (suite digest, controllers, filters, quick, tuned gains, modifications):
``--resume`` continues only the same benchmark.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from ppfc_mj.benchmark.kinds import CONTROLLERS, FILTERS
from ppfc_mj.benchmark.suite import Suite, Task
from ppfc_mj.errors import ScenarioError
from ppfc_mj.outputs import OutputError, write_json_atomic, write_text_atomic
from ppfc_mj.scenario.load import read_scenario, read_yaml
from ppfc_mj.sweep.run import SweepInterrupted, run_sweep
from ppfc_mj.sweep.spec import Item, Sweep, read_sweep, scenario_of

__all__ = ["FILTERS", "CONTROLLERS", "TaskRun", "Options", "run_benchmark",
           "BenchmarkInterrupted", "tuned_sets", "task_sweep"]  # fmt: skip

MANIFEST = "manifest.json"
OUTPUTS = ("benchmark.json", "leaderboard.md", "leaderboard.html", "leaderboard.png",
           "runs.parquet", MANIFEST, "tasks")  # fmt: skip
_KEEP = ("kind", "on_breach", "backend", "model")  # controller keys a tuned file does not set


@dataclass(frozen=True)
class Options:
    """How to fly the suite (the command's arguments)."""

    controllers: tuple[str, ...] = CONTROLLERS
    filter: str = "both"
    quick: bool = False
    tuned: Path | None = None
    executor: str = "local"
    workers: int | None = None
    address: str | None = None
    seed: int | None = None  # added to every task's seed (the rows are then not the suite's)
    duration: float | None = None  # every task's duration (s)
    sets: tuple[str, ...] = ()  # KEY=VALUE set on every task's base

    @property
    def modified(self) -> list[str]:
        """What makes these runs differ from the suite's own (empty: the suite as released)."""
        out = [f"--seed {self.seed}"] if self.seed else []
        out += [f"--duration {self.duration:g}"] if self.duration is not None else []
        return out + [f"--set {s}" for s in self.sets] + (["--quick"] if self.quick else [])


@dataclass
class TaskRun:
    """One task flown with one filter mode: its sweep's rows and aggregates, or why not."""

    task: str
    filter: str
    status: str  # completed | interrupted | refused
    reason: str = ""
    folder: Path | None = None
    sweep: Sweep | None = None
    rows: list[dict[str, Any]] = field(default_factory=list)
    aggregates: dict[str, Any] = field(default_factory=dict)
    wall_s: float = 0.0
    skipped: int = 0


class BenchmarkInterrupted(KeyboardInterrupt):
    """Ctrl-C during a benchmark, after the partial outputs were written (``.runs``)."""

    def __init__(self, runs: list[TaskRun], note: str) -> None:
        super().__init__(note)
        self.runs = runs


def tuned_sets(tuned: Path | None, controllers: tuple[str, ...],
               seeds: set[int]) -> dict[str, tuple[tuple[str, Any], ...]]:  # fmt: skip
    """``{kind: (("controller.<key>", value), ...)}`` from ``DIR/tuned_<kind>.yaml`` (the
    ``controller`` mapping of a complete scenario; kind, on_breach, backend and model stay the
    task's). A controller without a file flies its rule gains.

    Raises:
        ScenarioError: a tuned file without a controller mapping, or whose seed is a task's
            (the suite's samples must be disjoint from the ones the gains were tuned on).
    """
    if tuned is None:
        return {}
    if not tuned.is_dir():
        raise ScenarioError(str(tuned), "", "--tuned: not a directory")
    out = {}
    for kind in controllers:
        path = tuned / f"tuned_{_safe(kind)}.yaml"
        if not path.is_file():
            continue
        data, _ = read_yaml(path)
        ctrl = data.get("controller") if isinstance(data, dict) else None
        if not isinstance(ctrl, dict):
            raise ScenarioError(str(path), "controller", "a tuned file needs the controller "
                                "mapping that holds the tuned gains")  # fmt: skip
        if data.get("seed") in seeds:
            raise ScenarioError(str(path), "seed", f"{data['seed']} is a seed of the suite's "
                                "tasks: tune on other samples than the test's")  # fmt: skip
        out[kind] = tuple((f"controller.{k}", v) for k, v in ctrl.items() if k not in _KEEP)
    return out


def _safe(kind: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in kind)


def task_sweep(suite: Suite, tid: str, filt: str, opts: Options, folder: Path) -> Sweep:
    """Write the task's ``base.yaml`` and ``sweep.yaml`` into ``folder`` and plan the sweep.

    Raises:
        ScenarioError: a bad task (naming the suite file and ``tasks.<id>``) or, from the
            filter's rule, a base the filter refuses (key path ``safety_filter...``).
    """
    task: Task = suite.config.tasks[tid]
    sets = {**task.set, **(task.quick.set if opts.quick else {})}
    overrides = [f"{k}={json.dumps(v)}" for k, v in sets.items()]
    overrides += [*opts.sets, f"safety_filter.kind={filt}"]
    base = suite.bases[tid]
    scenario = read_scenario(base, overrides)
    data = scenario.model_dump(mode="json", exclude={"formation", "expect", "reproduces"},
                               exclude_none=True)  # fmt: skip
    folder.mkdir(parents=True, exist_ok=True)
    head = (f"# Task {tid} of suite {suite.name} {suite.version}: {base} with "
            f"{', '.join(overrides)} (written by ppfc-mj benchmark)\n")  # fmt: skip
    write_text_atomic(folder / "base.yaml", head + yaml.safe_dump(data, sort_keys=False))
    duration = opts.duration or (task.quick.duration if opts.quick else task.duration)
    sweep = {
        "name": f"{tid}-{filt}", "description": task.tests, "base": "base.yaml",
        "samples": task.quick.samples if opts.quick else task.samples,
        "seed": task.seed + (opts.seed or 0), "controllers": list(opts.controllers),
        "vary": {k: {d.kind: list(d.args) if isinstance(d.args, tuple) else d.args}
                 for k, d in task.vary.items()},
        "timeout": task.timeout, "on_breach": "continue",
        **({"duration": duration} if duration is not None else {}),
    }  # fmt: skip
    write_text_atomic(folder / "sweep.yaml", yaml.safe_dump(sweep, sort_keys=False))
    return read_sweep(folder / "sweep.yaml")


def _flies_without_filter(suite: Suite, tid: str, opts: Options) -> bool:
    """Whether the task plans without the filter (then the filter refused it); a bad task
    raises its own error here."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="ppfc-mj-benchmark-") as tmp:
        task_sweep(suite, tid, "none", opts, Path(tmp))
    return True


def _with_tuned(sweep: Sweep, sets: dict[str, tuple[tuple[str, Any], ...]]) -> Sweep:
    """The sweep with each tuned controller's gains set (checked on sample 0's scenario)."""
    from ppfc_mj.api import build_checked

    if not sets:
        return sweep
    cs = {k: (*sets.get(k, ()), *v) for k, v in sweep.plan.controller_sets.items()}
    sweep.plan = replace(sweep.plan, controller_sets=cs)
    for kind in sets:
        try:
            build_checked(scenario_of(sweep.plan, Item(0, kind, 0, ())))
        except ScenarioError as exc:
            raise ScenarioError(f"tuned_{_safe(kind)}.yaml", exc.key_path, exc.reason) from None
    tag = json.dumps({k: list(v) for k, v in sorted(sets.items())}, default=str)
    sweep.fingerprint = hashlib.sha256((sweep.fingerprint + tag).encode()).hexdigest()[:16]
    return sweep


def _prepare(out: Path, manifest: dict[str, Any], resume: bool, force: bool) -> None:
    held = [n for n in OUTPUTS if (out / n).exists()]
    if held and resume:
        try:
            old = json.loads((out / MANIFEST).read_text())
        except (OSError, ValueError):
            old = {}
        if old != manifest:
            raise OutputError(f"{out}: holds another benchmark (another suite version, "
                              "controllers, filters, --quick or tuned gains); choose another "
                              "--out, or --force to start over")  # fmt: skip
    elif held and not force:
        raise OutputError(f"{out}: already holds a benchmark ({', '.join(held)}); --resume "
                          "continues it, --force starts over, or choose another --out")  # fmt: skip
    elif held:
        for name in held:
            path = out / name
            shutil.rmtree(path) if path.is_dir() else path.unlink()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{out}: cannot create the output folder: {exc.strerror}") from None
    write_json_atomic(out / MANIFEST, manifest)


def run_benchmark(
    suite: Suite,
    out: str | Path,
    opts: Options = Options(),
    *,
    resume: bool = False,
    force: bool = False,
    on_task: Callable[[str, str, int, int], None] | None = None,
    on_progress: Callable[..., None] | None = None,
) -> list[TaskRun]:
    """Fly every task for every filter mode of ``opts`` into ``out``; returns the task runs
    (the caller writes the report: :func:`ppfc_mj.benchmark.report.write_outputs`).

    Raises:
        ScenarioError: a bad suite, task, tuned file or ``--set`` (before any run).
        OutputError: ``out`` holds another benchmark (without ``resume``/``force``).
        BenchmarkInterrupted: Ctrl-C (the rows finished are kept; ``--resume`` continues).
    """
    out = Path(out)
    seeds = {t.seed + (opts.seed or 0) for t in suite.config.tasks.values()}
    tuned = tuned_sets(opts.tuned, opts.controllers, seeds)
    manifest = {"suite": suite.name, "version": suite.version, "digest": suite.digest,
                "controllers": list(opts.controllers), "filters": list(FILTERS[opts.filter]),
                "quick": opts.quick, "modified": opts.modified,
                "tuned": {k: [list(p) for p in v] for k, v in tuned.items()}}  # fmt: skip
    manifest = json.loads(json.dumps(manifest, default=str))
    plans: list[TaskRun] = []
    for tid in suite.config.tasks:  # every task planned (and checked) before any flies
        for filt in FILTERS[opts.filter]:
            plans.append(TaskRun(tid, filt, "planned", folder=out / "tasks" / f"{tid}-{filt}"))
    _prepare(out, manifest, resume, force)
    for run in plans:
        try:
            run.sweep = _with_tuned(task_sweep(suite, run.task, run.filter, opts, run.folder),
                                    tuned)  # fmt: skip
        except ScenarioError as exc:
            if run.filter == "cbf" and _flies_without_filter(suite, run.task, opts):
                run.status, run.reason = "refused", f"{exc.key_path}: {exc.reason}"
                continue
            raise
    for k, run in enumerate(plans):
        if run.sweep is None:
            continue
        if on_task is not None:
            on_task(run.task, run.filter, k + 1, len(plans))
        try:
            o = run_sweep(run.sweep, run.folder, executor=opts.executor, workers=opts.workers,
                          address=opts.address, resume=True, plots=False,
                          on_progress=on_progress)  # fmt: skip
        except SweepInterrupted as exc:
            o = exc.outcome
            run.status, run.reason = "interrupted", str(exc)
            run.rows, run.aggregates, run.wall_s = o.rows, o.aggregates, o.wall_s
            for later in plans[k + 1 :]:
                if later.sweep is not None:
                    later.status, later.reason = "interrupted", "not started"
            raise BenchmarkInterrupted(plans, str(exc)) from None
        run.status, run.rows, run.aggregates = o.status, o.rows, o.aggregates
        run.wall_s, run.skipped = o.wall_s, o.skipped
    return plans
