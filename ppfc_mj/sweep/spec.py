"""A sweep file read and planned: the base scenario, the samples' values and seeds, the items.

Everything is checked here, before any run: the sweep file's schema
(:mod:`ppfc_mj.scenario.schema.sweep`), the base scenario (schema and build), each controller,
and each ``vary`` key with the extreme values of its distribution applied to the base (a bad key
or value fails with one line naming ``vary.<key>``).

Seeds (numpy ``SeedSequence``): sample ``k`` gets child ``k`` of ``SeedSequence(seed)``, which is
``SeedSequence(seed, spawn_key=(k,))`` whatever the number of samples, workers or executor. Its
own children are, in order, the scenario seed of sample ``k`` (child 0: one 32-bit word) and one
stream per ``vary`` key in the file's order (child ``1 + j``), so adding a key at the end leaves
the others' values unchanged. Every controller of a paired sweep flies sample ``k`` with the same
values and seed.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from ppfc_mj.errors import ScenarioError
from ppfc_mj.scenario.load import key_steps, parse_scenario, read_scenario, read_yaml, set_key
from ppfc_mj.scenario.schema.sweep import DISTRIBUTIONS, Distribution, SweepConfig

__all__ = [
    "Item",
    "Plan",
    "Sweep",
    "ValueColumn",
    "read_sweep",
    "validate_sweep",
    "plan_sweep",
    "check_values",
    "sample_stream",
    "sample_values",
    "sample_seed",
    "grid_index",
    "scenario_of",
]

_KEY_ERRORS = ("unknown key", "no such list entry", "is not a mapping", "its parent is not",
               "is not a key name")  # fmt: skip
_SWEEP_SETS = ("controller.kind", "controller.on_breach")  # set per controller by the sweep


@dataclass(frozen=True)
class Item:
    """One run of the sweep: sample ``sample`` flown by ``controller``; ``attempt`` counts the
    tries (a worker that died on it makes the next one)."""

    sample: int
    controller: str
    seed: int
    values: tuple[tuple[str, Any], ...]
    attempt: int = 1

    @property
    def key(self) -> tuple[int, str]:
        return (self.sample, self.controller)


@dataclass(frozen=True)
class ValueColumn:
    """A column of ``runs.parquet`` holding (an entry of) a sampled value."""

    name: str  # ``vary.<key>`` or ``vary.<key>[i]``
    key: str
    index: int | None  # the list entry, None for a scalar value
    kind: str  # float | bool | string


@dataclass(frozen=True)
class Plan:
    """What a worker needs to turn an item into a scenario (small and picklable)."""

    sweep_file: str
    base_file: str
    base_data: dict[str, Any]
    controller_sets: dict[str, tuple[tuple[str, Any], ...]]
    timeout_s: float
    test_kill: str = ""  # the test hook of ppfc_mj.sweep.runner (read in the parent)


@dataclass
class Sweep:
    """A planned sweep: the file, the plan for the workers, the value columns and the items."""

    config: SweepConfig
    file: Path
    name: str
    plan: Plan
    controllers: tuple[str, ...]
    columns: tuple[ValueColumn, ...]
    fingerprint: str
    notes: list[str] = field(default_factory=list)
    _items: list[Item] | None = field(default=None, repr=False, compare=False)

    @property
    def paired(self) -> bool:
        return len(self.controllers) > 1

    def items(self) -> list[Item]:
        """Every (sample, controller), sorted by sample, then the controllers' order (the
        scenario seed is the sample's, or its value of a varied ``seed``)."""
        if self._items is None:
            out = []
            for k in range(self.config.samples):
                values = sample_values(self.config, k, self.plan.base_data)
                seed = values.get("seed", sample_seed(self.config.seed, k))
                out += [Item(k, c, seed, tuple(values.items())) for c in self.controllers]
            self._items = out
        return list(self._items)


def sample_stream(seed: int, k: int) -> np.random.SeedSequence:
    """Child ``k`` of ``SeedSequence(seed)`` (equal to ``SeedSequence(seed).spawn(k + 1)[k]``)."""
    return np.random.SeedSequence(seed, spawn_key=(k,))


