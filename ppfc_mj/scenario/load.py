"""Scenario files: reading YAML, ``--set`` overrides, and errors that name file, key and reason.

Loading never executes YAML tags (a ``yaml.SafeLoader`` subclass that also rejects duplicate
keys); every bad input raises :class:`ppfc_mj.ScenarioError`, whose message is one line
``FILE: KEY.PATH: reason``. A ``formation`` block is expanded into ``drones`` and ``topology``
here (:mod:`ppfc_mj.scenario.formations`).
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from ppfc_mj import reference
from ppfc_mj.errors import ScenarioError
from ppfc_mj.scenario.formations import expand
from ppfc_mj.scenario.schema import (
    EXPECT_REASON,
    EXPECTABLE,
    UNION_TAGS,
    FormationConfig,
    ReferenceConfig,
    Scenario,
)
from ppfc_mj.scenario.schema.types import Seed, Strict

__all__ = [
    "parse_scenario",
    "read_scenario",
    "apply_assignments",
    "key_steps",
    "set_key",
    "read_yaml",
    "scenario_files",
    "effective_yaml",
    "StrictSafeLoader",
    "SUFFIXES",
]

SUFFIXES = (".yaml", ".yml")
"""What a scenario file's name ends with, where a folder stands for the scenarios in it."""


class _FormationParts(Strict):
    """What a formation is generated from, validated before anything is generated."""

    formation: FormationConfig
    reference: ReferenceConfig = ReferenceConfig()
    seed: Seed = 0


def _key_path(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _model_at(loc: tuple[Any, ...]) -> type[BaseModel] | None:
    """The pydantic model class that owns the key at ``loc`` (for "did you mean")."""
    model: Any = Scenario
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        if isinstance(model, type) and issubclass(model, BaseModel):
            field = model.model_fields.get(str(part))
            if field is None:
                return None
            model = _unwrap(field.annotation)
        else:
            return None
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


def _unwrap(annotation: Any) -> Any:
    """Peel tuple[...], Annotated, Optional down to a BaseModel class where there is one."""
    for arg in getattr(annotation, "__args__", ()) or ():
        found = _unwrap(arg)
        if isinstance(found, type) and issubclass(found, BaseModel):
            return found
    return annotation


def _explain(err: dict[str, Any]) -> tuple[str, str]:
    loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and p in UNION_TAGS))
    path = _key_path(loc)
    kind = err["type"]
    if kind == "extra_forbidden":
        model = _model_at(loc)
        key = str(loc[-1])
        reason = f"unknown key '{key}'"
        if model is not None:
            known = [k for k, f in model.model_fields.items() if not f.exclude]
            close = difflib.get_close_matches(key, known, n=1, cutoff=0.5)
            reason += (
                f"; did you mean '{close[0]}'?" if close else f"; known keys: {', '.join(known)}"
            )
        return path, reason
    if kind == "missing" and loc and isinstance(loc[-1], int):  # a vec3 with too few entries
        return _key_path(loc[:-1]), f"must be a list of 3 numbers [x, y, z], got {_len(err)}"
    if kind == "too_long" and _len(err) is not None and err.get("ctx", {}).get("max_length") == 3:
        return path, f"must be a list of 3 numbers [x, y, z], got {_len(err)}"
    if kind == "missing":
        return path, "required key is missing"
    if kind == "model_type":
        return path, f"must be a mapping of keys (got {err.get('input')!r})"
    if kind in ("finite_number",):
        return path, "must be a finite number (not NaN or inf)"
    if kind == "union_tag_invalid":  # a misspelt kind of a union (reference.path.kind, ...)
        ctx = err.get("ctx", {})
        return path + ".kind" if path else "kind", _unknown_kind(ctx.get("tag"), ctx)
    if kind == "literal_error" and loc and loc[-1] == "kind":  # a kind with one choice so far
        return path, _unknown_kind(err.get("input"), err.get("ctx", {}))
    if kind == "union_tag_not_found":
        return path, "needs a 'kind' key"
    if kind == "tuple_type" or kind == "too_short" or kind == "too_long":
        return path, err["msg"].replace("Tuple", "list").replace("tuple", "list")
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    if msg.startswith("unknown kind "):  # it names the value already
        return path, msg
    return (
        path,
        f"{msg} (got {err.get('input')!r})" if "input" in err and kind != "model_type" else msg,
    )


def _unknown_kind(tag: Any, ctx: dict[str, Any]) -> str:
    """``unknown kind 'waypoint'; did you mean 'waypoints'? (kinds: helix, hover, ...)``."""
    known = re.findall(r"'([^']*)'", str(ctx.get("expected_tags") or ctx.get("expected") or ""))
    reason = f"unknown kind {tag!r}"
    close = difflib.get_close_matches(str(tag), known, n=1, cutoff=0.5)
    if close:
        reason += f"; did you mean '{close[0]}'?"
    return reason + (f" (kinds: {', '.join(known)})" if known else "")


