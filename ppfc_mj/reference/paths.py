"""The leader paths, vectorized over time, with analytic derivatives."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ppfc_mj.reference.base import path_kind

__all__ = ["Helix", "Hover", "StraightLine", "Waypoints"]

_Triple = tuple[np.ndarray, np.ndarray, np.ndarray]


def _still(points: np.ndarray) -> _Triple:
    zeros = np.zeros_like(points)
    return points, zeros, zeros.copy()


@path_kind("helix")
@dataclass(frozen=True)
class Helix:
    """Paper: ``X_Ld = [R sin(w t + phase), R cos(w t + phase), climb t] + centre``."""

    radius: float = 2.0
    angular_rate: float = 1.0  # rad/s
    climb_rate: float = 1.0  # m/s
    phase: float = 0.0  # rad
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __call__(self, t: np.ndarray) -> _Triple:
        a, w = self.radius, self.angular_rate
        th = w * t + self.phase
        s, c = np.sin(th), np.cos(th)
        pos = np.stack([a * s, a * c, self.climb_rate * t], axis=1) + np.asarray(self.center)
        vel = np.stack([a * w * c, -a * w * s, np.full_like(t, self.climb_rate)], axis=1)
        acc = np.stack([-a * w * w * s, -a * w * w * c, np.zeros_like(t)], axis=1)
        return pos, vel, acc


@path_kind("hover")
@dataclass(frozen=True)
class Hover:
    """A fixed point."""

    position: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def __call__(self, t: np.ndarray) -> _Triple:
        return _still(np.broadcast_to(np.asarray(self.position, dtype=float), (t.size, 3)).copy())


@path_kind("line")
@dataclass(frozen=True)
class StraightLine:
    """``X_Ld = start + velocity t``."""

    start: tuple[float, float, float] = (0.0, 0.0, 1.0)
    velocity: tuple[float, float, float] = (0.5, 0.0, 0.0)

    def __call__(self, t: np.ndarray) -> _Triple:
        v = np.asarray(self.velocity, dtype=float)
        pos = np.asarray(self.start, dtype=float) + v * t[:, None]
        return pos, np.broadcast_to(v, pos.shape).copy(), np.zeros_like(pos)


@path_kind("waypoints")
@dataclass(frozen=True)
class Waypoints:
    """Minimum-jerk (quintic) segments through ``points`` reached at ``times``, at rest at each.

    Before ``times[0]`` the reference waits at the first point; after the last, at the last.
    """

    points: tuple[tuple[float, float, float], ...]
    times: tuple[float, ...]

    def __call__(self, t: np.ndarray) -> _Triple:
        pts = np.asarray(self.points, dtype=float)
        ts = np.asarray(self.times, dtype=float)
        k = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(ts) - 2)
        duration = ts[k + 1] - ts[k]
        s = np.clip((t - ts[k]) / duration, 0.0, 1.0)[:, None]
        moving = ((t > ts[0]) & (t < ts[-1]))[:, None]
        delta = pts[k + 1] - pts[k]
        d = duration[:, None]
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5
        blend_d = (30 * s**2 - 60 * s**3 + 30 * s**4) / d
        blend_dd = (60 * s - 180 * s**2 + 120 * s**3) / d**2
        pos = np.where(
            moving, pts[k] + blend * delta, np.where(t[:, None] <= ts[0], pts[0], pts[-1])
        )
        return pos, np.where(moving, blend_d * delta, 0.0), np.where(moving, blend_dd * delta, 0.0)
