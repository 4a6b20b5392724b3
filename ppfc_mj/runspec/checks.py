"""Cross-field checks of a scenario that the schema alone cannot make."""

from __future__ import annotations

import math

import numpy as np

from ppfc_mj.control.laws.command_filter import stability_limit
from ppfc_mj.control.topology import Topology
from ppfc_mj.errors import ScenarioError
from ppfc_mj.reference import Reference
from ppfc_mj.reference.heading import MIN_SPEED, horizontal_speed, slots
from ppfc_mj.scenario import Bound, Scenario
from ppfc_mj.world.platform import HULL_HALF_HEIGHT_M, Platform

__all__ = [
    "check_rates",
    "check_communication",
    "check_reference",
    "check_expectations",
    "check_heading",
    "check_initial_spacing",
    "initial_formation_error",
]


def _err(s: Scenario, key: str, reason: str) -> ScenarioError:
    return ScenarioError(s.source_file, key, reason)


def check_rates(s: Scenario) -> None:
    """Control and logging rates divide the physics rate; the command filter is stable."""
    ph = s.physics
    for key, rate in (("physics.control_rate", ph.control_rate), ("logging.rate", s.logging.rate)):
        ratio = 1.0 / (ph.timestep * rate)
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise _err(
                s, key,
                f"{rate} Hz is not the physics rate {1 / ph.timestep:g} Hz "
                "divided by a whole number",
            )  # fmt: skip
    cf = s.controller.command_filter
    wn_dt = cf.natural_frequency / ph.control_rate
    limit = stability_limit(cf.damping)
    if wn_dt >= limit:
        raise _err(
            s, "controller.command_filter.natural_frequency",
            f"natural_frequency / control_rate = {wn_dt:.3g} must be < {limit:.3g} "
            "for a stable filter",
        )  # fmt: skip


def check_communication(s: Scenario) -> tuple[str, int, int]:
    """``controller.coupling`` resolved (``null``: ``distributed`` with a ``communication``
    block, else ``inverse``) and the channel's delay and message period in control steps:
    ``(coupling, k, every)``. The delay is a whole number of control periods (within 1e-9 s),
    the rate divides the control rate, and inverse coupling does not fly over a channel."""
    comm, control_rate = s.communication, s.physics.control_rate
    given = s.controller.coupling
    if comm is None:
        return given or "inverse", 0, 1
    if given == "inverse":
        raise _err(
            s, "controller.coupling",
            "inverse needs every drone's current state at once (H^-1) and cannot fly over the "
            "communication channel: remove the key or set it to distributed",
        )  # fmt: skip
    period = 1.0 / control_rate
    k = round(comm.delay / period)
    if abs(comm.delay - k * period) > 1e-9:
        low = math.floor(comm.delay / period)
        raise _err(
            s, "communication.delay",
            f"{comm.delay:g} s is not a whole number of control periods ({period:g} s at "
            f"{control_rate:g} Hz); nearest: {low * period:g} s or {(low + 1) * period:g} s",
        )  # fmt: skip
    every = 1
    if comm.rate is not None:
        ratio = control_rate / comm.rate
        every = round(ratio)
        if ratio < 1.0 - 1e-9 or abs(ratio - every) > 1e-6:
            low, high = max(1, math.floor(ratio)), max(1, math.ceil(ratio))
            near = sorted({control_rate / high, control_rate / low}, reverse=True)
            raise _err(
                s, "communication.rate",
                f"{comm.rate:g} Hz does not divide the control rate {control_rate:g} Hz "
                f"(control_rate / a whole number); nearest: "
                + " or ".join(f"{r:g} Hz" for r in near),
            )  # fmt: skip
    return "distributed", int(k), int(every)


def check_reference(s: Scenario) -> None:
    """Waypoint times: one per point, strictly increasing."""
    path = s.reference.path
    if path.kind == "waypoints":
        if len(path.times) != len(path.points):
            raise _err(
                s, "reference.path.times",
                f"has {len(path.times)} entries for {len(path.points)} points",
            )  # fmt: skip
        if any(b <= a for a, b in zip(path.times, path.times[1:], strict=False)):
            raise _err(s, "reference.path.times", "must be strictly increasing")