def _first_error(errors: list[dict[str, Any]]) -> dict[str, Any]:
    """The error to report: an unknown key before anything else (a misspelt ``topolgy:`` also
    makes ``topology`` missing; the misspelling is the cause), then pydantic's order.

    ``expect`` values passed :func:`_check_expect`: a bound's errors matter, not the bool
    branch's.
    """
    errors = [e for e in errors if e["loc"][:3:2] != ("expect", "bool")] or errors
    unknown = [e for e in errors if e["type"] == "extra_forbidden"]
    return (unknown or errors)[0]


def _len(err: dict[str, Any]) -> int | None:
    value = err.get("input")
    return len(value) if isinstance(value, (list, tuple)) else None


def _check_expect(data: dict[str, Any], file: str | None) -> None:
    """``expect`` names known metrics: ``safe: true|false``, the others ``{min: .., max: ..}``.

    Checked on the raw data so the message names the metric and not a branch of the union.
    """
    expect = data.get("expect")
    if not isinstance(expect, dict):
        return  # the schema reports the wrong type
    for name, value in expect.items():
        key = f"expect.{name}"
        if name == EXPECT_REASON:
            if not isinstance(value, str) or not value.strip():
                raise ScenarioError(file, key, f"must be a sentence saying why (got {value!r})")
            continue
        if name not in EXPECTABLE:
            close = difflib.get_close_matches(str(name), EXPECTABLE, n=1)
            hint = (
                f"did you mean '{close[0]}'?"
                if close
                else f"expectable: {', '.join(EXPECTABLE)} (and {EXPECT_REASON}: a sentence)"
            )
            raise ScenarioError(file, key, f"unknown metric; {hint}")
        if name == "safe" and not isinstance(value, bool):
            raise ScenarioError(file, key, f"must be true or false (got {value!r})")
        if name != "safe" and not isinstance(value, dict):
            raise ScenarioError(
                file, key, f"must be a bound {{min: ..., max: ...}} (got {value!r})"
            )


def parse_scenario(
    data: Any, file: str | None = None, text: str = "", overrides: Sequence[str] = ()
) -> Scenario:
    """Validate a mapping (e.g. from YAML) against the schema into a :class:`Scenario`.

    Schema only: :func:`ppfc_mj.parse_scenario` adds the cross-field checks of
    :mod:`ppfc_mj.runspec`.

    Raises:
        ScenarioError: naming the file, the key path and the reason.
    """
    if not isinstance(data, dict):
        kind = "empty" if data is None else f"a {type(data).__name__}"
        raise ScenarioError(
            file, "", f"the file must hold a mapping of scenario keys, it is {kind}"
        )
    _check_expect(data, file)
    try:
        data = _expand_formation(data, file)
        scenario = Scenario.model_validate(
            {**data, "source_file": file, "source_text": text, "overrides": tuple(overrides)}
        )
    except ValidationError as exc:
        path, reason = _explain(_first_error(exc.errors()))
        raise ScenarioError(file, path, reason) from None
    return scenario


def _expand_formation(data: dict[str, Any], file: str | None) -> dict[str, Any]:
    """A ``formation`` block becomes generated ``drones`` and ``topology``."""
    if data.get("formation") is None:
        return data
    for key in ("drones", "topology"):
        if key in data:
            raise ScenarioError(
                file, key, "a formation generates drones and topology: give one or the other"
            )
    parts = _FormationParts.model_validate(
        {k: data[k] for k in ("formation", "reference", "seed") if k in data}
    )
    ref = reference.from_params(parts.reference.path.model_dump(), parts.reference.yaw.model_dump(),
                                turns=parts.reference.formation_heading == "path")  # fmt: skip
    return expand(data, parts.formation, ref.row(0.0), parts.seed)


_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def key_steps(key: str, file: str | None) -> list[str | int]:
    """``drones[1].position`` -> ``["drones", 1, "position"]``: the steps of a key path as
    ``--set`` and a sweep's ``vary`` spell it.

    Raises:
        ScenarioError: a part that is no key name.
    """
    steps: list[str | int] = []
    for part in key.split("."):
        m = _SEGMENT.match(part)
        if m is None:
            raise ScenarioError(file, key, f"'{part}' is not a key name")
        steps.append(m.group(1))
        steps.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return steps


