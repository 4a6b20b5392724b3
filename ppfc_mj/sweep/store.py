"""A sweep's rows on disk: one Parquet shard per finished batch of rows, merged into
``runs.parquet``; ``--resume`` skips the rows already there.

``DIR/manifest.json`` names the sweep (its fingerprint: the sweep file's keys and the base
scenario as it runs); ``DIR/shards/part-*.parquet`` are written as rows finish (a temporary name
renamed when complete, so a crash loses only the runs in flight); :meth:`Store.merge` writes
``DIR/runs.parquet`` (sorted by sample, then controller; its metadata says whether the sweep
completed and, if not, why it stopped) and removes the shards it holds.

Lost runs (:func:`ppfc_mj.sweep.runner.is_lost`: the infrastructure could not fly them) are never
rows: :meth:`Store.add` keeps them apart (:attr:`Store.lost`), a later real row of the same run
replaces them, :meth:`Store.finished` does not count them (``--resume`` flies them again; so too
the ``worker_died`` rows of older versions, which :meth:`Store.merge` drops). A write that fails
(a full disk, a folder gone) raises :class:`~ppfc_mj.outputs.OutputError` and leaves no partial
shard: only complete, renamed shards are ever read back.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from ppfc_mj.outputs import OutputError, write_json_atomic
from ppfc_mj.sweep.runner import HEAD, METRICS, is_lost
from ppfc_mj.sweep.spec import Sweep, ValueColumn

__all__ = ["Store", "arrow_schema", "flatten", "SWEEP_FILES", "RUNS_FILE", "META_KEY"]

RUNS_FILE = "runs.parquet"
MANIFEST = "manifest.json"
SHARDS = "shards"
META_KEY = b"ppfc_mj.sweep"
SWEEP_FILES = (RUNS_FILE, MANIFEST, SHARDS, "sweep.json", "sweep.png", "sweep.html")
"""What marks a folder as holding a sweep (``worst_*.yaml`` too)."""
_TYPES = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "string": pa.string()}


def arrow_schema(sweep: Sweep) -> pa.Schema:
    """sample, controller, seed, the sampled values, status, verdict, message, attempts, metrics."""
    fields = [pa.field("sample", pa.int64()), pa.field("controller", pa.string()),
              pa.field("seed", pa.int64())]  # fmt: skip
    fields += [pa.field(c.name, _TYPES[c.kind]) for c in sweep.columns]
    fields += [pa.field(name, _TYPES[kind]) for name, kind in (*HEAD, *METRICS)]
    return pa.schema(fields)


def _cell(value: Any, column: ValueColumn) -> Any:
    if column.index is not None:
        value = value[column.index] if isinstance(value, list | tuple) else None
    if column.kind == "float":
        return float(value) if isinstance(value, int | float) and not isinstance(value, bool) \
            else None  # fmt: skip
    if column.kind == "bool":
        return value if isinstance(value, bool) else None
    return value if isinstance(value, str) else json.dumps(value)


def flatten(row: dict[str, Any], sweep: Sweep) -> dict[str, Any]:
    """A runner row as a record of :func:`arrow_schema` (the values in their columns)."""
    values = row.get("values", {})
    out = {k: v for k, v in row.items() if k != "values"}
    for c in sweep.columns:
        out[c.name] = _cell(values.get(c.key), c)
    return out


class Store:
    """The rows of one sweep in ``out`` (see the module docstring)."""

    def __init__(self, out: Path, sweep: Sweep, *, resume: bool = False, force: bool = False):
        self.out, self.sweep = Path(out), sweep
        self.schema = arrow_schema(sweep)
        self.shards = self.out / SHARDS
        self._n = 0
        self.lost: dict[tuple[int, str], dict[str, Any]] = {}  # lost runs, by key, not rows
        self._prepare(resume, force)

    @staticmethod
    def check(out: Path, sweep: Sweep, *, resume: bool = False, force: bool = False) -> list[str]:
        """What ``out`` holds of a sweep; raise when it may not be used (touches nothing).

        Raises:
            OutputError: not a folder, another process writing there, another sweep (with
                ``resume``), a sweep without ``resume`` or ``force``.
        """
        from ppfc_mj.outputs import refuse_in_use

        if out.exists() and not out.is_dir():
            raise OutputError(f"{out}: exists and is not a directory")
        refuse_in_use(out)
        held = [n for n in SWEEP_FILES if (out / n).exists()] + sorted(
            p.name for p in out.glob("worst_*.yaml")
        )
        if held and resume:
            manifest = _read_json(out / MANIFEST)
            if manifest.get("fingerprint") != sweep.fingerprint:
                raise OutputError(
                    f"{out}: holds another sweep (or the sweep file or its base scenario "
                    "changed since); choose another --out, or --force to start over"
                )
        elif held and not force:
            raise OutputError(
                f"{out}: already holds a sweep ({', '.join(held)}); --resume continues it, "
                "--force starts over, or choose another --out"
            )
        return held

    def _prepare(self, resume: bool, force: bool) -> None:
        out = self.out
        held = self.check(out, self.sweep, resume=resume, force=force)
        if held and not resume:
            for name in held:
                path = out / name
                shutil.rmtree(path) if path.is_dir() else path.unlink()
        try:
            self.shards.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"{out}: cannot create the output folder: {exc.strerror}") from None
        if not os.access(out, os.W_OK):
            raise OutputError(f"{out}: the output folder is not writable")
        write_json_atomic(out / MANIFEST, {
            "sweep": self.sweep.name, "sweep_file": str(self.sweep.file),
            "fingerprint": self.sweep.fingerprint, "samples": self.sweep.config.samples,
            "controllers": list(self.sweep.controllers),
        })  # fmt: skip

    def _tables(self) -> list[pa.Table]:
        tables = []
        if (self.out / RUNS_FILE).exists():
            tables.append(pq.read_table(self.out / RUNS_FILE))
        tables += [pq.read_table(p) for p in sorted(self.shards.glob("part-*.parquet"))]
        return [t.cast(self.schema) for t in tables]

    def finished(self) -> set[tuple[int, str]]:
        """The (sample, controller) rows already written (runs.parquet and shards)."""
        keys = set()
        for t in self._tables():
            for sample, controller, status, verdict in zip(
                *(t.column(c).to_pylist() for c in ("sample", "controller", "status", "verdict")),
                strict=True,
            ):
                if not is_lost({"status": status, "verdict": verdict}):
                    keys.add((sample, controller))
        return keys

    def add(self, rows: list[dict[str, Any]]) -> None:
        """Write finished rows as one shard, at once; lost runs are kept apart (not rows).

        Raises:
            OutputError: the shard cannot be written (no partial shard is left).
        """
        for r in rows:
            if is_lost(r):
                self.lost[(r["sample"], r["controller"])] = r
        rows = [r for r in rows if not is_lost(r)]
        if not rows:
            return
        for r in rows:
            self.lost.pop((r["sample"], r["controller"]), None)
        table = pa.Table.from_pylist([flatten(r, self.sweep) for r in rows], schema=self.schema)
        self._n += 1
        name = f"part-{time.time_ns():020d}-{os.getpid()}-{self._n:06d}.parquet"
        _write_parquet(table, self.shards / name)

    def merge(self, status: str, note: str = "") -> pa.Table:
        """runs.parquet from every row written (one per key, sorted); the shards it holds are
        removed. ``status``: ``completed`` or ``interrupted``/``failed``, with ``note`` saying
        why it stopped."""
        shards = sorted(self.shards.glob("part-*.parquet"))
        tables = self._tables()
        table = pa.concat_tables(tables) if tables else self.schema.empty_table()
        rows, seen = [], set()
        every = table.to_pylist()
        real = {(r["sample"], r["controller"]) for r in every if not is_lost(r)}
        for r in every:
            if is_lost(r):  # an older version's worker_died row: not a result
                if (r["sample"], r["controller"]) not in real:
                    self.lost.setdefault((r["sample"], r["controller"]), r)
                continue
            if (r["sample"], r["controller"]) not in seen:
                seen.add((r["sample"], r["controller"]))
                rows.append(r)
        order = {c: i for i, c in enumerate(self.sweep.controllers)}
        rows.sort(key=lambda r: (r["sample"], order.get(r["controller"], len(order))))
        expected = self.sweep.config.samples * len(self.sweep.controllers)
        meta = {"status": status, "note": note, "rows": len(rows), "expected_rows": expected,
                "lost_runs": len(self.lost), "fingerprint": self.sweep.fingerprint}  # fmt: skip
        merged = pa.Table.from_pylist(rows, schema=self.schema)
        merged = merged.replace_schema_metadata({META_KEY: json.dumps(meta).encode()})
        _write_parquet(merged, self.out / RUNS_FILE)
        for p in shards:
            p.unlink(missing_ok=True)
        return merged


def _write_parquet(table: pa.Table, path: Path) -> None:
    """``table`` to ``.NAME.tmp`` beside ``path``, renamed over it once complete.

    Raises:
        OutputError: it cannot be written (a full disk, a folder gone); no temporary is left.
    """
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
