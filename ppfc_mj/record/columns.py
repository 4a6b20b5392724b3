"""Rerun component columns of many entities, built in Arrow directly and sent as few record batches.

Rerun's archetype classes convert each component of each ``log`` / ``send_columns`` call in
Python (some with a Python loop per instance, e.g. ``FillMode``), and each call crosses into Rust
on its own. For a recording with hundreds of entities that was most of its write time. Here the
component arrays are made from numpy in their Arrow types (taken from Rerun's own batch classes),
collected per index into one ``pyarrow.RecordBatch`` whose fields name their entity and component
(the ``rerun:*`` field metadata), and ``rerun.chunk.Chunk.from_record_batch`` cuts each batch into
one chunk per entity in a single call. What the file holds is the same as with ``send_columns``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr
from rerun.chunk import Chunk

__all__ = ["ColumnSet", "flat", "per_row", "rgba", "vectors", "strips", "ui_radii", "strings"]

_VEC3 = rr.components.Position3DBatch._ARROW_DATATYPE  # fixed_size_list<float not null>[3]
_VEC4 = rr.components.RotationQuatBatch._ARROW_DATATYPE
_STRIP = rr.components.LineStrip3DBatch._ARROW_DATATYPE  # list<fixed_size_list<...>[3] not null>
_OFFSETS: dict[tuple[int, int], pa.Array] = {}


def _offsets(rows: int, per: int) -> pa.Array:
    """``0, per, 2 per, ..., rows per`` (int32), cached: many columns share the same shape."""
    key = (rows, per)
    if key not in _OFFSETS:
        if len(_OFFSETS) > 64:
            _OFFSETS.clear()
        _OFFSETS[key] = pa.array(np.arange(0, (rows + 1) * per, per, dtype=np.int32))
    return _OFFSETS[key]


def flat(values: Any, dtype: Any) -> pa.Array:
    """A plain Arrow array of ``values`` (any shape, flattened) as ``dtype`` (numpy)."""
    return pa.array(np.ascontiguousarray(values, dtype=dtype).reshape(-1))


def per_row(instances: pa.Array, rows: int) -> pa.ListArray:
    """``instances`` split evenly into ``rows`` lists: one component batch per row."""
    if rows == 0:
        return pa.ListArray.from_arrays(_offsets(0, 0), instances[:0])
    per, rest = divmod(len(instances), rows)
    if rest:
        raise ValueError(f"{len(instances)} instances do not split into {rows} equal rows")
    return pa.ListArray.from_arrays(_offsets(rows, per), instances)


def vectors(values: np.ndarray) -> pa.FixedSizeListArray:
    """``(..., 3)`` or ``(..., 4)`` floats as Rerun vectors (float32): positions, quaternions."""
    values = np.asarray(values)
    dtype = {3: _VEC3, 4: _VEC4}[values.shape[-1]]
    return pa.FixedSizeListArray.from_arrays(flat(values, np.float32), type=dtype)


def strips(points: Sequence[np.ndarray]) -> pa.ListArray:
    """Line strips (each ``(k, 3)``) as one ``LineStrip3D`` array, one instance per strip."""
    lengths = np.array([len(p) for p in points], dtype=np.int32)
    offsets = pa.array(np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32))
    return pa.ListArray.from_arrays(offsets, vectors(np.concatenate(points)), type=_STRIP)


def rgba(colors: Any) -> pa.Array:
    """RGB(A) 0-255 colours ``(..., 3 | 4)`` as Rerun's packed ``0xRRGGBBAA`` (uint32)."""
    c = np.asarray(colors, dtype=np.uint32)
    if c.shape[-1] == 3:
        c = np.concatenate([c, np.full((*c.shape[:-1], 1), 255, dtype=np.uint32)], axis=-1)
    return flat((c[..., 0] << 24) | (c[..., 1] << 16) | (c[..., 2] << 8) | c[..., 3], np.uint32)