def check_expectations(s: Scenario) -> None:
    """A bound's ``min`` is not above its ``max`` (names and types are schema checks)."""
    for name, value in s.expect.items():
        if not isinstance(value, Bound) or None in (value.min, value.max):
            continue
        if value.min > value.max:
            raise _err(s, f"expect.{name}", f"min ({value.min}) is above max ({value.max})")


def check_heading(s: Scenario, ref: Reference, chunk: int = 1 << 16) -> None:
    """``reference.formation_heading: path``: the path moves horizontally at ``MIN_SPEED`` or
    faster at every physics step of the run (else its heading is undefined there)."""
    n_steps, dt = int(round(s.duration / s.physics.timestep)), s.physics.timestep
    for first in range(0, n_steps + 1, chunk):
        t = np.arange(first, min(first + chunk, n_steps + 1)) * dt
        speed = horizontal_speed(ref.path(t)[1])
        slow = np.flatnonzero(speed < MIN_SPEED)
        if slow.size:
            k = int(slow[0])
            raise _err(
                s, "reference.formation_heading",
                f"'path' needs the reference to move: its horizontal speed is {speed[k]:.3g} m/s "
                f"at t = {t[k]:g} s, below {MIN_SPEED:g} m/s (use formation_heading: fixed)",
            )  # fmt: skip


def initial_formation_error(
    s: Scenario, topology: Topology, ref: Reference, offsets: np.ndarray
) -> np.ndarray:
    """``E(0) = H (X(0) - X_d(0))``, ``(n, 3)``, the slots ``X_d(0)`` turned by the heading at
    ``t = 0`` where the formation turns with the path."""
    x0 = np.array([d.position for d in s.drones], dtype=float)
    return topology.formation_error(x0 - slots(ref.row(0.0), offsets)[0])


def check_initial_spacing(s: Scenario, platforms: tuple[Platform, ...]) -> None:
    """No two drones start closer than ``safety.distance`` or with overlapping hulls, unless
    ``safety.allow_close_start`` says the scenario means it.

    Hulls are compared as upright cylinders that bound each tilted hull: radius
    ``r cos(tilt) + h sin(tilt)``, half height ``r sin(tilt) + h cos(tilt)`` (``r`` the collision
    radius, ``h`` the hull's half height, ``tilt`` the angle between the body z axis and the
    world's). Exact for level drones; for tilted ones it may refuse a start whose hulls just miss.
    The closest offending pair is named.
    """
    if s.safety.allow_close_start or s.n_drones < 2:
        return
    pos = np.array([d.position for d in s.drones], dtype=float)
    att = np.radians(np.array([d.attitude_deg for d in s.drones], dtype=float))
    tilt = np.arccos(np.clip(np.cos(att[:, 0]) * np.cos(att[:, 1]), -1.0, 1.0))
    r = np.array([p.collision_radius for p in platforms])
    radius = r * np.cos(tilt) + HULL_HALF_HEIGHT_M * np.sin(tilt)
    half = r * np.sin(tilt) + HULL_HALF_HEIGHT_M * np.cos(tilt)
    d_safe = s.safety.distance
    hint = "(set safety.allow_close_start: true if the scenario means it)"
    for i in range(s.n_drones - 1):  # row by row: memory like n, not n^2
        diff = pos[i + 1 :] - pos[i]
        dist = np.linalg.norm(diff, axis=1)
        flat = np.hypot(diff[:, 0], diff[:, 1])
        overlap = (flat < radius[i] + radius[i + 1 :]) & (
            np.abs(diff[:, 2]) < half[i] + half[i + 1 :]
        )
        close = (dist < d_safe) | overlap
        if not close.any():
            continue
        j = i + 1 + int(np.argmin(np.where(close, dist, np.inf)))
        what = (
            "their hulls overlap"
            if overlap[j - i - 1]
            else f"closer than safety.distance = {d_safe:g} m"
        )
        raise _err(
            s, f"drones[{j}].position",
            f"drone{i} and drone{j} start {dist[j - i - 1]:.3f} m apart: {what} {hint}",
        )  # fmt: skip
