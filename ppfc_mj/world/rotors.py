"""Rotor laws: command limits, MuJoCo's exact motor filter, and the rotors' body wrench.

MuJoCo's ``filterexact`` actuator with ``actearly`` (``mj_fwdActuation``): the command clamped to
``ctrlrange`` where ``ctrllimited``, then ``act_dot = (u - act) / tau`` and the force of a step is
the filter state at its end, ``F = act + act_dot tau (1 - exp(-dt / tau))``. The wrench route
reproduces it with :func:`lagged_force`; both routes read the motor telemetry through
:func:`clamp`. A rotor gives :func:`rotor_output`, its motor's state times its thrust factor (1
for an intact rotor; a weak rotor's ``thrust_factor``, :mod:`ppfc_mj.world.faults`).
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.lawkit import law

__all__ = ["clamp", "lagged_force", "rotor_output", "rotor_sum"]


@law
def clamp(u, lo, hi):
    """``u`` limited to ``[lo, hi]``."""
    return np.minimum(np.maximum(u, lo), hi)


@law
def lagged_force(u, act, tau, gain):
    """Force of the next step of a lagged rotor at command ``u`` from filter state ``act``
    (``gain = 1 - exp(-dt / tau)``)."""
    return act + (u - act) / tau * tau * gain


@law
def rotor_output(factor, state):
    """The force of a rotor whose motor is at ``state`` (its clamped command, or the lagged
    motor's filter state), N: ``factor * state``; ``factor`` is 1 for an intact rotor (exactly
    the state, to the bit) and a weak rotor's ``thrust_factor``."""
    return factor * state


@law
def rotor_sum(f0, f1, f2, f3, w0, w1, w2, w3):
    """``sum_k F_k w_k`` in rotor order: the body wrench of four rotors from their unit
    wrenches ``w_k`` (one component at a time)."""
    return ((f0 * w0 + f1 * w1) + f2 * w2) + f3 * w3
