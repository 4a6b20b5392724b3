"""A tune file read and planned: the sweep of its samples, each controller's search space, the
objective; every check before any run.

Samples. The tune's ``sweep`` (a sweep file, or its keys inline) is planned with ``samples + test
.samples`` samples: sample ``k`` gets child ``k`` of ``SeedSequence(seed)``
(:func:`ppfc_mj.sweep.spec.sample_stream`). The tuner flies samples ``0 .. samples - 1``, the
held-out check samples ``samples .. samples + test.samples - 1``: other children of the same
seed, so of the same distribution, and disjoint from the tuning ones by construction (their spawn
keys differ); the tuner never sees them.

Search space. Each controller kind's is ``space.<kind>`` of the tune file, or else its entry of
``ppfc_mj/tune/spaces.yaml``. Each key is checked as a sweep's ``vary`` key is
(:func:`ppfc_mj.sweep.spec.check_values`): both ends of its range set on the base scenario, flown
by that controller, built.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ppfc_mj.errors import ScenarioError
from ppfc_mj.scenario.load import read_yaml
from ppfc_mj.scenario.schema.tune import Range, TuneConfig
from ppfc_mj.sweep.runner import METRICS
from ppfc_mj.sweep.spec import Sweep, check_values, plan_sweep, validate_sweep

__all__ = ["Param", "Tune", "read_tune", "default_spaces", "overrides_of", "OBJECTIVE_METRICS"]

SPACES_FILE = Path(__file__).with_name("spaces.yaml")
OBJECTIVE_METRICS = tuple(name for name, kind in METRICS if kind == "float"
                          and name not in ("wall_time_s", "run_wall_s"))  # fmt: skip
"""The summary metrics ``objective.minimize`` may name (the sweep rows' numeric columns)."""


@dataclass(frozen=True)
class Param:
    """One Optuna parameter: entry ``index`` of key ``key``'s value (None: the value itself)."""

    name: str
    key: str
    index: int | None
    low: float
    high: float
    log: bool


@dataclass
class Tune:
    """A planned tune: the file, its sweep (tuning and test samples), the spaces, the budget."""

    config: TuneConfig
    file: Path
    name: str
    sweep: Sweep
    controllers: tuple[str, ...]
    spaces: dict[str, dict[str, Range]]
    params: dict[str, tuple[Param, ...]]
    samples: int  # tuning samples: 0 .. samples - 1
    test_samples: int  # held out: samples .. samples + test_samples - 1
    fingerprint: str
    sets: tuple[str, ...] = ()  # --set overrides of the base scenario

    @property
    def directions(self) -> list[str]:
        return ["maximize"] + ["minimize"] * len(self.config.objective.minimize)


def default_spaces() -> dict[str, Any]:
    """The shipped default search spaces (``ppfc_mj/tune/spaces.yaml``), as raw data."""
    data, _ = read_yaml(SPACES_FILE)
    return data


def overrides_of(
    params: tuple[Param, ...], values: dict[str, float]
) -> tuple[tuple[str, Any], ...]:
    """A trial's parameter values as ``(key path, value)`` pairs (lists for list ranges)."""
    out: dict[str, Any] = {}
    for p in params:
        if p.index is None:
            out[p.key] = float(values[p.name])
        else:
            out.setdefault(p.key, []).append(float(values[p.name]))
    return tuple(out.items())


def read_tune(path: str | Path, controllers: tuple[str, ...] | None = None,
              trials: int | None = None, seed: int | None = None,
              duration: float | None = None, sets: tuple[str, ...] = ()) -> Tune:  # fmt: skip
    """Read, validate and plan a tune file (nothing runs). ``controllers``, ``trials``, ``seed``
    (the sampler's) and ``duration`` (of every run) replace the file's (``--controllers``,
    ``--trials``, ``--seed``, ``--duration``); ``sets`` are ``key.path=value`` overrides of the
    base scenario (``--set``).

    Raises:
        ScenarioError: one line naming the file, the key path and the reason.
    """
    file = str(path)
    data, _ = read_yaml(path)
    if not isinstance(data, dict):
        kind = "empty" if data is None else f"a {type(data).__name__}"
        raise ScenarioError(file, "", f"the file must hold a mapping of tune keys, it is {kind}")
    try:
        config = TuneConfig.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(file, *_explain(exc.errors()[0])) from None
    if trials is not None:
        config = config.model_copy(update={"trials": trials})
    if seed is not None:
        config = config.model_copy(update={"sampler": config.sampler.model_copy(
            update={"seed": seed})})  # fmt: skip
    for i, metric in enumerate(config.objective.minimize):
        if metric not in OBJECTIVE_METRICS:
            close = difflib.get_close_matches(metric, OBJECTIVE_METRICS, n=1, cutoff=0.5)
            hint = f"did you mean '{close[0]}'?" if close else "see docs/tune.md"
            raise ScenarioError(file, f"objective.minimize[{i}]",
                                f"unknown summary metric '{metric}'; {hint}")  # fmt: skip
    sweep_data, folder, stem, prefix, sweep_file = _sweep_source(config, Path(path), file)
    n, m = _count(sweep_data, sweep_file, prefix), config.test.samples
    kinds = controllers or config.controllers or sweep_data.get("controllers")
    sweep_data = {**sweep_data, "samples": n + m}
    if duration is not None:
        sweep_data["duration"] = duration
    if kinds:
        sweep_data["controllers"] = list(kinds)
    config_sweep = validate_sweep(sweep_data, sweep_file, prefix)
    sweep = plan_sweep(config_sweep, sweep_file, folder, stem, prefix, tuple(sets))
    spaces, params = _spaces(config, sweep, file)
    digest = json.dumps({"sweep": sweep.fingerprint, "sets": list(sets), "tune": config.model_dump(
        mode="json", exclude={"trials", "name", "description"})}, sort_keys=True)  # fmt: skip
    return Tune(
        config=config, file=Path(path), name=config.name or Path(path).stem, sweep=sweep,
        controllers=sweep.controllers, spaces=spaces, params=params, samples=n, test_samples=m,
        fingerprint=hashlib.sha256(digest.encode()).hexdigest()[:16], sets=tuple(sets),
    )  # fmt: skip


def _sweep_source(config: TuneConfig, path: Path, file: str):
    """The sweep keys, the folder ``base`` is relative to, a name stem, the keys' prefix and
    the file their errors name (the tune file for keys inline, else the sweep file)."""
    if isinstance(config.sweep, dict):
        return copy.deepcopy(config.sweep), path.parent, path.stem, "sweep.", file
    sweep_path = (path.parent / config.sweep).resolve()
    if not sweep_path.is_file():
        raise ScenarioError(file, "sweep", f"no such sweep file: {sweep_path}")
    data, _ = read_yaml(sweep_path)
    if not isinstance(data, dict):
        raise ScenarioError(file, "sweep", f"{sweep_path} holds no mapping of sweep keys")
    return data, sweep_path.parent, sweep_path.stem, "", str(sweep_path)


def _count(sweep_data: dict[str, Any], file: str, prefix: str) -> int:
    n = sweep_data.get("samples")
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise ScenarioError(file, f"{prefix}samples", f"the tuning samples: an integer >= 1 "
                            f"(got {n!r})")  # fmt: skip
    return n


def _spaces(config: TuneConfig, sweep: Sweep, file: str):
    defaults = default_spaces()
    spaces: dict[str, dict[str, Range]] = {}
    params: dict[str, tuple[Param, ...]] = {}
    for kind in config.space:
        if kind not in sweep.controllers:
            raise ScenarioError(file, f"space.{kind}", f"no controller of this tune is {kind!r} "
                                f"(controllers: {', '.join(sweep.controllers)})")  # fmt: skip
    for kind in sweep.controllers:
        if kind in config.space:
            space, where = config.space[kind], f"space.{kind}"
        elif kind in defaults:
            space = {k: Range.model_validate(v) for k, v in defaults[kind].items()}
            where = f"space.{kind} (default, {SPACES_FILE.name})"
        else:
            raise ScenarioError(file, f"space.{kind}", "no default search space for this "
                                "controller: give its keys and ranges")  # fmt: skip
        if not space:
            raise ScenarioError(file, where, "an empty search space: name at least one key")
        for key, rng in space.items():
            ends = [list(rng.lows()), list(rng.highs())] if isinstance(rng.low, tuple) else [
                rng.low, rng.high]  # fmt: skip
            check_values(sweep.plan, kind, key, ends, file, f"{where}.{key}", "range end")
        spaces[kind] = space
        params[kind] = tuple(_params(space))
    return spaces, params


def _params(space: dict[str, Range]):
    for key, rng in space.items():
        vector = isinstance(rng.low, tuple)
        for i, (lo, hi) in enumerate(zip(rng.lows(), rng.highs(), strict=True)):
            name = f"{key}[{i}]" if vector else key
            yield Param(name, key, i if vector else None, float(lo), float(hi), rng.log)


def _explain(err: dict[str, Any]) -> tuple[str, str]:
    """A pydantic error of the tune schema as ``(key path, reason)``."""
    loc = [str(p) for p in err["loc"] if not isinstance(p, int) and p not in (
        "str", "dict[str,any]", "float", "tuple[float, ...]", "function-after[_not_bool(), float]",
    )]  # fmt: skip
    if loc[:1] == ["space"] and len(loc) > 3:
        loc = loc[:3]  # space.<kind>.<key path>: the key path itself holds dots
    path = ".".join(loc)
    if err["type"] == "extra_forbidden":
        known = tuple(TuneConfig.model_fields) if len(loc) == 1 else ()
        close = difflib.get_close_matches(loc[-1], known, n=1, cutoff=0.5)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        return ".".join(loc[:-1]), f"unknown key '{loc[-1]}'{hint}"
    if err["type"] == "missing":
        return path, "required key is missing"
    msg = str(err["msg"]).removeprefix("Value error, ")
    return path, f"{msg} (got {err.get('input')!r})" if "input" in err and not isinstance(
        err.get("input"), dict) else msg  # fmt: skip
