"""Batched worlds for the environments: the callback engine's worlds, one control period a call.

:mod:`ppfc_mj.env.batch` keeps ``W`` worlds of :mod:`ppfc_mj.sim.callback` (each its own
``MjModel``, ``MjData`` and kernel buffers) and, once per control period, calls three compiled
functions over all of them:

- :func:`sense_many`: each world's state read from its ``qpos``/``qvel`` and its measurement and
  desired states at its coming control step ``k``, by the kernel's own functions
  (:func:`~ppfc_mj.sim.kernel._read_state`, :func:`~ppfc_mj.sim.kernel._desired_and_measured`:
  the same state, noise row and reference row the kernel reads at step ``k``, so what an agent
  observes is what the controller is about to measure);
- :func:`put_many`: the agents' wrench rows for the coming period into each world's controller
  buffers (:func:`agent_controller`);
- :func:`fly_many`: ``counts[w]`` ``mj_step`` of each world without the GIL (the control
  callback runs the kernel inside each), one call per thread.

:func:`agent_controller` wraps a controller's compiled step (:class:`CompiledController`): its
layout gains two fields, the agents' wrench (``(n, 4)``) and a mode per drone (0: the
controller's own wrench, 1: the agents' wrench instead, 2: the controller's plus the agents'),
and its ``compute`` calls the controller's and then applies them. The controller still runs for
every drone (its state, funnel and breach flags are what the run logs), and its ``commit`` gets
the wrench the rotors really produced, as in ``ppfc-mj run``. The kernel is the kernel
(:func:`~ppfc_mj.sim.kernel.kernel_for` of the wrapped step): no law is copied.
"""

from __future__ import annotations

import functools
import sys
from enum import IntEnum
from typing import Any

import numpy as np
from numba import carray, njit

from ppfc_mj.control.base import CompiledController
from ppfc_mj.control.laws.attitude import rigid_body_torque, wrap_angle
from ppfc_mj.control.laws.pid import attitude_rate_loop
from ppfc_mj.control.laws.position import (
    collective_thrust,
    desired_roll_pitch,
    limit_thrust_vector,
    virtual_input,
)
from ppfc_mj.jitkit import (
    CompiledStep,
    Layout,
    ext_f64,
    f64_pointer,
    fv2,
    i64_pointer,
    iv1,
    iv2,
    void_pointer,
)
from ppfc_mj.lawkit import compiled_part
from ppfc_mj.sim.callback import _RLEN, RUNNING, R, _mj_step
from ppfc_mj.sim.kernel import (
    _EVERY_CTRL,
    _NOISY,
    _QPOS,
    _QVEL,
    _START,
    Field,
    IntField,
    _desired_and_measured,
    _read_state,
)

__all__ = ["agent_controller", "sense_many", "observe_many", "put_many", "fly_many",
           "acceleration_step", "SENSED", "KEEP", "SET", "ADD"]  # fmt: skip

KEEP, SET, ADD = 0, 1, 2  # the agents' wrench per drone: ignored, instead, added
SENSED = ("position", "velocity", "euler", "euler_rate", "desired_position",
          "desired_velocity", "desired_accel", "desired_yaw")  # fmt: skip
"""What :func:`sense_many` writes per drone, 3 values each, in this order (measured; desired)."""
_SOURCES = np.array([Field.M_POSITION, Field.M_VELOCITY, Field.M_EULER, Field.M_EULER_RATE,
                     Field.X_D, Field.V_D, Field.A_D, Field.YAW_D], np.int64)  # fmt: skip


def _override(inner, wrench_field: int, mode_field: int):
    def agent_compute(t, x_d, v_d, a_d, yaw_d, pos, vel, euler, rate, rot, received, wrench,
                      cf, ci):  # fmt: skip
        """The controller's ``compute``, then the agents' rows (mode SET or ADD)."""
        inner(t, x_d, v_d, a_d, yaw_d, pos, vel, euler, rate, rot, received, wrench, cf, ci)
        agents, mode = fv2(cf, ci, wrench_field, 4), iv1(ci, mode_field)
        for i in range(wrench.shape[0]):
            for c in range(4):
                if mode[i] == 1:
                    wrench[i, c] = agents[i, c]
                elif mode[i] == 2:
                    wrench[i, c] += agents[i, c]

    return agent_compute


_WRAPPED: dict[tuple[str, str], tuple[CompiledController, IntEnum, IntEnum]] = {}


