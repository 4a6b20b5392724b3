"""``safety_filter`` and ``obstacles`` -> the filter's parameters and the obstacles, checked."""

from __future__ import annotations

import math

import numpy as np

from ppfc_mj.control.safety import SafetyParams
from ppfc_mj.errors import ScenarioError
from ppfc_mj.scenario import Scenario
from ppfc_mj.world.obstacles import Obstacle, clearance
from ppfc_mj.world.platform import Platform

__all__ = ["obstacles_of", "safety_params"]


def obstacles_of(s: Scenario) -> tuple[Obstacle, ...]:
    """The scenario's obstacles; none may hold a drone's initial position."""
    out = tuple(Obstacle(o.kind, o.center, o.radius, o.height or 0.0) for o in s.obstacles)
    start = np.array([d.position for d in s.drones], dtype=float)
    for k, ob in enumerate(out):
        inside = np.flatnonzero(clearance(start, ob) <= 0.0)
        if inside.size:
            raise ScenarioError(s.source_file, f"obstacles[{k}]",
                                f"holds the initial position of drone{int(inside[0])}")  # fmt: skip
    return out


def safety_params(
    s: Scenario, platforms: tuple[Platform, ...], obstacles: tuple[Obstacle, ...]
) -> SafetyParams | None:
    """The filter's parameters (``None`` for ``safety_filter.kind: none``). Where a drone's
    rotors are limited its braking acceleration must be one it can produce upwards, below
    ``4 thrust_max / m - g``."""
    f = s.safety_filter
    if f.kind == "none":
        return None
    g = s.physics.gravity
    total = np.array([math.inf if p.thrust_max is None else 4.0 * p.thrust_max for p in platforms])
    for i, p in enumerate(platforms):
        up = total[i] / p.mass - g
        if f.brake >= up:
            raise ScenarioError(
                s.source_file, "safety_filter.brake",
                f"{f.brake:g} m/s^2 is more than drone{i} can brake upwards with its rotors "
                f"(4 thrust_max / m - g = {up:.3g} m/s^2)",
            )  # fmt: skip
    packed = np.array([ob.packed() for ob in obstacles], dtype=float).reshape(-1, 6)
    return SafetyParams(
        gamma=f.gamma, distance=f.distance, obstacle_distance=f.obstacle_distance, range=f.range,
        max_neighbours=f.max_neighbours, floor=f.floor, actuator_limits=f.actuator_limits,
        brake=np.full(len(platforms), f.brake), thrust_max=total, obstacles=packed,
    )  # fmt: skip
