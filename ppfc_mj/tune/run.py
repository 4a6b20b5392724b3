"""A tune from start to end: the output folder, the studies, the untuned reference, the trial
rounds, the pick, the held-out check, the outputs.

The pick (documented in docs/tune.md): among every complete trial of a controller, the best
``maximize`` value, then the smallest of each ``minimize`` value in turn, then the earliest trial:
a point of the Pareto front (``study.best_trials``), the lexicographic one. The untuned gains
(the scenario's own: the paper's, or the baselines' rule) fly the same tuning samples first; they
are kept, and said to be, when no trial beats them in that order, so a tune never hands back
gains worse on its own samples than the ones it started from.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ppfc_mj.outputs import OutputError
from ppfc_mj.tune.report import TUNE_JSON, TuneOutcome, write_outputs
from ppfc_mj.tune.spec import Tune, overrides_of
from ppfc_mj.tune.study import UNTUNED, Evaluation, Runner, complete, open_study, pick

__all__ = ["TuneOutcome", "TuneInterrupted", "run_tune", "JOURNAL", "TUNE_JSON"]

JOURNAL = "study.journal"
_OUTPUTS = (JOURNAL, TUNE_JSON, "tune.png", "tune.html")


class TuneInterrupted(KeyboardInterrupt):
    """Ctrl-C during a tune, after the partial ``tune.json`` was written (``.outcome``)."""

    def __init__(self, outcome: TuneOutcome, note: str) -> None:
        super().__init__(note)
        self.outcome = outcome


def _storage(out: Path, resume: bool, force: bool):
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    journal = out / JOURNAL
    earlier = [p for p in (*(out / n for n in _OUTPUTS), *out.glob("tuned_*.yaml")) if p.exists()]
    if earlier and not (resume or force):
        raise OutputError(f"{out} holds an earlier tune ({', '.join(p.name for p in earlier)}); "
                          "--resume continues it, --force starts over")  # fmt: skip
    if force and not resume:
        for p in earlier:
            p.unlink()
    out.mkdir(parents=True, exist_ok=True)
    return JournalStorage(JournalFileBackend(str(journal)))


def _studies(tune: Tune, storage) -> dict[str, Any]:
    from optuna.trial import TrialState

    names = {s.study_name: s for s in storage.get_all_studies()}
    studies = {}
    for kind in tune.controllers:
        earlier = names.get(f"{tune.name}:{kind}")
        before = len(storage.get_all_trials(earlier._study_id)) if earlier else 0
        study = open_study(tune, kind, storage, before)
        mark = study.user_attrs.get("fingerprint")
        if mark is not None and mark != tune.fingerprint:
            raise OutputError(f"{study.study_name}: the folder's study was made by another tune "
                              "file (or other settings); --force starts over")  # fmt: skip
        study.set_user_attr("fingerprint", tune.fingerprint)
        for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
            study.tell(t.number, state=TrialState.FAIL)  # left by a killed tuner: not counted
        studies[kind] = study
    return studies


def run_tune(
    tune: Tune,
    out: str | Path,
    *,
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    resume: bool = False,
    force: bool = False,
    plots: bool = True,
    on_trial: Callable[[str, int, int, Evaluation], None] | None = None,
) -> TuneOutcome:
    """Tune every controller of ``tune`` into ``out`` (see the module docstrings).

    Raises:
        OutputError: ``out`` holds an earlier tune (without ``resume``/``force``), or one of
            another tune file.
        TuneInterrupted: Ctrl-C, after the partial outputs were written.
    """
    import optuna

    from ppfc_mj.sweep.executors import EXECUTORS, LocalPool, SweepExecutorError

    if executor not in EXECUTORS:
        raise SweepExecutorError(
            f"--executor: unknown {executor!r} (one of {', '.join(EXECUTORS)})"
        )
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out = Path(out)
    storage = _storage(out, resume, force)
    studies = _studies(tune, storage)
    runner = Runner(tune, executor, workers, address)
    cores = 1 if executor == "serial" else (workers or os.cpu_count() or 1)
    batch = max(1, math.ceil(cores / (tune.samples * len(tune.controllers))))
    t0 = time.perf_counter()
    status, note = "completed", ""
    tested: dict[str, dict[str, Any]] = {}
    try:
        with _ray(executor, workers, address), LocalPool(workers) as pool:
            runner.pool = pool if executor == "local" else None
            _untuned(tune, runner, studies)
            while True:
                todo = {k: min(batch, tune.config.trials - len(complete(s)))
                        for k, s in studies.items()}  # fmt: skip
                todo = {k: n for k, n in todo.items() if n > 0}
                if not todo:
                    break

                def told(kind: str, trial: Any, ev: Evaluation) -> None:
                    if on_trial is not None:
                        on_trial(kind, len(complete(studies[kind])), tune.config.trials, ev)

                runner.round(studies, todo, told)
            tested = _held_out(tune, runner, studies)
    except KeyboardInterrupt:
        status = "interrupted"
        done = sum(len(complete(s)) for s in studies.values())
        note = (f"interrupted by the user after {done} complete trials; ppfc-mj tune --resume "
                "continues it (the trials in flight are marked failed, never counted)")  # fmt: skip
    cost = {"executor": executor, "workers": cores, "runs": runner.runs,
            "run_wall_s": round(runner.run_wall_s, 3)}  # fmt: skip
    outcome = write_outputs(tune, out, studies, tested, status, note,
                            time.perf_counter() - t0, plots, cost)  # fmt: skip
    if status == "interrupted":
        raise TuneInterrupted(outcome, note)
    return outcome


def _untuned(tune: Tune, runner: Runner, studies: dict[str, Any]) -> None:
    """The untuned gains on the tuning samples, once per study (kept in its user attributes)."""
    jobs = [(f"{k}#{UNTUNED}", k, (), False) for k, s in studies.items()
            if UNTUNED not in s.user_attrs]  # fmt: skip

    def done(label: str, rows: list[dict[str, Any]]) -> None:
        from ppfc_mj.tune.study import evaluate_rows

        ev = evaluate_rows(tune, rows)
        studies[label.partition("#")[0]].set_user_attr(
            UNTUNED, {**ev.to_dict(), "values": [v if math.isfinite(v) else 1e300
                                                 for v in ev.values]})  # fmt: skip

    runner.fly(jobs, done)


def _held_out(tune: Tune, runner: Runner, studies: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The chosen and the untuned gains of every controller on the held-out samples."""
    from ppfc_mj.tune.study import evaluate_rows

    jobs, chosen = [], {}
    for kind, study in studies.items():
        best, keep_untuned = pick(tune, study)
        jobs.append((f"{kind}#untuned-test", kind, (), True))
        if best is not None and not keep_untuned:
            chosen[kind] = best
            jobs.append((f"{kind}#tuned-test", kind, overrides_of(tune.params[kind],
                                                                   best.params), True))  # fmt: skip
    got: dict[str, dict[str, Any]] = {k: {} for k in studies}

    def done(label: str, rows: list[dict[str, Any]]) -> None:
        kind, _, which = label.partition("#")
        got[kind][which.removesuffix("-test")] = evaluate_rows(tune, rows).to_dict()

    runner.fly(jobs, done)
    for kind in studies:
        if kind not in chosen and "untuned" in got[kind]:
            got[kind]["tuned"] = got[kind]["untuned"]  # the untuned gains were kept
    return got


class _ray:
    """One Ray for the whole tune (``--executor ray``): each round's ``run_ray`` finds it
    running and leaves it up; shut down at the end."""

    def __init__(self, executor: str, workers: int | None, address: str | None) -> None:
        self.on = executor == "ray"
        self.workers, self.address = workers, address

    def __enter__(self) -> None:
        if self.on:
            from ppfc_mj.sweep.ray_executor import start_ray

            self.started = start_ray(self.workers, self.address)

    def __exit__(self, *exc: Any) -> None:
        if self.on and self.started:
            import ray

            ray.shutdown()