def sample_seed(seed: int, k: int) -> int:
    """The scenario seed of sample ``k``: a 32-bit word of its child stream 0."""
    return int(sample_stream(seed, k).spawn(1)[0].generate_state(1, np.uint32)[0])


def grid_index(config: SweepConfig, k: int) -> dict[str, int]:
    """The entry each ``grid`` key takes in sample ``k``: the grids crossed, the first grid key
    of the file varying fastest, starting over after every combination."""
    out, stride = {}, 1
    for key, dist in config.vary.items():
        if dist.grid is not None:
            out[key] = (k // stride) % len(dist.grid)
            stride *= len(dist.grid)
    return out


def sample_values(config: SweepConfig, k: int, base_data: dict[str, Any]) -> dict[str, Any]:
    """The value of every ``vary`` key in sample ``k`` (plain Python numbers and lists)."""
    streams = sample_stream(config.seed, k).spawn(1 + len(config.vary))[1:]
    grid = grid_index(config, k)
    values = {}
    for (key, dist), stream in zip(config.vary.items(), streams, strict=True):
        rng = np.random.default_rng(stream)
        if dist.uniform is not None:
            value: Any = float(rng.uniform(*dist.uniform))
        elif dist.normal is not None:
            value = float(rng.normal(*dist.normal))
        elif dist.jitter is not None:
            base = np.asarray(_base_value(base_data, key, None), dtype=float)
            value = (base + rng.uniform(-dist.jitter, dist.jitter, size=base.shape)).tolist()
        elif dist.choice is not None:
            value = copy.deepcopy(dist.choice[int(rng.integers(len(dist.choice)))])
        else:
            value = copy.deepcopy(dist.grid[grid[key]])
        values[key] = value
    return values


def scenario_of(plan: Plan, item: Item):
    """The scenario of an item: the base with the sweep's duration, the sample's seed, its values
    and the controller's keys (schema only; :func:`ppfc_mj.api.build_checked` builds it).

    Raises:
        ScenarioError: a sampled value the scenario rejects (e.g. a normal draw below a bound).
    """
    data = copy.deepcopy(plan.base_data)
    sets = [("seed", item.seed), *item.values, *plan.controller_sets[item.controller]]
    for key, value in sets:
        set_key(data, key, value, plan.base_file)
    overrides = tuple(f"{key}={json.dumps(value)}" for key, value in sets)
    return parse_scenario(data, file=plan.base_file, overrides=overrides)


def read_sweep(
    path: str | Path,
    *,
    seed: int | None = None,
    duration: float | None = None,
    overrides: Sequence[str] = (),
) -> Sweep:
    """Read, validate and plan a sweep file (nothing runs). ``seed`` and ``duration`` replace
    the file's ``seed`` and ``duration``; ``overrides`` (``KEY=VALUE``, as ``--set`` spells
    them) change the base scenario of every sample.

    Raises:
        ScenarioError: one line naming the file (the sweep file, or the base scenario for a
            problem of its own), the key path and the reason.
    """
    file = str(path)
    data, _ = read_yaml(path)
    if not isinstance(data, dict):
        kind = "empty" if data is None else f"a {type(data).__name__}"
        raise ScenarioError(file, "", f"the file must hold a mapping of sweep keys, it is {kind}")
    data = {**data, **({"seed": seed} if seed is not None else {}),
            **({"duration": duration} if duration is not None else {})}  # fmt: skip
    return plan_sweep(validate_sweep(data, file), file, Path(path).parent, Path(path).stem,
                      overrides=tuple(overrides))  # fmt: skip


def validate_sweep(data: dict[str, Any], file: str, prefix: str = "") -> SweepConfig:
    """The sweep keys of ``data`` checked against the schema (``prefix``: where they sit in
    ``file``, e.g. ``sweep.`` inside a tune file).

    Raises:
        ScenarioError: one line naming ``file``, the key path and the reason.
    """
    try:
        return SweepConfig.model_validate(data)
    except ValidationError as exc:
        where, reason = _explain(exc.errors()[0])
        raise ScenarioError(file, (prefix + where).rstrip("."), reason) from None


def plan_sweep(config: SweepConfig, file: str, folder: Path, stem: str, prefix: str = "",
               overrides: tuple[str, ...] = ()) -> Sweep:  # fmt: skip
    """Plan a validated sweep: read and build its base (``base`` relative to ``folder``, with
    ``key.path=value`` ``overrides``), check its controllers and ``vary`` keys (``prefix``: where
    the sweep keys sit in ``file``).

    Raises:
        ScenarioError: one line naming the file, the key path and the reason.
    """
    from ppfc_mj.api import build_checked

    base_path = (folder / config.base).resolve()
    if not base_path.is_file():
        raise ScenarioError(file, f"{prefix}base", f"no such scenario file: {base_path}")
    base = read_scenario(base_path, overrides)
    if config.duration is not None:
        base = base.with_overrides(duration=config.duration)
    build_checked(base)
    base_data = base.model_dump(mode="json", exclude={"formation"}, exclude_none=True)
    controllers, sets, notes = _controllers(config, base, file, prefix)
    plan = Plan(file, str(base_path), base_data, sets, config.timeout)
    for key, dist in config.vary.items():
        where = f"{prefix}vary.{key}"
        try:
            key_steps(key, file)
        except ScenarioError as exc:
            raise ScenarioError(file, where, exc.reason) from None
        if key in _SWEEP_SETS or (key == "controller.backend" and config.controllers):
            raise ScenarioError(file, where, "the sweep sets it for each controller "
                                "(controllers, on_breach)")  # fmt: skip
        check_values(plan, controllers[0], key, _probes(dist, base_data, key, file, where),
                     file, where, dist.kind)  # fmt: skip
    digest = json.dumps({"sweep": config.model_dump(mode="json"), "base": base_data},
                        sort_keys=True)  # fmt: skip
    return Sweep(
        config=config, file=Path(file), name=config.name or stem, plan=plan,
        controllers=controllers, columns=_columns(config, base_data),
        fingerprint=hashlib.sha256(digest.encode()).hexdigest()[:16], notes=notes,
    )  # fmt: skip


def _controllers(config: SweepConfig, base, file: str, prefix: str = ""):
    from ppfc_mj.control.base import ControllerLookupError, controller_class, has_compiled_step

    kinds = config.controllers or (base.controller.kind,)
    sets, notes = {}, []
    for k, kind in enumerate(kinds):
        pairs: list[tuple[str, Any]] = [("controller.kind", kind),
                                        ("controller.on_breach", config.on_breach)]  # fmt: skip
        try:
            compiled = has_compiled_step(controller_class(kind))
        except ControllerLookupError as exc:
            raise ScenarioError(file, f"{prefix}controllers[{k}]", str(exc)) from None
        if base.controller.backend == "numba" and not compiled:
            notes.append(f"{kind} has no compiled step: it flies on the numpy backend")
            pairs.append(("controller.backend", "numpy"))
        sets[kind] = tuple(pairs)
    return tuple(kinds), sets, notes


def _base_value(base_data: dict[str, Any], key: str, file: str | None,
                where: str | None = None) -> Any:  # fmt: skip
    node: Any = base_data
    for step in key_steps(key, file):
        ok = (isinstance(step, int) and isinstance(node, list) and step < len(node)) or (
            isinstance(step, str) and isinstance(node, dict) and step in node
        )
        if not ok:
            raise ScenarioError(file, where or f"vary.{key}", "jitter needs a base value: the base "
                                "scenario has no such key")  # fmt: skip
        node = node[step]
    return node


def _probes(dist: Distribution, base_data: dict[str, Any], key: str, file: str,
            where: str) -> list[Any]:  # fmt: skip
    """The values that bound what ``dist`` draws (every one of a choice or a grid)."""
    if dist.uniform is not None:
        return list(dist.uniform)
    if dist.normal is not None:
        return [dist.normal[0]]
    if dist.jitter is not None:
        base = _base_value(base_data, key, file, where)
        numbers = base if isinstance(base, list) else [base]
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in numbers):
            raise ScenarioError(file, where, f"jitter needs a number or a list of numbers "
                                f"(the base value is {base!r})")  # fmt: skip
        a = np.asarray(base, dtype=float)
        return [(a + dist.jitter).tolist(), (a - dist.jitter).tolist()]
    return list(dist.choice if dist.choice is not None else dist.grid)


