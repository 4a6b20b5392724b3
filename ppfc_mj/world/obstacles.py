"""Static obstacles (``obstacles``): spheres and vertical cylinders in the arena.

Each obstacle is a collidable, visible geom of the world body, named ``obstacle{k}``: the drones'
hulls collide with it (on the drones' contact bit), the floor does not. The safety filter's
barrier rows use the same geometry (:func:`~ppfc_mj.control.laws.barrier.obstacle_geometry`,
from :meth:`Obstacle.packed`), and the summary reports each obstacle's clearance: the smallest
distance of any drone's centre to its surface (:func:`clearance`), and every contact
(:func:`obstacle_contacts`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["KINDS", "Obstacle", "add_obstacles", "obstacle_geoms", "obstacle_contacts", "clearance"]

_RGBA = (0.85, 0.45, 0.2, 0.85)
KINDS = ("sphere", "cylinder")
"""Obstacle kinds; the index is the kind's code in :meth:`Obstacle.packed` (the safety filter's
``SPHERE``, ``CYLINDER`` of :mod:`ppfc_mj.control.laws.barrier`)."""


@dataclass(frozen=True)
class Obstacle:
    """One obstacle: ``kind`` ``sphere`` or ``cylinder`` (vertical axis), its ``center``
    (world, m; a cylinder's is the middle of its axis), ``radius`` and a cylinder's full
    ``height`` (m; 0 for a sphere)."""

    kind: str
    center: tuple[float, float, float]
    radius: float
    height: float = 0.0

    def packed(self) -> list[float]:
        """``[kind, cx, cy, cz, radius, half_height]``, the filter's obstacle row."""
        return [float(KINDS.index(self.kind)), *self.center, self.radius, self.height / 2.0]


def add_obstacles(spec: mujoco.MjSpec, obstacles: tuple[Obstacle, ...], drone_bit: int) -> None:
    """Add every obstacle to ``spec``'s world body as a geom colliding on ``drone_bit``."""
    for k, ob in enumerate(obstacles):
        geom = spec.worldbody.add_geom()
        geom.name = f"obstacle{k}"
        geom.pos = list(ob.center)
        if ob.kind == "sphere":
            geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
            geom.size = [ob.radius, 0.0, 0.0]
        else:
            geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER
            geom.size = [ob.radius, ob.height / 2.0, 0.0]
        geom.contype, geom.conaffinity = drone_bit, drone_bit
        geom.rgba = list(_RGBA)


def obstacle_geoms(model: mujoco.MjModel, count: int) -> np.ndarray:
    """``(ngeom,)``: the obstacle index of each geom of ``model``, -1 for the others."""
    out = np.full(model.ngeom, -1, dtype=np.intp)
    for k in range(count):
        out[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"obstacle{k}")] = k
    return out


def obstacle_contacts(data: mujoco.MjData, geom_drone: np.ndarray, geom_obstacle: np.ndarray):
    """``(k, 2)`` sorted unique ``(drone, obstacle)`` pairs touching now."""
    ncon = data.ncon
    if ncon == 0:
        return np.zeros((0, 2), dtype=np.intp)
    geoms = data.contact.geom[:ncon]
    drones, obstacles = geom_drone[geoms], geom_obstacle[geoms]
    pairs = np.concatenate([
        np.stack([drones[:, 0], obstacles[:, 1]], axis=1),
        np.stack([drones[:, 1], obstacles[:, 0]], axis=1),
    ])  # fmt: skip
    pairs = pairs[(pairs >= 0).all(axis=1)]
    return np.unique(pairs, axis=0) if len(pairs) else np.zeros((0, 2), dtype=np.intp)


def clearance(position: np.ndarray, ob: Obstacle) -> np.ndarray:
    """Distance of each centre ``position[..., 3]`` to the surface of ``ob`` (m; 0 inside)."""
    c = np.asarray(ob.center, dtype=float)
    d = position - c
    if ob.kind == "sphere":
        return np.maximum(np.linalg.norm(d, axis=-1) - ob.radius, 0.0)
    out = np.maximum(np.hypot(d[..., 0], d[..., 1]) - ob.radius, 0.0)
    dz = np.maximum(np.abs(d[..., 2]) - ob.height / 2.0, 0.0)
    return np.hypot(out, dz)