def ui_radii(points: Any) -> pa.Array:
    """Radii in UI points (stored negative, as ``rr.Radius.ui_points``), float32."""
    return flat(-np.abs(np.asarray(points, dtype=np.float32)), np.float32)


def strings(values: Iterable[str]) -> pa.Array:
    return pa.array(list(values), type=pa.string())


_FIELDS: dict[str, pa.Field] = {}


def _field(entity: str, descriptor: Any, dtype: pa.DataType) -> pa.Field:
    """The column of ``descriptor`` for ``entity``: named ``ENTITY:COMPONENT``, which is how
    ``Chunk.from_record_batch`` finds the entity of a field without ``rerun:entity_path``
    metadata; the component metadata is shared by every entity with that component."""
    component = descriptor.component
    base = _FIELDS.get(component)
    if base is None or not base.type.equals(dtype):
        metadata = {"rerun:kind": "data", "rerun:component": component}
        if descriptor.component_type:
            metadata["rerun:component_type"] = descriptor.component_type
        if descriptor.archetype:
            metadata["rerun:archetype"] = descriptor.archetype
        base = _FIELDS[component] = pa.field(component, dtype, metadata=metadata)
    path = entity if entity.startswith("/") else "/" + entity
    return base.with_name(f"{path}:{component}")


class ColumnSet:
    """Columns of many entities on one index, or static (``times=None``: one row per entity).

    ``times`` are seconds on a duration timeline, integers on a sequence timeline
    (``sequence=True``), or the Arrow index of another set (``other.index``), shared.
    ``skip``: entities whose columns this set leaves out (added, then dropped).
    """

    def __init__(
        self,
        timeline: str,
        times: Any = None,
        *,
        sequence: bool = False,
        skip: frozenset[str] = frozenset(),
    ) -> None:
        self.timeline, self.skip = timeline, skip
        self.entities: set[str] = set()  # those with a column here
        self.static = times is None
        self.rows = 1 if times is None else len(times)
        self._fields: list[pa.Field] = []
        self._arrays: list[pa.Array] = []
        self.index: pa.Array | None = None
        if times is not None:
            if isinstance(times, pa.Array):
                self.index = times
            elif sequence:
                self.index = pa.array(np.asarray(times, dtype=np.int64), type=pa.int64())
            else:
                ns = np.rint(np.asarray(times, dtype=np.float64) * 1e9).astype(np.int64)
                self.index = pa.array(ns, type=pa.duration("ns"))
            metadata = {"rerun:kind": "index", "rerun:index_name": timeline}
            self._fields.append(pa.field(timeline, self.index.type, metadata=metadata))
            self._arrays.append(self.index)

    def add(self, entity: str, descriptor: Any, column: pa.Array) -> None:
        """One component column: a list array with one component batch per row."""
        if len(column) != self.rows:
            raise ValueError(
                f"{entity}:{descriptor.component}: {len(column)} rows, not {self.rows}"
            )
        if entity in self.skip:
            return
        self.entities.add(entity)
        self._fields.append(_field(entity, descriptor, column.type))
        self._arrays.append(column)

    def add_instances(self, entity: str, descriptor: Any, instances: pa.Array) -> None:
        """``instances`` split evenly over the rows (for a static set: all in its one row)."""
        self.add(entity, descriptor, per_row(instances, self.rows))

    def add_archetype(self, entity: str, archetype: Any) -> None:
        """Every component of a Rerun archetype instance, in the one row of a static set."""
        if not self.static:
            raise ValueError("add_archetype is for static column sets")
        for batch in archetype.as_component_batches():
            self.add_instances(entity, batch.component_descriptor(), batch.as_arrow_array())

    def chunks(self) -> list[Chunk]:
        """One chunk per entity (none if there are no rows or no component columns)."""
        if self.rows == 0 or len(self._fields) == (0 if self.static else 1):
            return []
        batch = pa.RecordBatch.from_arrays(self._arrays, schema=pa.schema(self._fields))
        return Chunk.from_record_batch(batch, index=None if self.static else self.timeline)