def set_key(data: dict[str, Any], key: str, value: Any, file: str | None) -> None:
    """Set the key path ``key`` of raw scenario data to ``value`` in place (``--set`` without the
    YAML parsing of the value); missing mappings on the way are created, so the schema (not this
    function) decides whether a key exists.

    Raises:
        ScenarioError: a bad key path, a list entry that does not exist, a parent that is no
            mapping.
    """
    steps = key_steps(key, file)
    node: Any = data
    for k, step in enumerate(steps[:-1]):
        where = _key_path(tuple(steps[: k + 1]))
        if isinstance(step, int):
            if not isinstance(node, list) or step >= len(node):
                raise ScenarioError(file, where, "no such list entry to override")
            node = node[step]
        else:
            if not isinstance(node, dict):
                raise ScenarioError(file, where, "is not a mapping")
            node = node.setdefault(step, {})
    last = steps[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise ScenarioError(file, key, "no such list entry to override")
    elif not isinstance(node, dict):
        raise ScenarioError(file, key, "its parent is not a mapping")
    node[last] = value


def apply_assignments(data: dict[str, Any], assignments: Sequence[str], file: str | None) -> None:
    """Apply ``key.path=value`` overrides (value parsed as YAML) to raw scenario data in place.

    ``drones[1].position=[1, 2, 0]`` and ``funnel.rho0=3`` both work; missing mappings on the
    way are created, so the schema (not this function) decides whether a key exists.
    """
    for text in assignments:
        key, sep, raw = text.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ScenarioError(file, key or text, "an override needs the form key.path=value")
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError:
            raise ScenarioError(file, key, f"cannot parse the value {raw!r} as YAML") from None
        set_key(data, key, value, file)


class StrictSafeLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that rejects a key given twice in one mapping (safe_load keeps the last
    one silently, so a second ``funnel:`` block would quietly replace the first)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key '{key}'", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def _yaml_key_path(text: str, mark: Any) -> str:
    """The key path of the YAML node at ``mark`` (``yaml.compose`` builds nodes, runs no tags)."""
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        return ""
    steps: list[Any] = []
    while isinstance(node, (yaml.MappingNode, yaml.SequenceNode)):
        if isinstance(node, yaml.MappingNode):
            children = [(k.value, v) for k, v in node.value]
        else:
            children = list(enumerate(node.value))
        for step, child in children:
            if (
                child.start_mark.index
                <= mark.index
                < max(child.end_mark.index, child.start_mark.index + 1)
            ):
                steps.append(step)
                node = child
                break
        else:
            break
    return _key_path(tuple(steps))


def read_yaml(path: str | Path) -> tuple[Any, str]:
    """A YAML file's data and text, read as :func:`read_scenario` reads a scenario (no tags
    executed, duplicate keys rejected); a sweep file is read the same way.

    Raises:
        ScenarioError: a missing file, a directory, an unreadable or empty file, YAML syntax.
    """
    p = Path(path)
    file = str(path)
    if not p.exists():
        raise ScenarioError(file, "", "no such file")
    if p.is_dir():
        raise ScenarioError(file, "", "is a directory, not a scenario file")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(file, "", f"cannot be read: {exc}") from None
    if not text.strip():
        raise ScenarioError(file, "", "the file is empty")
    try:
        data = yaml.load(text, Loader=StrictSafeLoader)  # safe: a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        if isinstance(exc, yaml.constructor.ConstructorError):  # e.g. a !!python/... tag
            key = _yaml_key_path(text, mark) if mark else ""
            raise ScenarioError(file, key, f"YAML error{where}: {problem}") from None
        raise ScenarioError(file, "", f"YAML syntax error{where}: {problem}") from None
    return data, text


def read_scenario(path: str | Path, overrides: Sequence[str] = ()) -> Scenario:
    """Read a scenario YAML file against the schema, with optional ``key.path=value`` overrides.

    Schema only: :func:`ppfc_mj.load_scenario` adds the cross-field checks.

    Raises:
        ScenarioError: for every bad input (missing file, directory, empty file, YAML syntax,
            duplicate keys, unknown keys, wrong types, NaN, out-of-range values).
    """
    file = str(path)
    data, text = read_yaml(path)
    if overrides:
        if not isinstance(data, dict):
            return parse_scenario(data, file=file, text=text)  # raises the "mapping" error
        apply_assignments(data, overrides, file)
        text += "".join(f"\n# override: {a}" for a in overrides)
    return parse_scenario(data, file=file, text=text, overrides=overrides)


def scenario_files(path: str | Path) -> list[Path]:
    """``path`` itself if it is not a folder, else every ``*.yaml`` / ``*.yml`` file under it
    (recursively, sorted): how ``validate`` and the pytest gate read a folder.

    Raises:
        ScenarioError: a folder that holds no scenario file.
    """
    root = Path(path)
    if not root.is_dir():
        return [root]
    found = sorted(p for p in root.rglob("*") if p.suffix in SUFFIXES and p.is_file())
    if not found:
        raise ScenarioError(str(path), "", "a folder with no *.yaml or *.yml scenario file in it")
    return found


def effective_yaml(scenario: Scenario, header: Sequence[str] = ()) -> str:
    """The scenario as it runs, as YAML that :func:`read_scenario` reads back to the same run:
    every key with its value (defaults included, so a later change of a default does not change
    what the file means), ``--set``, ``--seed`` and ``--duration`` applied, a ``formation``
    expanded into its ``drones`` and ``topology``.

    Args:
        scenario: a validated scenario.
        header: comment lines put first (without ``#``), e.g. where the scenario came from.
    """
    data = scenario.model_dump(mode="json", exclude={"formation"}, exclude_none=True)  # None:
    # the default of every key that may hold it
    lines = [f"# {line}" for line in header]
    if scenario.formation is not None:
        block = yaml.safe_dump(scenario.formation.model_dump(mode="json"), sort_keys=False)
        lines += ["# expanded from the formation:", *(f"#   {x}" for x in block.splitlines())]
    body = yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
    return "\n".join([*lines, body]) if lines else body
