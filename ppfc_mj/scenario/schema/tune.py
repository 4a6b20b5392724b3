"""Schema of a tune file (``ppfc-mj tune``): the tuning distribution, the search spaces, the
objective, the budget and the held-out test set.

``docs/tune.md`` documents every key with its default and meaning. Whether a search-space key
path exists, and whether an ``objective.minimize`` metric is a summary metric, is checked when
the tune is planned (:mod:`ppfc_mj.tune.spec`), not here.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from ppfc_mj.scenario.schema.types import Float, Int, Seed, Strict

__all__ = ["Range", "TestSet", "Objective", "Sampler", "TuneConfig", "MAXIMIZE"]

MAXIMIZE = ("safe_fraction", "separation_fraction")
"""What ``objective.maximize`` may name: the fraction of the tuning samples whose verdict is
``safe``, or ``safe`` or ``breach`` (the separation kept); every other sample counts against."""

Bound = Float | tuple[Float, ...]


class Range(Strict):
    """One search-space entry: a key path's range. ``low``/``high`` numbers give one parameter;
    lists of equal length give a list value with one parameter per entry (e.g. a per-axis gain
    ``[x, y, z]``); ``log: true`` samples on a log scale (every bound > 0)."""

    low: Bound
    high: Bound
    log: bool = False

    @model_validator(mode="after")
    def _ordered(self) -> Range:
        lows, highs = self.lows(), self.highs()
        if len(lows) != len(highs) or not lows:
            raise ValueError(f"low and high need the same number of entries (got {len(lows)} "
                             f"and {len(highs)})")  # fmt: skip
        for i, (lo, hi) in enumerate(zip(lows, highs, strict=True)):
            at = f" (entry {i})" if isinstance(self.low, tuple) else ""
            if lo > hi:
                raise ValueError(f"low > high{at}: {lo:g} > {hi:g}")
            if lo == hi:
                raise ValueError(f"empty range{at}: low = high = {lo:g}")
            if self.log and lo <= 0:
                raise ValueError(f"a log range must stay above 0{at} (low = {lo:g})")
        return self

    def lows(self) -> tuple[float, ...]:
        return self.low if isinstance(self.low, tuple) else (self.low,)

    def highs(self) -> tuple[float, ...]:
        return self.high if isinstance(self.high, tuple) else (self.high,)


class TestSet(Strict):
    """``test``: the held-out samples every controller's chosen gains fly after tuning (sample
    ids after the tuning ones: disjoint by construction, see :mod:`ppfc_mj.tune.spec`)."""

    samples: Annotated[Int, Field(ge=1, le=100_000)] = 32


class Objective(Strict):
    """``objective``: maximise ``maximize``, then minimise each of ``minimize`` (summary metrics,
    the mean over the tuning samples that have it); the chosen trial is the best in that order."""

    maximize: Literal["safe_fraction", "separation_fraction"] = "safe_fraction"
    minimize: tuple[str, ...] = ("rms_position_steady_m", "rms_thrust_deviation_n")


class Sampler(Strict):
    """``sampler``: Optuna's sampler and its seed (recorded in ``tune.json``)."""

    kind: Literal["tpe", "random"] = "tpe"
    seed: Seed = 0
    startup_trials: Annotated[Int, Field(ge=0)] = 10  # tpe: random trials before the model


class TuneConfig(Strict):
    """A tune file: ``sweep`` (a sweep file's path or its keys inline) defines the tuning
    distribution; ``space`` the search space per controller kind (replacing that kind's
    default, ``ppfc_mj/tune/spaces.yaml``)."""

    name: Annotated[str, Field(min_length=1)] | None = None  # default: the file's stem
    description: str = ""
    sweep: Annotated[str, Field(min_length=1)] | dict[str, Any]
    controllers: Annotated[tuple[str, ...], Field(min_length=1)] | None = None
    trials: Annotated[Int, Field(ge=1, le=100_000)] = 100
    test: TestSet = TestSet()
    objective: Objective = Objective()
    sampler: Sampler = Sampler()
    space: dict[str, dict[str, Range]] = {}
