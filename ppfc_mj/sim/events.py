"""Safety events from what a step reports: funnel breaches, contacts, divergence."""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from ppfc_mj.sim.result import SafetyEvent

__all__ = [
    "breach_events",
    "breach_event",
    "contact_events",
    "contact_event",
    "obstacle_events",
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


class Code(IntEnum):
    """Bits a step returns (both backends)."""

    NEW_BREACH = 1  # a funnel breach began (the backend's ``new_breach`` says where)
    STOP = 2  # ... and the scenario stops on breach
    DIVERGED = 4  # the state after the previous mj_step is not to be trusted
    BAD_THRUST = 8  # the controller commanded a non-finite rotor thrust (``thrusts`` holds it)
    INPUTS = 16  # the step needs the next block of inputs (nothing was done: refill, call again)