def agent_controller(compiled: CompiledController) -> tuple[CompiledController, IntEnum, IntEnum]:
    """The wrapped step of ``compiled`` and its two new fields (float ``AGENT_WRENCH``, int
    ``AGENT_MODE``); one per controller kind and process."""
    key = (compiled.compute.__module__, compiled.compute.__qualname__)
    if key in _WRAPPED:
        return _WRAPPED[key]
    probe_f = type(compiled.breach)  # the int fields' enum; the float enum from a telemetry field
    float_enum = type(next(iter(compiled.telemetry.values())))
    floats = IntEnum("AgentField", [m.name for m in float_enum] + ["AGENT_WRENCH"], start=0)
    ints = IntEnum("AgentIntField", [m.name for m in probe_f] + ["AGENT_MODE"], start=0)
    compute = compiled_part(_override(compiled.compute, int(floats.AGENT_WRENCH),
                                      int(ints.AGENT_MODE)))  # fmt: skip
    # A module-level name per kind: the kernel's key, and numba pickles it by reference into
    # the kernel's cache key (by value it would hold dispatchers, new in every process).
    name = "agent_compute__" + "".join(c if c.isalnum() else "_" for c in ".".join(key))
    compute.__name__ = compute.__qualname__ = name
    globals()[name] = compute

    def pack(controller: Any) -> Layout:
        inner = compiled.pack(controller)
        n = int(np.asarray(controller.breach).shape[0])
        f = {floats[m.name]: inner.fv(m).shape for m in float_enum}
        i = {ints[m.name]: inner.iv(m).shape for m in probe_f}
        out = Layout({**f, floats.AGENT_WRENCH: (n, 4)}, {**i, ints.AGENT_MODE: (n,)})
        for m in float_enum:
            out.fv(floats[m.name])[...] = inner.fv(m)
        for m in probe_f:
            out.iv(ints[m.name])[...] = inner.iv(m)
        return out

    wrapped = CompiledController(
        pack=pack, compute=compute, commit=compiled.commit, telemetry=compiled.telemetry,
        breach=compiled.breach, coupled=compiled.coupled, safety=compiled.safety,
    )  # fmt: skip
    _WRAPPED[key] = (wrapped, floats.AGENT_WRENCH, ints.AGENT_MODE)
    return _WRAPPED[key]


@njit
def _buffers(record):
    r = carray(i64_pointer(record), _RLEN)
    f, ix = carray(f64_pointer(r[R.F]), r[R.NF]), carray(i64_pointer(r[R.IX]), r[R.NIX])
    cf, ci = carray(f64_pointer(r[R.CF]), r[R.NCF]), carray(i64_pointer(r[R.CI]), r[R.NCI])
    return r, f, ix, cf, ci


