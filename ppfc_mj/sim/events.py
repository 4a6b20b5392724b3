"""Safety events from what a step reports: funnel breaches, contacts, divergence."""

from __future__ import annotations

from enum import IntEnum
from typing import Any

import numpy as np

from ppfc_mj.sim.result import SafetyEvent

__all__ = [
    "breach_events",
    "breach_event",
    "contact_events",
    "contact_event",
    "obstacle_events",
    "fault_event",
    "non_finite_thrust",
    "diverged_end",
    "Code",
    "AXES",
]

AXES = "xyz"


def breach_events(new: np.ndarray, iota: np.ndarray, t: float) -> list[SafetyEvent]:
    """One event per drone and axis whose ``|E|/rho`` newly reached 1 at time ``t``."""
    return [
        breach_event(int(i), int(k), float(abs(iota[i, k])), t)
        for i, k in zip(*np.nonzero(new), strict=True)
    ]


def breach_event(i: int, k: int, ratio: float, t: float) -> SafetyEvent:
    """Drone ``i``'s axis ``k`` breached its funnel at ``t`` with ``|E|/rho = ratio``."""
    detail = f"|E|/rho = {ratio:.3f} for drone{i} axis {AXES[k]}"
    return SafetyEvent("funnel_breach", t, (i,), AXES[k], ratio, detail)


def contact_events(
    pairs: np.ndarray, in_contact: set[tuple[int, int]], t: float
) -> list[SafetyEvent]:
    """One event per drone pair touching at ``t`` for the first time (``in_contact`` updated)."""
    events = []
    for i, j in map(tuple, pairs.tolist()):
        if (i, j) not in in_contact:
            in_contact.add((i, j))
            events.append(contact_event(i, j, t))
    return events


def obstacle_events(pairs: np.ndarray, seen: set[tuple[int, int]], t: float) -> list[SafetyEvent]:
    """One ``obstacle_contact`` event per ``(drone, obstacle)`` pair touching at ``t`` for the
    first time (``seen`` updated); the obstacle's index is the event's value."""
    events = []
    for i, k in map(tuple, pairs.tolist()):
        if (i, k) not in seen:
            seen.add((i, k))
            events.append(SafetyEvent("obstacle_contact", t, (i,), value=float(k),
                                      detail=f"drone{i} touches obstacle{k}"))  # fmt: skip
    return events


def contact_event(i: int, j: int, t: float) -> SafetyEvent:
    """Drones ``i < j`` touch at ``t`` for the first time."""
    return SafetyEvent("contact", t, (i, j), detail=f"drone{i} and drone{j} touch")


def fault_event(fault: Any, t: float) -> SafetyEvent:
    """A rotor fault (:class:`~ppfc_mj.world.faults.RotorFault`) taking effect at ``t``; its
    value is the thrust factor (weak) or the stuck command (N)."""
    value = fault.thrust_factor if fault.kind == "weak" else fault.value
    return SafetyEvent("fault", t, (fault.drone,), None, value, fault.detail)


def non_finite_thrust(thrusts: np.ndarray) -> tuple[str, tuple[int, ...]]:
    """Why a step returned ``Code.BAD_THRUST``, and the drones whose ``(n, 4)`` rotor thrusts
    are not finite."""
    who = tuple(int(i) for i in np.flatnonzero(~np.isfinite(thrusts).all(axis=1)))
    return f"non-finite rotor thrust commanded for drones {list(who)}", who


def diverged_end(why: str, who: tuple[int, ...], t: float) -> tuple[str, SafetyEvent]:
    """A diverged run's reason and its ``diverged`` event at ``t`` (both engines)."""
    return f"{why} at t = {t:.3f} s", SafetyEvent("diverged", t, tuple(map(int, who)), detail=why)


class Code(IntEnum):
    """Bits a step returns (both backends)."""

    NEW_BREACH = 1  # a funnel breach began (the backend's ``new_breach`` says where)
    STOP = 2  # ... and the scenario stops on breach
    DIVERGED = 4  # the state after the previous mj_step is not to be trusted
    BAD_THRUST = 8  # the controller commanded a non-finite rotor thrust (``thrusts`` holds it)
    INPUTS = 16  # the step needs the next block of inputs (nothing was done: refill, call again)
