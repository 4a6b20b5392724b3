"""What a video of a run needs: its logged poses, read from the result or from its recording.

The poses are in the result (``position``, ``quat_wxyz`` at the logging rate) and in the
recording (``/world/drone{i}``'s ``Transform3D`` on ``sim_time``, quaternions xyzw there): a
video never simulates a run again. :func:`flight_from_result` reads the first,
:func:`flight_from_recording` the second (with ``rerun.chunk.RrdReader``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa

from ppfc_mj.errors import PpfcError
from ppfc_mj.record.layout import TIMELINE
from ppfc_mj.sim.result import RunResult

__all__ = ["Flight", "FlightError", "flight_from_result", "flight_from_recording"]


class FlightError(PpfcError):
    """A recording holds no poses a video could be made of."""


@dataclass(frozen=True)
class Flight:
    """A run's poses at the logging rate.

    Attributes:
        t: ``(T,)`` s, the logged samples' times; position: ``(T, n, 3)`` m, world frame;
        quat_wxyz: ``(T, n, 4)`` the bodies' orientations (MuJoCo's order); reference:
        ``(T, 3)`` m, the leader's reference ``X_Ld`` (NaN where unknown); safety_distance:
        ``d``, m (two drones touch their safety spheres of radius ``d / 2`` at distance ``d``).
    """

    t: np.ndarray
    position: np.ndarray
    quat_wxyz: np.ndarray
    reference: np.ndarray
    safety_distance: float

    @property
    def n_drones(self) -> int:
        return int(self.position.shape[1])

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    def at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions ``(F, n, 3)`` (linear interpolation) and unit quaternions ``(F, n, 4)``
        (normalised linear interpolation, on the hemisphere of the earlier sample) at
        ``times`` (s), within the logged span."""
        t = self.t
        k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, max(len(t) - 2, 0))
        k1 = np.minimum(k + 1, len(t) - 1)
        span = np.where(t[k1] > t[k], t[k1] - t[k], 1.0)
        w = np.clip((times - t[k]) / span, 0.0, 1.0)[:, None, None]
        pos = (1 - w) * self.position[k] + w * self.position[k1]
        q0, q1 = self.quat_wxyz[k], self.quat_wxyz[k1]
        q1 = np.where(np.sum(q0 * q1, axis=-1, keepdims=True) < 0, -q1, q1)
        q = (1 - w) * q0 + w * q1
        norm = np.linalg.norm(q, axis=-1, keepdims=True)
        q = np.where(norm > 0, q / np.where(norm > 0, norm, 1.0), [1.0, 0.0, 0.0, 0.0])
        return pos, q


def flight_from_result(result: RunResult) -> Flight:
    """The poses of a run's result (the rows it logged, also of a partial run)."""
    desired = np.asarray(result.desired_position, dtype=float)
    reference = desired[:, 0] - result.spec.offsets[0] if desired.size else np.zeros((0, 3))
    return Flight(
        t=np.asarray(result.t, dtype=float),
        position=np.asarray(result.position, dtype=float),
        quat_wxyz=np.asarray(result.quat_wxyz, dtype=float),
        reference=reference,
        safety_distance=float(result.scenario.safety.distance),
    )


_DRONE = re.compile(r"^/world/drone(\d+)$")


def flight_from_recording(path: Path, safety_distance: float) -> Flight:
    """The poses in a run's ``recording.rrd``: each ``/world/drone{i}``'s translation and
    quaternion and ``/world/reference`` on ``sim_time``.

    Raises:
        FlightError: the file cannot be read or holds no drone poses.
    """
    from rerun.chunk import RrdReader

    try:
        stream = RrdReader(path).stream()
        chunks = stream.filter(content="/world/**").to_chunks()
    except Exception as exc:  # Rerun raises its own errors for unreadable files
        raise FlightError(f"{path}: cannot read the recording: {exc}") from None
    columns: dict[tuple[str, str], list[tuple[np.ndarray, list]]] = {}
    for chunk in chunks:
        batch = chunk.to_record_batch()
        if TIMELINE not in batch.schema.names:
            continue
        ns = batch.column(TIMELINE).cast(pa.int64()).to_numpy(zero_copy_only=False)
        for name in batch.schema.names:
            component = name.split(":")[-1]
            if component in ("translation", "quaternion", "positions"):
                key = (str(chunk.entity_path), component)
                columns.setdefault(key, []).append((ns, batch.column(name).to_pylist()))
    drones = sorted({int(m.group(1)) for e, _ in columns if (m := _DRONE.match(e))})
    if not drones or drones != list(range(len(drones))):
        raise FlightError(f"{path}: no drone poses (/world/drone{{i}}) on {TIMELINE}")
    t, position = _series(columns[(f"/world/drone{0}", "translation")])
    rows = len(t)
    pos = np.full((rows, len(drones), 3), np.nan)
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (rows, len(drones), 1))
    for i in drones:
        ti, p = _series(columns[(f"/world/drone{i}", "translation")])
        pos[np.searchsorted(t, ti), i] = p
        if (f"/world/drone{i}", "quaternion") in columns:
            tq, q = _series(columns[(f"/world/drone{i}", "quaternion")])
            quat[np.searchsorted(t, tq), i] = q[:, [3, 0, 1, 2]]  # Rerun xyzw -> MuJoCo wxyz
    reference = np.full((rows, 3), np.nan)
    if ("/world/reference", "positions") in columns:
        tr, r = _series(columns[("/world/reference", "positions")])
        reference[np.searchsorted(t, tr)] = r
    return Flight(t * 1e-9, pos, quat, reference, float(safety_distance))


def _series(parts: list[tuple[np.ndarray, list]]) -> tuple[np.ndarray, np.ndarray]:
    """One entity's component on the timeline: ``(times ns, values (rows, k))``, by time."""
    ns = np.concatenate([p[0] for p in parts])
    values = [row[0] for p in parts for row in p[1]]
    order = np.argsort(ns, kind="stable")
    return ns[order].astype(float), np.asarray(values, dtype=float)[order]
