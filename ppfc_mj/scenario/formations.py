"""Formation generator: grid or V layouts of any size, with chain or nearest-neighbour graphs.

A scenario may give ``formation: {kind, count, spacing, topology}`` instead of ``drones`` and
``topology``; :func:`expand` turns it into both when the file is loaded (``docs/scenarios.md``,
"formation"). Drone 0 is the leader, pinned to the reference, at offset ``h_0 = 0``; every drone
starts on its slot, ``X_i(0) = X_Ld(0) + h_i`` (plus an optional seeded jitter), so ``E(0) = 0``.

Layouts (offsets in the world frame, z = 0; ``S`` the spacing between neighbours):

- ``grid``: ``ceil(sqrt(count))`` columns, filled row by row behind the leader:
  drone ``i`` in row ``r = i // cols`` and column ``c = i % cols`` sits at ``(-r S, -c S, 0)``.
- ``v``: the leader at the apex, odd drones on the left wing and even drones on the right one:
  the ``k``-th drone of a wing sits at ``(-k S cos a, +-k S sin a, 0)`` (``a`` the half-angle).

Topologies (``receiver <- sender`` means the receiver hears the sender):

- ``chain``: information flows outward along lines. Grid: ``(r, c) <- (r, c - 1)`` and
  ``(r, 0) <- (r - 1, 0)`` (a comb); V: each wing drone hears the one ahead of it on its wing.
  Errors add up along a chain (``H^-1`` grows with its depth).
- ``nearest``: every drone and its nearest neighbours hear each other (both ways). Grid: the
  4-neighbourhood; V: consecutive drones of a wing, and the leader with each wing's first drone.

The slots are ``S`` apart (grid) or at least ``S`` apart (V, for ``a >= 30`` degrees); with the
paper's drones (touching at 0.25 m) a spacing of 0.6 m or more leaves room for tracking errors.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["KINDS", "TOPOLOGIES", "offsets", "edges", "generate", "expand"]

KINDS = ("grid", "v")
TOPOLOGIES = ("chain", "nearest")


def _grid_cols(count: int) -> int:
    return max(1, math.ceil(math.sqrt(count)))


def offsets(kind: str, count: int, spacing: float, v_angle_deg: float = 45.0) -> np.ndarray:
    """``(count, 3)`` formation offsets ``h_i``, m; ``h_0 = 0`` (the leader)."""
    out = np.zeros((count, 3))
    if kind == "grid":
        cols = _grid_cols(count)
        i = np.arange(count)
        out[:, 0] = -(i // cols) * spacing
        out[:, 1] = -(i % cols) * spacing
    elif kind == "v":
        a = math.radians(v_angle_deg)
        for i in range(1, count):
            k = (i + 1) // 2
            side = 1.0 if i % 2 else -1.0
            out[i, 0] = -k * spacing * math.cos(a)
            out[i, 1] = side * k * spacing * math.sin(a)
    else:
        raise ValueError(f"unknown formation kind '{kind}'; known: {list(KINDS)}")
    return out


def edges(kind: str, count: int, topology: str) -> list[tuple[int, int]]:
    """Directed edges ``(receiver, sender)``; ``nearest`` lists both directions."""
    if topology not in TOPOLOGIES:
        raise ValueError(f"unknown formation topology '{topology}'; known: {list(TOPOLOGIES)}")
    pairs: list[tuple[int, int]] = []  # (receiver, sender) along the lines, outward
    if kind == "grid":
        cols = _grid_cols(count)
        for i in range(1, count):
            r, c = divmod(i, cols)
            pairs.append((i, i - 1) if c > 0 else (i, (r - 1) * cols))
            if topology == "nearest" and r > 0 and c > 0:
                pairs.append((i, i - cols))  # the drone ahead, besides the one beside
    elif kind == "v":
        pairs = [(i, max(0, i - 2)) for i in range(1, count)]
    else:
        raise ValueError(f"unknown formation kind '{kind}'; known: {list(KINDS)}")
    if topology == "chain":
        return pairs
    both = pairs + [(j, i) for i, j in pairs]
    return sorted(set(both))


def generate(
    kind: str,
    count: int,
    spacing: float,
    topology: str,
    start: tuple[float, float, float],
    *,
    v_angle_deg: float = 45.0,
    jitter: float = 0.0,
    seed: int = 0,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """``drones`` and ``topology`` entries of a scenario for this formation.

    Args:
        kind, count, spacing, topology: see the module docstring.
        start: the reference's position at ``t = 0`` (where the leader starts), m.
        v_angle_deg: half-angle of a V, degrees.
        jitter: each drone starts up to ``jitter`` m (uniform, per axis) off its slot.
        seed: seeds the jitter.
    """
    h = offsets(kind, count, spacing, v_angle_deg)
    x0 = np.asarray(start, dtype=float) + h
    if jitter > 0:
        x0 = x0 + np.random.default_rng(seed).uniform(-jitter, jitter, size=x0.shape)
    drones = [
        {"position": [float(v) for v in x0[i]], "offset": [float(v) for v in h[i]]}
        for i in range(count)
    ]
    topo = {
        "pinning": [1.0] + [0.0] * (count - 1),
        "edges": [{"receiver": i, "sender": j} for i, j in edges(kind, count, topology)],
    }
    return drones, topo


def expand(
    data: dict[str, Any], formation: Any, start: tuple[float, float, float], seed: int
) -> dict:
    """Scenario mapping ``data`` with ``drones`` and ``topology`` generated from ``formation``.

    Args:
        data: the raw scenario mapping (not modified).
        formation: the validated ``formation`` block (``scenario.FormationConfig``).
        start: the reference's position at ``t = 0``.
        seed: the scenario's validated seed (for the jitter).
    """
    drones, topo = generate(
        formation.kind,
        formation.count,
        formation.spacing,
        formation.topology,
        start,
        v_angle_deg=formation.v_angle_deg,
        jitter=formation.jitter,
        seed=seed,
    )
    return {**data, "drones": drones, "topology": topo}
