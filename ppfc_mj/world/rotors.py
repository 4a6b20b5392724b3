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

from ppfc_mj.lawkit import compiled_part, law
from ppfc_mj.rotation import rotate

__all__ = [
    "clamp",
    "lagged_force",
    "rotor_output",
    "rotor_sum",
    "measured_thrusts",
    "rotor_forces_next",
    "rotor_body_wrench",
    "rotor_body_next",
    "add_rotor_wrench",
    "advance_rotors",
]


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


@compiled_part
def measured_thrusts(ctrl, act, act_adr, lo, hi, factor, out):
    """:meth:`Plant.measured_thrusts` for the kernel: ``out`` ``(n, 4)``, N, the motor telemetry.
    A lagged rotor's (``act_adr[i, r] >= 0``) is its motor's state ``act[act_adr[i, r]]``, an
    ideal rotor's its command ``ctrl[4 i + r]`` clamped to ``[lo[i], hi[i]]``; each times the
    rotor's ``factor`` (a weak rotor reports what it really gives)."""
    for i in range(out.shape[0]):
        for r in range(4):
            a = act_adr[i, r]
            state = act[a] if a >= 0 else clamp(ctrl[4 * i + r], lo[i], hi[i])
            out[i, r] = rotor_output(factor[i, r], state)


@compiled_part
def rotor_forces_next(ctrl, act, act_adr, limited, lo, hi, tau, gain, factor, state, force):
    """``Scene.rotor_state_next`` and the rotor forces of :meth:`Plant.apply_rotors` for the
    kernel (wrench route): ``state`` ``(n, 4)`` each motor's state in the coming step (command
    ``ctrl[4 i + r]``, clamped to ``[lo, hi]`` where ``limited``; a lagged motor's filter state
    after the step, from ``act[act_adr]`` with ``tau``, ``gain``) and ``force`` its rotor's force
    (times ``factor``)."""
    for i in range(state.shape[0]):
        for r in range(4):
            u = ctrl[4 * i + r]
            u = clamp(u, lo[i, r], hi[i, r]) if limited[i, r] else u
            a = act_adr[i, r]
            state[i, r] = lagged_force(u, act[a], tau[i, r], gain[i, r]) if a >= 0 else u
            force[i, r] = rotor_output(factor[i, r], state[i, r])


def rotor_body_wrench(force: np.ndarray, unit: np.ndarray) -> np.ndarray:
    """``(n, 6)`` body-frame wrench ``[force, torque]`` about the centre of mass of the rotor
    forces ``force`` ``(n, 4)`` with unit wrenches ``unit`` ``(n, 4, 6)``: ``sum_k F_k w_k``
    (:func:`rotor_body_next` is its compiled twin)."""
    return np.stack(
        [rotor_sum(*(force[:, k] for k in range(4)), *(unit[:, k, c] for k in range(4)))
         for c in range(6)], axis=1,
    )  # fmt: skip


@compiled_part
def rotor_body_next(ctrl, act, act_adr, limited, lo, hi, tau, gain, factor, unit, state, force,
                    body):  # fmt: skip
    """:func:`rotor_forces_next` (``state``, ``force``) and the body wrench ``body`` ``(n, 6)``
    of those forces (:func:`rotor_body_wrench`): what the rotors apply in the coming step."""
    rotor_forces_next(ctrl, act, act_adr, limited, lo, hi, tau, gain, factor, state, force)
    for i in range(force.shape[0]):
        w, g = unit[i], force[i]
        for c in range(6):
            body[i, c] = rotor_sum(g[0], g[1], g[2], g[3], w[0, c], w[1, c], w[2, c], w[3, c])


@compiled_part
def add_rotor_wrench(force, unit, rot, ids, force_world, torque_world, body, xfrc):
    """The wrench of :meth:`Plant.apply_rotors` for the kernel: ``R @ sum_k F_k w_k`` of the
    rotor forces ``force`` ``(n, 4)`` and unit wrenches ``unit`` ``(n, 4, 6)``, added to the truth
    wrench (``force_world``, ``torque_world``) in the rows ``ids`` of ``xfrc`` (``body``: 6 work
    values)."""
    for i in range(force.shape[0]):
        w, g = unit[i], force[i]
        for c in range(6):
            body[c] = rotor_sum(g[0], g[1], g[2], g[3], w[0, c], w[1, c], w[2, c], w[3, c])
        f = rotate(rot[i], body[0], body[1], body[2])
        t = rotate(rot[i], body[3], body[4], body[5])
        for c in range(3):
            xfrc[ids[i], c] = force_world[i, c] + f[c]
            xfrc[ids[i], 3 + c] = torque_world[i, c] + t[c]


@compiled_part
def advance_rotors(state, force, act_adr, act, rotor_force):
    """:meth:`Plant.advance_rotors` for the kernel (wrench route, after ``mj_step``): the lagged
    motors' filter state ``state`` into ``act``, the rotor forces ``force`` into ``rotor_force``
    (``(4 n,)``, drone-major)."""
    for i in range(state.shape[0]):
        for r in range(4):
            if act_adr[i, r] >= 0:
                act[act_adr[i, r]] = state[i, r]
            rotor_force[4 * i + r] = force[i, r]