def check_values(plan: Plan, controller: str, key: str, values: list[Any], file: str,
                 where: str, what: str) -> None:  # fmt: skip
    """The key path ``key`` with each of ``values`` on the base scenario, flown by
    ``controller``, built: the check of a sweep's ``vary`` key and of a tune's search space.

    Raises:
        ScenarioError: naming ``where`` in ``file``: a bad or unknown key path, or a value
            (called ``what``: the distribution, the range's end) the scenario rejects.
    """
    from ppfc_mj.api import build_checked

    try:
        key_steps(key, file)
    except ScenarioError as exc:
        raise ScenarioError(file, where, exc.reason) from None
    for value in values:
        item = Item(0, controller, 0, ((key, value),))
        try:
            build_checked(scenario_of(plan, item))
        except ScenarioError as exc:
            if exc.reason.startswith(_KEY_ERRORS):
                raise ScenarioError(file, where, f"{exc.reason} (in the base scenario "
                                    f"{plan.base_file})") from None  # fmt: skip
            at = f"{exc.key_path}: " if exc.key_path and exc.key_path != key else ""
            raise ScenarioError(file, where, f"{what} value {value!r} makes the base "
                                f"scenario invalid: {at}{exc.reason}") from None  # fmt: skip


def _columns(config: SweepConfig, base_data: dict[str, Any]) -> tuple[ValueColumn, ...]:
    out = []
    for key, dist in config.vary.items():
        if dist.uniform is not None or dist.normal is not None:
            examples: list[Any] = [0.0]
        elif dist.jitter is not None:
            examples = [_base_value(base_data, key, None)]
        else:
            examples = list(dist.choice if dist.choice is not None else dist.grid)
        out += _columns_of(key, examples)
    return tuple(out)


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _columns_of(key: str, examples: list[Any]) -> list[ValueColumn]:
    """One float column for numbers, one per entry for lists of numbers of one length; else one
    bool or string column (other values are stored as JSON text)."""
    name = f"vary.{key}"
    if all(_number(x) for x in examples):
        return [ValueColumn(name, key, None, "float")]
    lengths = {len(x) if isinstance(x, list | tuple) else -1 for x in examples}
    if len(lengths) == 1 and min(lengths) > 0 and all(all(_number(v) for v in x) for x in examples):
        return [ValueColumn(f"{name}[{i}]", key, i, "float") for i in range(lengths.pop())]
    if all(isinstance(x, bool) for x in examples):
        return [ValueColumn(name, key, None, "bool")]
    return [ValueColumn(name, key, None, "string")]


def _explain(err: dict[str, Any]) -> tuple[str, str]:
    """A pydantic error of the sweep schema as ``(key path, reason)``."""
    import difflib

    loc = tuple(err["loc"])
    path = ".".join(str(p) if not isinstance(p, int) else f"[{p}]" for p in loc).replace(".[", "[")
    if err["type"] == "extra_forbidden":
        inside_vary = len(loc) == 3 and loc[0] == "vary"
        known = DISTRIBUTIONS if inside_vary else tuple(SweepConfig.model_fields)
        what = "distribution" if inside_vary else "key"
        close = difflib.get_close_matches(str(loc[-1]), known, n=1, cutoff=0.5)
        hint = f"did you mean '{close[0]}'?" if close else f"known: {', '.join(known)}"
        where = ".".join(str(p) for p in loc[:-1])
        return where, f"unknown {what} '{loc[-1]}'; {hint}"
    if err["type"] == "missing":
        return path, "required key is missing"
    msg = str(err["msg"]).removeprefix("Value error, ")
    if err["type"] in ("model_type", "model_attributes_type", "dict_type"):
        return path, f"must be a mapping of keys (got {err.get('input')!r})"
    return path, f"{msg} (got {err.get('input')!r})" if "input" in err else msg