@njit(nogil=True, cache=True)
def sense_many(records, ks, out):
    """Worlds ``w`` with ``ks[w] >= 0``: the state now and the measurement and desired states
    of control step ``ks[w]`` (its inputs' block must hold it) into ``out[w]`` ``(n, 24)``
    (:data:`SENSED`); writes only buffers the kernel's step ``ks[w]`` writes the same."""
    for w in range(records.shape[0]):
        if ks[w] < 0:
            continue
        _, f, ix, _, _ = _buffers(records[w])
        ext, qp = iv2(ix, IntField.EXT, 3), iv1(ix, IntField.PAR)
        _read_state(ext_f64(ext, _QPOS), ext_f64(ext, _QVEL), f, ix)
        b = ks[w] - qp[_START]
        _desired_and_measured(f, ix, b, b // qp[_EVERY_CTRL], qp[_NOISY] != 0)
        for s in range(_SOURCES.shape[0]):
            src = fv2(f, ix, _SOURCES[s], 3)
            for i in range(src.shape[0]):
                for c in range(3):
                    out[w, i, 3 * s + c] = src[i, c]


@njit(nogil=True, cache=True)
def observe_many(sensed, coupling, agents, which, rho, obs, err, nearest):
    """The agents' observation rows of the worlds of ``which`` from :func:`sense_many`'s
    ``sensed`` ``(W, n, 24)``: per agent ``i`` (28 values, ``ppfc_mj.env.batch.OBSERVATION``)
    ``X~ = X - X_d``, ``X~_dot``, ``E = H X~``, ``E_dot``, Euler angles, their rates, ``rho``
    (given, ``(W, A, 3)``), the desired acceleration, the vector to the nearest other drone
    (zeros without one) and its distance (``inf`` without one). ``err`` ``(W, A, 3)``
    gets ``E``, ``nearest`` ``(W, A)`` the distance. Array plumbing only: no law here."""
    n = sensed.shape[1]
    for w in range(sensed.shape[0]):
        if not which[w]:
            continue
        s = sensed[w]
        x, v = s[:, 0:3] - s[:, 12:15], s[:, 3:6] - s[:, 15:18]  # every drone's X~, X~_dot
        for a in range(agents.shape[0]):
            i, o = agents[a], obs[w, a]
            best, near = np.inf, -1
            for j in range(n):
                d = np.sqrt((s[j, 0] - s[i, 0]) ** 2 + (s[j, 1] - s[i, 1]) ** 2
                            + (s[j, 2] - s[i, 2]) ** 2)  # fmt: skip
                if j != i and d < best:
                    best, near = d, j
            for c in range(3):
                e, e_dot = 0.0, 0.0
                for j in range(n):
                    e, e_dot = e + coupling[i, j] * x[j, c], e_dot + coupling[i, j] * v[j, c]
                o[c], o[3 + c], o[6 + c], o[9 + c], err[w, a, c] = x[i, c], v[i, c], e, e_dot, e
                o[12 + c], o[15 + c] = s[i, 6 + c], s[i, 9 + c]
                o[18 + c], o[21 + c] = rho[w, a, c], s[i, 18 + c]
                o[24 + c] = s[near, c] - s[i, c] if near >= 0 else 0.0
            o[27], nearest[w, a] = best, best


def _make_acceleration(version: int):
    """The ``acceleration`` action's inner loops, compiled over every agent row (the laws of
    :meth:`ppfc_mj.env.actions.ActionLaw.wrench`, called on scalars: no copy of a law)."""

    def step(k, act, s, mass, min_uz, max_tan, inertia, lift_z, angle_gain, rate_gain, out):
        if k < 0:
            return version
        for r in range(act.shape[0]):
            m, phi, theta, yaw = mass[r], s[r, 6], s[r, 7], s[r, 21]
            ux, uy, uz = limit_thrust_vector(
                virtual_input(act[r, 0], 0.0, 0.0, 0.0, 0.0, m),
                virtual_input(act[r, 1], 0.0, 0.0, 0.0, 0.0, m),
                virtual_input(act[r, 2], 0.0, 0.0, 0.0, lift_z, m),
                min_uz[r],
                max_tan[r],
            )
            phi_d, theta_d = desired_roll_pitch(ux, uy, uz, yaw)
            alpha = np.empty(3)
            for c, (want, ff) in enumerate(((phi_d, 0.0), (theta_d, 0.0), (yaw, s[r, 22]))):
                alpha[c] = attitude_rate_loop(
                    wrap_angle(s[r, 6 + c] - want),
                    s[r, 9 + c],
                    ff,
                    0.0,
                    0.0,
                    angle_gain,
                    rate_gain,
                    0.0,
                )[0]
            out[r, 0] = collective_thrust(ux, uy, uz, phi, theta, False)
            out[r, 1], out[r, 2], out[r, 3] = rigid_body_torque(
                alpha[0],
                alpha[1],
                alpha[2],
                phi,
                theta,
                s[r, 9],
                s[r, 10],
                s[r, 11],
                inertia[r, 0],
                inertia[r, 1],
                inertia[r, 2],
            )
        return version

    return step


@functools.cache
def acceleration_step() -> CompiledStep:
    """The compiled ``acceleration`` action law (built once per process, cached by law digest)."""
    return CompiledStep(_make_acceleration, "batched acceleration law", sys.modules[__name__])


@njit(nogil=True, cache=True)
def put_many(records, field, wrench):
    """``wrench[w]`` ``(n, 4)`` into float field ``field`` of each world's controller buffers."""
    for w in range(records.shape[0]):
        _, _, _, cf, ci = _buffers(records[w])
        dst = fv2(cf, ci, field, 4)
        for i in range(dst.shape[0]):
            for c in range(4):
                dst[i, c] = wrench[w, i, c]


@njit(nogil=True, cache=True)
def fly_many(table, counts):
    """``counts[w]`` physics steps of world ``w`` (``table[w]``: its model, data and record
    addresses) without the GIL; a world stops after the step in which its record stops."""
    for w in range(table.shape[0]):
        r = carray(i64_pointer(table[w, 2]), _RLEN)
        for _ in range(counts[w]):
            if r[R.STATUS] != RUNNING:
                break
            _mj_step(void_pointer(table[w, 0]), void_pointer(table[w, 1]))
