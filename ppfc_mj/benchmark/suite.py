"""A benchmark suite file (``benchmark/suite.yaml``): its schema, its digest and its tasks.

A suite has a ``name``, a ``version`` and ``tasks``; each task is a sweep (``ppfc-mj sweep``'s
keys: a base scenario, its samples, seed, duration and ``vary`` block) with what it tests and
why its numbers are what they are, plus ``set`` (keys set on the base for every run) and
``quick`` (the shortened form of ``--quick``: fewer samples, a shorter duration, more ``set``).

The digest (:func:`suite_digest`) is the SHA-256 of the suite's tasks as read (the schema's
canonical JSON) and of the text of every base scenario they name: any change to a task, or to a
scenario a task flies, changes it. :data:`DIGESTS` holds the digest of every released version of
each suite; a test compares the shipped suite's digest with its version's, so a changed task
needs a version bump (and a new entry here).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

from pydantic import Field, ValidationError, field_validator

from ppfc_mj._resources import suite_dir
from ppfc_mj.errors import ScenarioError
from ppfc_mj.scenario.load import read_yaml
from ppfc_mj.scenario.schema.sweep import Distribution
from ppfc_mj.scenario.schema.types import Float, Int, Seed, Strict

__all__ = ["Quick", "Task", "SuiteConfig", "Suite", "read_suite", "suite_digest", "DIGESTS",
           "default_suite"]  # fmt: skip

DIGESTS: dict[str, dict[str, str]] = {
    "formation-safety": {
        "1": "1f0c98eb3fd27b8187d75041b30d82d7e4d9657cc140b65c4229421abc69d24b",
    },
}
"""``{suite name: {version: digest}}``: the digest of every released suite version."""


class Quick(Strict):
    """``quick``: what ``--quick`` changes (a smoke test of the whole suite, not a result)."""

    samples: Annotated[Int, Field(ge=1, le=100)] = 2
    duration: Annotated[Float, Field(gt=0, le=3600)] = 1.0  # s
    set: dict[str, Any] = {}  # more keys set on the base (e.g. fewer drones)


class Task(Strict):
    """One task: a sweep of a base scenario with what it tests and why."""

    title: Annotated[str, Field(min_length=1)]
    tests: Annotated[str, Field(min_length=1)]  # what the task tests
    why: Annotated[str, Field(min_length=1)]  # why its numbers are what they are
    base: Annotated[str, Field(min_length=1)]  # relative to the suite file
    samples: Annotated[Int, Field(ge=1, le=1_000_000)]
    seed: Seed
    duration: Annotated[Float, Field(gt=0, le=3600)] | None = None  # s; None: the base's
    set: dict[str, Any] = {}  # keys set on the base for every run (as --set spells them)
    vary: dict[str, Distribution] = {}
    timeout: Annotated[Float, Field(gt=0)] = 600.0  # s of wall time per run
    quick: Quick = Quick()


class SuiteConfig(Strict):
    """A suite file: ``name``, ``version``, ``description`` and ``tasks`` (id -> task)."""

    name: Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")]
    version: Annotated[str, Field(min_length=1, pattern=r"^[0-9A-Za-z_.-]+$")]
    description: str = ""
    tasks: Annotated[dict[str, Task], Field(min_length=1)]

    @field_validator("tasks")
    @classmethod
    def _ids(cls, tasks: dict[str, Task]) -> dict[str, Task]:
        bad = [t for t in tasks if not t.replace("_", "").replace("-", "").isalnum()]
        if bad:
            raise ValueError(f"task id {bad[0]!r}: letters, digits, '_' and '-' only")
        seeds = [t.seed for t in tasks.values()]
        twice = sorted({s for s in seeds if seeds.count(s) > 1})
        if twice:
            raise ValueError(f"seed {twice[0]} is used by two tasks (each task its own)")
        return tasks


@dataclass(frozen=True)
class Suite:
    """A read suite: its file, configuration, the base file of each task and its digest."""

    file: Path
    config: SuiteConfig
    bases: dict[str, Path]
    digest: str

    @property
    def name(self) -> str:
        return self.config.name

    @property
    def version(self) -> str:
        return self.config.version


def default_suite() -> Path:
    """The shipped suite file (``benchmark/suite.yaml``)."""
    return suite_dir() / "suite.yaml"


def suite_digest(config: SuiteConfig, bases: dict[str, Path]) -> str:
    """SHA-256 of the tasks (canonical JSON) and of each base scenario's text (see module)."""
    h = hashlib.sha256()
    tasks = {k: t.model_dump(mode="json") for k, t in config.tasks.items()}
    h.update(json.dumps({"name": config.name, "tasks": tasks}, sort_keys=True).encode())
    for task in sorted(bases):
        h.update(task.encode() + b"\0" + bases[task].read_bytes().replace(b"\r\n", b"\n"))
    return h.hexdigest()


def read_suite(path: str | Path | None = None) -> Suite:
    """Read and check a suite file (schema, every base file exists; nothing is built here).

    Raises:
        ScenarioError: one line naming the file, the key path and the reason.
    """
    path = Path(path) if path is not None else default_suite()
    file = str(path)
    data, _ = read_yaml(path)
    if not isinstance(data, dict):
        raise ScenarioError(file, "", "the file must hold a mapping of suite keys")
    try:
        config = SuiteConfig.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"])
        msg = str(err["msg"]).removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        raise ScenarioError(file, loc, msg) from None
    bases = {}
    for tid, task in config.tasks.items():
        base = (path.parent / task.base).resolve()
        if not base.is_file():
            raise ScenarioError(file, f"tasks.{tid}.base", f"no such scenario file: {base}")
        bases[tid] = base
    return Suite(path, config, bases, suite_digest(config, bases))
