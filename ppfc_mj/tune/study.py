"""The tuning itself: one Optuna study per controller in one journal file, trials flown as small
sweeps of the tuning samples on the sweep's executors, the held-out check at the end.

A trial of controller ``K`` is the tuning samples flown by ``K`` with the trial's parameters set
(:func:`ppfc_mj.tune.spec.overrides_of`): items of the sweep whose controller is the label
``K#<trial>``, whose keys are the sweep's for ``K`` plus the trial's. Rounds: each controller
asks ``batch`` trials, and every item of the round goes to the executor in one call (one local
pool, one Ray job), the rows coming back as they finish; a trial is told to its study as soon
as its last row is in. The objective values of a trial: the fraction of *all* its tuning samples
that count (``safe``; or ``safe`` or ``breach``: an error, a time-out or a divergence counts
against, never dropped), then the mean of each ``minimize`` metric over the samples that have it
(``inf`` where none has).

Storage: Optuna's :class:`~optuna.storages.JournalStorage` on ``DIR/study.journal`` (appended
as trials are asked and told: it survives a SIGKILL). ``--resume`` loads it, marks the trials
left running by a killed or interrupted tuner as failed (they are never counted), and asks trials
until every controller has ``trials`` complete ones; the sampler is re-seeded with the seed plus
the trials already in the study (a fresh sampler with the first seed would repeat the first
points). Every controller gets the same number of trials and the same tuning samples.

Test hook: when the environment variable ``PPFC_MJ_TUNE_TEST_KILL`` holds ``T``, the tuner kills
itself with SIGKILL right after asking its trial number ``T + 1`` of this process (so the journal
holds a trial left running): how the tests show that ``--resume`` counts no trial twice.
"""

from __future__ import annotations

import math
import os
import signal
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

from ppfc_mj.sweep.run import execute_items
from ppfc_mj.sweep.runner import KILL_HOOK
from ppfc_mj.sweep.spec import Item
from ppfc_mj.tune.spec import Tune, overrides_of

__all__ = ["Evaluation", "Runner", "open_study", "evaluate_rows", "complete", "pick", "KILL_ENV",
           "UNTUNED"]  # fmt: skip

KILL_ENV = "PPFC_MJ_TUNE_TEST_KILL"
UNTUNED = "untuned"


@dataclass
class Evaluation:
    """What a set of samples flown by one parameter set said."""

    samples: int
    counts: dict[str, int]
    fraction: float
    means: dict[str, float]

    @property
    def values(self) -> list[float]:
        return [self.fraction, *self.means.values()]

    def to_dict(self) -> dict[str, Any]:
        from ppfc_mj.sweep.aggregate import wilson

        good = round(self.fraction * self.samples)
        return {
            "samples": self.samples,
            "counts": self.counts,
            "fraction": self.fraction,
            "wilson95": list(wilson(good, self.samples) or ()),
            "means": {k: (None if math.isinf(v) else v) for k, v in self.means.items()},
        }


def evaluate_rows(tune: Tune, rows: list[dict[str, Any]]) -> Evaluation:
    """The objective of a trial's (or a check's) rows; see the module docstring."""
    good = ("safe",) if tune.config.objective.maximize == "safe_fraction" else ("safe", "breach")
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["verdict"]] = counts.get(r["verdict"], 0) + 1
    means = {}
    for metric in tune.config.objective.minimize:
        seen = [r[metric] for r in rows if r.get(metric) is not None and math.isfinite(r[metric])]
        means[metric] = sum(seen) / len(seen) if seen else math.inf
    fraction = sum(counts.get(v, 0) for v in good) / len(rows) if rows else 0.0
    return Evaluation(len(rows), counts, fraction, means)


def open_study(tune: Tune, kind: str, storage, done_before: int = 0):
    """Controller ``kind``'s study in ``storage`` (created or loaded), with its sampler."""
    import optuna

    c = tune.config.sampler
    seed = c.seed + done_before
    if c.kind == "random":
        sampler: Any = optuna.samplers.RandomSampler(seed=seed)
    else:
        sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=c.startup_trials)
    return optuna.create_study(study_name=f"{tune.name}:{kind}", storage=storage,
                               directions=tune.directions, sampler=sampler,
                               load_if_exists=True)  # fmt: skip


