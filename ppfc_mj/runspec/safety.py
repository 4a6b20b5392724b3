"""``safety_filter`` and ``obstacles`` -> the filter's parameters and the obstacles, checked."""

from __future__ import annotations

import math

import numpy as np

from ppfc_mj.control.safety import SafetyParams
from ppfc_mj.control.safety.rules import actuation_lag, brake_rule, gamma_rule, lag_margin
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
    """The filter's parameters (``None`` for ``safety_filter.kind: none``): each key the file
    does not set from its rule (:mod:`ppfc_mj.control.safety.rules`). Where a drone's rotors
    are limited its braking acceleration must be one it can produce upwards, below
    ``4 thrust_max / m - g``."""
    f = s.safety_filter
    if f.kind == "none":
        return None
    g, c = s.physics.gravity, s.controller
    total = np.array([math.inf if p.thrust_max is None else 4.0 * p.thrust_max for p in platforms])
    brake = np.array([
        brake_rule(p.mass, g, p.thrust_min, p.thrust_max, c.max_tilt_deg, c.min_vertical_thrust)
        if f.brake is None else f.brake for p in platforms
    ])  # fmt: skip
    for i, p in enumerate(platforms):
        up = total[i] / p.mass - g
        if f.brake is not None and f.brake >= up:
            raise ScenarioError(
                s.source_file, "safety_filter.brake",
                f"{f.brake:g} m/s^2 is more than drone{i} can brake upwards with its rotors "
                f"(4 thrust_max / m - g = {up:.3g} m/s^2)",
            )  # fmt: skip
    cf = c.command_filter
    lag = max(actuation_lag(cf.natural_frequency, cf.damping, p.motor_time_constant)
              for p in platforms)  # fmt: skip
    pair, alone = 2.0 * float(brake.max()), float(brake.max())  # A of a pair, of an obstacle
    packed = np.array([ob.packed() for ob in obstacles], dtype=float).reshape(-1, 6)
    return SafetyParams(
        gamma=gamma_rule(pair, lag) if f.gamma is None else f.gamma,
        distance=s.safety.distance + lag_margin(pair, lag) if f.distance is None else f.distance,
        obstacle_distance=(s.safety.obstacle_clearance + lag_margin(alone, lag)
                           if f.obstacle_distance is None else f.obstacle_distance),
        range=f.range, max_neighbours=f.max_neighbours, floor=f.floor,
        actuator_limits=f.actuator_limits, brake=brake, thrust_max=total, obstacles=packed,
    )  # fmt: skip
