"""``safety_filter`` and ``obstacles`` -> the filter's parameters and the obstacles, checked."""

from __future__ import annotations

import math

import numpy as np

from ppfc_mj.control.safety import SafetyParams
from ppfc_mj.control.safety.rules import (
    BRAKE_FRACTION,
    actuation_lag,
    brake_rule,
    engagement_gap,
    gamma_rule,
    lag_margin,
)
from ppfc_mj.errors import ScenarioError
from ppfc_mj.scenario import Scenario
from ppfc_mj.world.obstacles import Obstacle, clearance
from ppfc_mj.world.platform import Platform

__all__ = ["obstacles_of", "safety_params", "closest_pair"]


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
    gamma = gamma_rule(pair, lag) if f.gamma is None else f.gamma
    distance = _formation_distance(s, platforms, brake, pair, gamma, lag)
    packed = np.array([ob.packed() for ob in obstacles], dtype=float).reshape(-1, 6)
    return SafetyParams(
        gamma=gamma, distance=distance,
        obstacle_distance=(s.safety.obstacle_clearance + lag_margin(alone, lag)
                           if f.obstacle_distance is None else f.obstacle_distance),
        range=f.range, max_neighbours=f.max_neighbours, floor=f.floor,
        actuator_limits=f.actuator_limits, brake=brake, thrust_max=total, obstacles=packed,
    )  # fmt: skip


def closest_pair(points: np.ndarray) -> tuple[float, int, int]:
    """The smallest distance between two of ``points`` ``(n, 3)`` and its pair ``(d, i, j)``
    (``(inf, -1, -1)`` for fewer than two); row by row, memory like ``n``."""
    best = (math.inf, -1, -1)
    for i in range(len(points) - 1):
        dist = np.linalg.norm(points[i + 1 :] - points[i], axis=1)
        k = int(np.argmin(dist))
        if dist[k] < best[0]:
            best = (float(dist[k]), i, i + 1 + k)
    return best


def _formation_distance(s: Scenario, platforms: tuple[Platform, ...], brake: np.ndarray,
                        pair: float, gamma: float, lag: float) -> float:  # fmt: skip
    """``D_s``, compatible with the formation (docs/safety_filter.md, "The formation's room").

    A pair at rest nearer than ``D_s + delta_e`` (:func:`engagement_gap`) has its rows hold back
    commands the drones can fly, so the filter would pull drones out of their slots from the
    start. The rule's ``D_s = safety.distance + 2 A tau^2`` is lowered to ``d_0 - delta_e``
    where the closest start or slot distance ``d_0`` asks for it, down to the line itself; a
    formation with no room for it (or an explicit ``distance`` beyond it) is refused.
    """
    f, c, g = s.safety_filter, s.controller, s.physics.gravity
    authority = max(
        brake_rule(p.mass, g, p.thrust_min, p.thrust_max, c.max_tilt_deg, c.min_vertical_thrust)
        for p in platforms
    ) / BRAKE_FRACTION  # fmt: skip
    share = float(brake.min()) / (float(brake.min()) + float(brake.max()))
    gap = engagement_gap(authority, share, pair, gamma)
    line = s.safety.distance
    wanted = line + lag_margin(pair, lag) if f.distance is None else f.distance
    starts = closest_pair(np.array([d.position for d in s.drones], dtype=float))
    slots = closest_pair(np.array([d.offset for d in s.drones], dtype=float))
    d0, i, j = min(starts, slots)
    if wanted + gap <= d0:
        return wanted
    what = "start" if starts <= slots else "have their slots"
    room = (f"drone{i} and drone{j} {what} {d0:.4g} m apart, and a pair at rest nearer than "
            f"D_s + {gap:.3g} m (the filter's engagement gap for these drones) is held back "
            f"by the filter, which would pull the formation out of its slots")  # fmt: skip
    if f.distance is not None:
        raise ScenarioError(s.source_file, "safety_filter.distance", f"{f.distance:g} m is too "
                            f"large for this formation: {room}; use at most "
                            f"{d0 - gap:.4g} m, or spread the formation")  # fmt: skip
    if d0 - gap <= line:
        raise ScenarioError(s.source_file, "safety_filter", f"no distance fits this formation: "
                            f"{room}, and D_s must stay above safety.distance = {line:g} m "
                            f"(so at least {line + gap:.4g} m apart); spread the formation, or "
                            "fly without the filter")  # fmt: skip
    return d0 - gap