@dataclass
class Runner:
    """Flies parameter sets of the tune's controllers on one executor."""

    tune: Tune
    executor: str = "local"
    workers: int | None = None
    address: str | None = None
    asked: int = 0  # trials asked by this process (the test hook)
    runs: int = 0  # runs flown by this process
    run_wall_s: float = 0.0  # their summed wall time in the workers (build, loop, summary), s
    kill_after: int | None = field(default=None)
    pool: Any = None  # a LocalPool kept open for the whole tune (executor local)

    def __post_init__(self) -> None:
        hook = os.environ.get(KILL_ENV, "")
        self.kill_after = int(hook) if hook.strip().isdigit() else None

    def fly(self, jobs: list[tuple[str, str, tuple[tuple[str, Any], ...], bool]],
            on_done: Callable[[str, list[dict[str, Any]]], None]) -> None:  # fmt: skip
        """Fly every job ``(label, kind, overrides, test)``: the tuning samples (``test``
        False) or the held-out ones, in one executor call; ``on_done(label, rows)`` once a
        job's rows are all in."""
        t = self.tune
        sweep = t.sweep
        base_sets = sweep.plan.controller_sets
        sets, items, expected = {}, [], {}
        for label, kind, overrides, test in jobs:
            sets[label] = (*base_sets[kind], *overrides)
            picked = [i for i in sweep.items() if i.controller == kind
                      and (i.sample >= t.samples) == test]  # fmt: skip
            items += [Item(i.sample, label, i.seed, i.values) for i in picked]
            expected[label] = len(picked)
        plan = replace(sweep.plan, controller_sets=sets, test_kill=os.environ.get(KILL_HOOK, ""))
        got: dict[str, list[dict[str, Any]]] = {label: [] for label in expected}

        def on_rows(rows: list[dict[str, Any]]) -> None:
            for row in rows:
                self.runs += 1
                self.run_wall_s += row.get("run_wall_s") or 0.0
                label = row["controller"]
                got[label].append(row)
                if len(got[label]) == expected[label]:
                    on_done(label, sorted(got[label], key=lambda r: r["sample"]))

        if items:
            execute_items(self.executor, plan, items, tuple(sets), on_rows, self.workers,
                          self.address, self.pool)  # fmt: skip

    def round(
        self,
        studies: dict[str, Any],
        batch: dict[str, int],
        on_told: Callable[[str, Any, Evaluation], None],
    ) -> None:
        """Ask ``batch[kind]`` trials of each study, fly them together, tell each as it ends.
        Ctrl-C (KeyboardInterrupt) tells the trials not finished as failed, then re-raises."""
        from optuna.distributions import FloatDistribution
        from optuna.trial import TrialState

        open_trials: dict[str, tuple[str, Any]] = {}
        jobs = []
        for kind, n in batch.items():
            params = self.tune.params[kind]
            space = {p.name: FloatDistribution(p.low, p.high, log=p.log) for p in params}
            for _ in range(n):
                trial = studies[kind].ask(space)
                self.asked += 1
                if self.kill_after is not None and self.asked > self.kill_after:
                    os.kill(os.getpid(), signal.SIGKILL)
                label = f"{kind}#{trial.number}"
                open_trials[label] = (kind, trial)
                jobs.append((label, kind, overrides_of(params, trial.params), False))

        def done(label: str, rows: list[dict[str, Any]]) -> None:
            kind, trial = open_trials.pop(label)
            ev = evaluate_rows(self.tune, rows)
            trial.set_user_attr("counts", ev.counts)
            studies[kind].tell(trial, ev.values)
            on_told(kind, trial, ev)

        try:
            self.fly(jobs, done)
        finally:
            for kind, trial in open_trials.values():
                studies[kind].tell(trial.number, state=TrialState.FAIL)


def complete(study) -> list[Any]:
    """The study's complete trials (the ones a budget counts)."""
    from optuna.trial import TrialState

    return study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))


def _rank(values: list[float], directions: list[str]) -> tuple[float, ...]:
    return tuple(-v if d == "maximize" else v for v, d in zip(values, directions, strict=True))


def pick(tune: Tune, study) -> tuple[Any | None, bool]:
    """The chosen trial (None: none complete) and whether the untuned gains beat it."""
    trials = complete(study)
    best = min(trials, key=lambda t: (*_rank(t.values, tune.directions), t.number), default=None)
    untuned = study.user_attrs.get(UNTUNED)
    if untuned is None:
        return best, False
    if best is None:
        return None, True
    return best, _rank(untuned["values"], tune.directions) < _rank(best.values, tune.directions)
