"""What a video draws over MuJoCo's scene: the reference path, the closest pair's safety spheres
and the drones' trails, as decoration geoms added to the ``mjvScene`` after ``update_scene``."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from ppfc_mj.record.flight import Flight
from ppfc_mj.record.layout import NEAR_FACTOR
from ppfc_mj.record.style import MARGIN_COLORS, REFERENCE_COLOR, drone_color

__all__ = ["Overlay", "closest_pair"]

PATH_SEGMENTS = 400  # the reference path: at most about this many segments
TRAIL_SEGMENTS = 40  # each drone's trail: at most this many segments
LINE_PX = 2.0  # line width, pixels
SPHERE_ALPHA = 0.35  # opacity of the closest pair's safety spheres
_EYE = np.eye(3).reshape(-1)


def closest_pair(position: np.ndarray) -> tuple[int, int, float] | None:
    """The closest drones ``(i, j, distance m)`` of ``position`` ``(n, 3)``, ``i < j``; ``None``
    below two drones (pairs with a NaN position are skipped)."""
    n = len(position)
    if n < 2:
        return None
    diff = position[:, None, :] - position[None, :, :]
    d = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
    d[np.tril_indices(n)] = np.inf
    d = np.where(np.isfinite(d), d, np.inf)
    k = int(np.argmin(d))
    i, j = divmod(k, n)
    return (i, j, float(d[i, j])) if np.isfinite(d[i, j]) else None


def _rgba(color: Any, alpha: float | None = None) -> np.ndarray:
    c = np.asarray(color, dtype=np.float32) / 255.0
    a = c[3] if c.size == 4 else 1.0
    return np.array([*c[:3], a if alpha is None else alpha], dtype=np.float32)


class Overlay:
    """The decoration of one video: made once per flight, drawn once per frame."""

    def __init__(self, flight: Flight, trail_s: float) -> None:
        self.flight, self.trail_s = flight, trail_s
        ref = flight.reference[np.all(np.isfinite(flight.reference), axis=1)]
        step = max(1, -(-len(ref) // PATH_SEGMENTS))
        self.path = ref[::step] if len(ref) else ref
        self.path_rgba = _rgba(REFERENCE_COLOR)
        self.sphere_rgba = [_rgba(c, SPHERE_ALPHA) for c in MARGIN_COLORS]
        self.trail_rgba = [_rgba(drone_color(i)) for i in range(flight.n_drones)]

    def draw(self, scn: Any, t: float, position: np.ndarray) -> None:
        """Add the frame's decoration at time ``t`` (s), drones at ``position`` ``(n, 3)``."""
        for a, b in zip(self.path[:-1], self.path[1:], strict=True):
            self._line(scn, a, b, self.path_rgba)
        if self.trail_s > 0:
            self._trails(scn, t)
        pair = closest_pair(position)
        if pair is not None:
            i, j, dist = pair
            d = self.flight.safety_distance
            level = int(dist < NEAR_FACTOR * d) + int(dist < d)
            for k in (i, j):
                self._sphere(scn, position[k], d / 2, self.sphere_rgba[level])

    def _trails(self, scn: Any, t: float) -> None:
        ft = self.flight.t
        lo, hi = np.searchsorted(ft, [t - self.trail_s, t], side="right")
        if hi - lo < 2:
            return
        step = max(1, -(-(hi - lo) // TRAIL_SEGMENTS))
        idx = np.unique(np.append(np.arange(lo, hi, step), hi - 1))
        pts = self.flight.position[idx]  # (k, n, 3)
        for i in range(self.flight.n_drones):
            for a, b in zip(pts[:-1, i], pts[1:, i], strict=True):
                if np.all(np.isfinite(a)) and np.all(np.isfinite(b)):
                    self._line(scn, a, b, self.trail_rgba[i])

    @staticmethod
    def _next(scn: Any) -> Any:
        if scn.ngeom >= scn.maxgeom:
            return None
        geom = scn.geoms[scn.ngeom]
        scn.ngeom += 1
        return geom

    def _line(self, scn: Any, a: np.ndarray, b: np.ndarray, rgba: np.ndarray) -> None:
        geom = self._next(scn)
        if geom is None:
            return
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), _EYE, rgba)
        a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE, LINE_PX, a, b)

    def _sphere(self, scn: Any, at: np.ndarray, radius: float, rgba: np.ndarray) -> None:
        geom = self._next(scn)
        if geom is None:
            return
        size = np.array([radius, radius, radius])
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_SPHERE, size,
                            np.asarray(at, dtype=np.float64), _EYE, rgba)  # fmt: skip
