"""The closed-loop kernel: one compiled call per physics step (``controller.backend: numba``).

It does what :class:`~ppfc_mj.sim.numpy_step.NumpyStep` does, in the same order and
through the same laws, drone by drone: the rotors' state after the previous ``mj_step`` (wrench
route), the state read-out, the watched pairs' minima, every drone's nearest neighbour and its
minimum (:mod:`ppfc_mj.sim.neighbours`), the divergence check; on control
steps the desired states, the measurement, the channel's messages (distributed coupling,
:func:`ppfc_mj.world.comm.exchange`), the controller's compiled ``compute``, the mixer, the
rotor commands (a stuck rotor's held), the measured rotor thrusts and the controller's ``commit``;
the truth effects (with the wind's airspeed drag, and the downwash of the drones above, where the
run has them), the logged row and the wrench route's rotor wrench (times each rotor's factor:
weak rotors). Python keeps ``mj_step``, contacts, faults and events. This module holds only the
buffer layout and that order: every formula is a law, and the world's loops over the drones are
the world's compiled parts, each beside its numpy twin (the state read-out,
:func:`ppfc_mj.world.state.read_state`; the truth effects, :mod:`ppfc_mj.world.effects`; the
rotors and the motor telemetry, :mod:`ppfc_mj.world.rotors`; the channel): the wrappers here
only make their views of the buffers.

The kernel is made per controller kind by :func:`kernel_for` (a closure over the controller's
compiled ``compute`` and ``commit`` and the law version, see :mod:`ppfc_mj.jitkit`), compiled
once and cached on disk; a changed law is a new cache key. Buffers: :class:`Field` and
:class:`IntField` (sim), and the controller's own (``CompiledController.pack``).
"""

from __future__ import annotations

import sys
from enum import IntEnum

import numpy as np
from numba import njit

from ppfc_mj.control.base import CompiledController
from ppfc_mj.control.laws.composite import composite_rows
from ppfc_mj.control.mixer import body_wrench, ideal_thrusts, saturated_thrusts
from ppfc_mj.jitkit import (
    CompiledStep,
    cycles,
    ext_f64,
    ext_i32,
    fv1,
    fv2,
    fv3,
    iv1,
    iv2,
    lap,
)
from ppfc_mj.reference import COLUMNS
from ppfc_mj.reference.schedule import scheduled_slot
from ppfc_mj.rotation import body_to_euler_rates, euler_to_rotation
from ppfc_mj.sim.events import Code
from ppfc_mj.sim.neighbours import nearest_by_grid
from ppfc_mj.sim.result import PLANT_SERIES, WORLD_SERIES
from ppfc_mj.world.comm import exchange
from ppfc_mj.world.effects.base import effect_wrenches, truth_to_xfrc
from ppfc_mj.world.effects.downwash import add_downwash
from ppfc_mj.world.effects.wind import add_airspeed_drag
from ppfc_mj.world.rotors import (
    add_rotor_wrench,
    advance_rotors,
    measured_thrusts,
    rotor_body_next,
    rotor_forces_next,
)
from ppfc_mj.world.sensors import corrupt
from ppfc_mj.world.state import read_state

__all__ = ["kernel_for", "Field", "IntField", "ROW", "BLOCK_START", "N_PAR", "N_FPAR",
           "PROFILE_PARTS"]  # fmt: skip

Field = IntEnum(  # float fields
    "Field",
    "PAR OFFSETS DAMP_F DAMP_T REF EXO NOISE POSITION VELOCITY EULER EULER_RATE QUAT ROTATION "
    "BODY_RATE M_POSITION M_VELOCITY M_EULER M_EULER_RATE M_ROTATION X_D V_D A_D YAW_D WRENCH "
    "THRUSTS APPLIED INV ALLOC THRUST_MIN THRUST_MAX MASS INERTIA FORCE_WORLD TORQUE_BODY "
    "TORQUE_WORLD ROTOR_WRENCH CTRL_LO CTRL_HI LAG_TAU LAG_GAIN ROTOR_NEXT PAIR_MIN NEAR "
    "DRONE_MIN SCRATCH WIND DOWNWASH COMM_AGE COMM_RECEIVED COMM_SENT COMM_HELD COMM_WEIGHT "
    "COMM_ARRIVALS COMM_NO_ACCEL ROTOR_FACTOR ROTOR_STUCK FORCE_NEXT DOWNWASH_PAR WIND_IN AIR_DRAG "
    "MEASURED BODY_NEXT NOMINAL COMPOSITE_P COMPOSITE_A MOTION PROFILE",
    start=0,
)
IntField = IntEnum(  # int fields
    "IntField",
    "PAR ACT_ADR CTRL_LIMITED LIMITED BODY_IDS PAIR_I PAIR_J IN_BREACH NEW_BREACH LOG_COLS TEL "
    "WARN_IDS EXT PARTNER DRONE_MIN_J CELL HEAD CHAIN WORLD_COLS COMM_PAR COMM_PTR COMM_SENDER "
    "COMM_HELD_STEP",
    start=0,
)
# Field.PAR: step, runaway distance, sin of the singular pitch, neighbour-search cutoff; the
# composite disturbances' true gravity, the controller's lift and its attitude model (1: rigid)
_DT, _FAR, _SINGULAR, _CUTOFF, _GRAVITY, _LIFT, _RIGID = range(7)
_N, _STEPS, _EVERY_CTRL, _EVERY_LOG, _START, _PER_DRONE, _NOISY, _WRENCH, _ROW, _STOP = range(10)
_BLOCK, _GRID, _WIND = 10, 11, 12  # _WIND: rows of the wind table (0: still air)
# The four measured channels, true and measured, are consecutive fields in the sensors' order.
assert [
    Field.VELOCITY - Field.POSITION,
    Field.EULER - Field.POSITION,
    Field.EULER_RATE - Field.POSITION,
] == [1, 2, 3]
assert [Field.M_EULER_RATE - Field.M_POSITION, Field.M_EULER - Field.M_POSITION] == [3, 2]
N_PAR, N_FPAR, ROW, BLOCK_START = (
    13,
    7,
    _ROW,
    _START,
)  # IntField.PAR: its size; where the row and block live
_LOG_ORDER = ("position", "quat_wxyz", "velocity", "euler", "desired_position", "d_true_position",
              "d_true_attitude", "wrench", "rotor_command", "rotor_thrust", "nearest_distance",
              "nearest_partner", "d_composite_position", "d_composite_attitude")  # fmt: skip
assert tuple(PLANT_SERIES) == _LOG_ORDER, "_log_row writes the plant series in this order"
assert tuple(WORLD_SERIES) == ("wind", "downwash", "comm_age"), "_log_row: the world series"
PROFILE_PARTS = ("between kernel calls", "rotor state", "state read-out", "pair distances",
                 "divergence check", "desired states and measurement", "controller compute",
                 "breach flags and mixer", "applied wrench and commit", "truth effects",
                 "logged row", "applied forces")  # fmt: skip
"""The kernel's parts in ``Field.PROFILE`` (``[on, cycles of each part..., last counter]``;
``ppfc-mj bench --profile``): "between kernel calls" is ``mj_step`` without the kernel, and
on the loop engine also the loop's Python."""
(_P_OUTSIDE, _P_ROTORS, _P_STATE, _P_DIST, _P_DIVERGED, _P_MEASURE, _P_COMPUTE, _P_MIX,
 _P_COMMIT, _P_TRUTH, _P_LOG, _P_APPLY) = range(len(PROFILE_PARTS))  # fmt: skip
# Rows of IntField.EXT: MuJoCo's arrays (the rotor arrays are the scene's on the wrench route).
_QPOS, _QVEL, _CTRL, _ACT, _FORCE, _XFRC, _WARN = range(7)


@njit
def _read_state(qpos, qvel, f, ix):
    """Plant.read: the true state of every drone from qpos/qvel."""
    read_state(qpos, qvel, fv2(f, ix, Field.POSITION, 3), fv2(f, ix, Field.VELOCITY, 3),
               fv2(f, ix, Field.QUAT, 4), fv3(f, ix, Field.ROTATION, 3, 3),
               fv2(f, ix, Field.EULER, 3), fv2(f, ix, Field.EULER_RATE, 3),
               fv2(f, ix, Field.BODY_RATE, 3))  # fmt: skip


@njit
def _distances(f, ix, t_seen):
    """The watched pairs' minima; every drone's nearest neighbour (from those pairs when they
    are all the pairs, else the cell list) and each drone's minimum over every step."""
    pos = fv2(f, ix, Field.POSITION, 3)
    pi, pj = iv1(ix, IntField.PAIR_I), iv1(ix, IntField.PAIR_J)
    pair_min, p = fv1(f, ix, Field.PAIR_MIN), pi.shape[0]  # distances, their squares, times
    min_d, min_d2, min_t = pair_min[:p], pair_min[p : 2 * p], pair_min[2 * p :]
    near, partner = fv1(f, ix, Field.NEAR), iv1(ix, IntField.PARTNER)
    grid = iv1(ix, IntField.PAR)[_GRID] != 0
    if grid:
        nearest_by_grid(pos, fv1(f, ix, Field.PAR)[_CUTOFF], iv2(ix, IntField.CELL, 3),
                        iv1(ix, IntField.HEAD), iv1(ix, IntField.CHAIN), near, partner)  # fmt: skip
    else:
        for i in range(near.shape[0]):
            near[i], partner[i] = np.inf, -1
    for q in range(pi.shape[0]):
        a, b = pi[q], pj[q]
        dx, dy, dz = pos[a, 0] - pos[b, 0], pos[a, 1] - pos[b, 1], pos[a, 2] - pos[b, 2]
        d2 = dx * dx + dy * dy + dz * dz
        if not grid or d2 < min_d2[q]:
            d = np.sqrt(d2)
            if d < min_d[q]:
                min_d[q], min_d2[q], min_t[q] = d, d2, t_seen
            if not grid:  # pairs in (i, j > i) order: ties keep the lower index
                if d < near[a]:
                    near[a], partner[a] = d, b
                if d < near[b]:
                    near[b], partner[b] = d, a
    drone_min, drone_j = fv2(f, ix, Field.DRONE_MIN, near.shape[0]), iv1(ix, IntField.DRONE_MIN_J)
    for i in range(near.shape[0]):  # distance, time
        if near[i] < drone_min[0, i]:
            drone_min[0, i], drone_j[i], drone_min[1, i] = near[i], partner[i], t_seen


@njit
def _diverged(f, ix, warnings):
    """Plant.divergence: an unstable-simulation warning, a non-finite or a runaway state, or a
    drone pitched to where its Euler angles are singular."""
    stride = iv2(ix, IntField.EXT, 3)[_WARN, 2]
    for w in iv1(ix, IntField.WARN_IDS):
        if warnings[w * stride]:
            return True
    pos, vel, far = fv2(f, ix, Field.POSITION, 3), fv2(f, ix, Field.VELOCITY, 3), 0.0
    rot, par = fv3(f, ix, Field.ROTATION, 3, 3), fv1(f, ix, Field.PAR)
    for i in range(pos.shape[0]):
        for c in range(3):
            if not (np.isfinite(pos[i, c]) and np.isfinite(vel[i, c])):
                return True
            far = max(far, abs(pos[i, c]))
        if abs(rot[i, 2, 0]) > par[_SINGULAR]:  # R20 = -sin(theta)
            return True
    return far > par[_FAR]


@njit
def _desired_and_measured(f, ix, b, chunk, noisy):
    """Desired states (slots) from reference row ``b``; the measurement (noise row ``chunk``)."""
    ref, off = fv2(f, ix, Field.REF, COLUMNS), fv2(f, ix, Field.OFFSETS, 3)
    x_d, v_d, a_d = fv2(f, ix, Field.X_D, 3), fv2(f, ix, Field.V_D, 3), fv2(f, ix, Field.A_D, 3)
    yaw_d, noise = fv2(f, ix, Field.YAW_D, 3), fv2(f, ix, Field.NOISE, 3)  # [chunk][channel][i], c
    rot, m_rot = fv3(f, ix, Field.ROTATION, 3, 3), fv3(f, ix, Field.M_ROTATION, 3, 3)
    n = x_d.shape[0]
    for channel in range(4):  # position, velocity, Euler angles, Euler rates
        true, meas = (
            fv2(f, ix, Field.POSITION + channel, 3),
            fv2(f, ix, Field.M_POSITION + channel, 3),
        )
        for i in range(n):
            for c in range(3):
                row = (4 * chunk + channel) * n + i
                meas[i, c] = corrupt(true[i, c], noise[row, c]) if noisy else true[i, c]
    e, mo = fv2(f, ix, Field.M_EULER, 3), fv3(f, ix, Field.MOTION, n, 9)  # mo: formation_schedule
    for i in range(n):
        slot = scheduled_slot(ref[b], off[i], mo[min(b, mo.shape[0] - 1), i])
        for c in range(3):
            x_d[i, c], v_d[i, c], a_d[i, c] = slot[c], slot[3 + c], slot[6 + c]
            yaw_d[i, c] = ref[b, 9 + c]
        r = m_rot[i]
        if noisy:
            (r[0, 0], r[0, 1], r[0, 2], r[1, 0], r[1, 1], r[1, 2], r[2, 0], r[2, 1],
             r[2, 2]) = euler_to_rotation(e[i, 0], e[i, 1], e[i, 2])  # fmt: skip
        else:
            r[:, :] = rot[i]


@njit
def _channel(f, ix, cf, ci, c, row, coupled_field):
    """The channel's control step ``c`` (arrival flags of the block's ``row``): the messages of
    the measurement, the desired states and the controller's last coupled acceleration."""
    sent, held = (
        fv3(f, ix, Field.COMM_SENT, iv1(ix, IntField.PAR)[_N], 9),
        fv2(f, ix, Field.COMM_HELD, 9),
    )
    accel = (fv2(cf, ci, coupled_field, 3) if coupled_field >= 0
             else fv2(f, ix, Field.COMM_NO_ACCEL, 3))  # fmt: skip
    par, arrivals = iv1(ix, IntField.COMM_PAR), fv1(f, ix, Field.COMM_ARRIVALS)
    edges = held.shape[0]
    arrived = arrivals[row * edges : (row + 1) * edges] if par[3] else arrivals[:0]
    exchange(c, fv2(f, ix, Field.M_POSITION, 3), fv2(f, ix, Field.X_D, 3),
             fv2(f, ix, Field.M_VELOCITY, 3), fv2(f, ix, Field.V_D, 3), accel, arrived, par,
             iv1(ix, IntField.COMM_PTR), iv1(ix, IntField.COMM_SENDER),
             fv1(f, ix, Field.COMM_WEIGHT), sent, held, iv1(ix, IntField.COMM_HELD_STEP),
             fv2(f, ix, Field.COMM_RECEIVED, 9), fv2(f, ix, Field.COMM_AGE, 1),
             fv1(f, ix, Field.PAR)[_DT] * iv1(ix, IntField.PAR)[_EVERY_CTRL])  # fmt: skip


@njit
def _mix_and_command(f, ix, ctrl):
    """Mixer (ideal or saturated) -> rotor commands (a stuck rotor's instead, where it is not
    NaN); False if a thrust is not finite."""
    w, out = fv2(f, ix, Field.WRENCH, 4), fv2(f, ix, Field.THRUSTS, 4)
    inv, limited = fv3(f, ix, Field.INV, 4, 4), iv1(ix, IntField.LIMITED)
    lo, hi = fv1(f, ix, Field.THRUST_MIN), fv1(f, ix, Field.THRUST_MAX)
    for i in range(w.shape[0]):
        if limited[i]:
            out[i, 0], out[i, 1], out[i, 2], out[i, 3] = saturated_thrusts(
                w[i, 0], w[i, 1], w[i, 2], w[i, 3], inv[i], lo[i], hi[i]
            )
        else:
            out[i, 0], out[i, 1], out[i, 2], out[i, 3] = ideal_thrusts(
                w[i, 0], w[i, 1], w[i, 2], w[i, 3], inv[i]
            )
        for r in range(4):
            if not np.isfinite(out[i, r]):
                return False
    stuck = fv2(f, ix, Field.ROTOR_STUCK, 4)
    for i in range(w.shape[0]):
        for r in range(4):
            ctrl[4 * i + r] = out[i, r] if np.isnan(stuck[i, r]) else stuck[i, r]
    return True


@njit
def _applied_wrench(f, ix, ctrl, act):
    """Plant.measured_thrusts -> Mixer.thrusts_to_wrench: the wrench the rotors produce."""
    applied, alloc, m = (fv2(f, ix, Field.APPLIED, 4), fv3(f, ix, Field.ALLOC, 4, 4),
                         fv2(f, ix, Field.MEASURED, 4))  # fmt: skip
    measured_thrusts(ctrl, act, iv2(ix, IntField.ACT_ADR, 4), fv1(f, ix, Field.THRUST_MIN),
                     fv1(f, ix, Field.THRUST_MAX), fv2(f, ix, Field.ROTOR_FACTOR, 4),
                     m)  # fmt: skip
    for i in range(applied.shape[0]):
        applied[i, 0], applied[i, 1], applied[i, 2], applied[i, 3] = body_wrench(
            m[i, 0], m[i, 1], m[i, 2], m[i, 3], alloc[i]
        )


@njit
def _truth(f, ix, b, per_drone, wind_rows, rotor_force):
    """Plant.apply_truth: effect forces (and airspeed drag, wind_rows > 0) and body torques;
    the torques in the world frame; the wind at each drone; the downwash of the drones above
    (with it: rows in DOWNWASH_PAR), from the rotor forces of the last step."""
    vel, fw = fv2(f, ix, Field.VELOCITY, 3), fv2(f, ix, Field.FORCE_WORLD, 3)
    effect_wrenches(fv3(f, ix, Field.EXO, per_drone, 6)[b], fv2(f, ix, Field.DAMP_F, 3),
                    fv2(f, ix, Field.DAMP_T, 3), vel, fv2(f, ix, Field.EULER_RATE, 3),
                    fv3(f, ix, Field.ROTATION, 3, 3), fw, fv2(f, ix, Field.TORQUE_BODY, 3),
                    fv2(f, ix, Field.TORQUE_WORLD, 3))  # fmt: skip
    if wind_rows > 0:
        add_airspeed_drag(fv2(f, ix, Field.AIR_DRAG, 2), vel,
                          fv3(f, ix, Field.WIND_IN, wind_rows, 3)[b], fv2(f, ix, Field.WIND, 3),
                          fw)  # fmt: skip
    add_downwash(fv2(f, ix, Field.POSITION, 3), rotor_force, fv2(f, ix, Field.DOWNWASH_PAR, 3),
                 fv2(f, ix, Field.DOWNWASH, 1), fw)  # fmt: skip


@njit
def _put(out, col, a):
    """``a`` (n, m) into ``out[col : col + n m]``, drone-major (as ``series[row] = a``)."""
    for i in range(a.shape[0]):
        for c in range(a.shape[1]):
            out[col + a.shape[1] * i + c] = a[i, c]


@njit
def _log_row(f, ix, cf, ci, b, out, rotor_force, ctrl, act):
    """The truth, the commands and the controller's telemetry into one log row; the composite
    disturbances of the coming step (its rotor forces, :func:`rotor_body_next`)."""
    cols, tel = iv1(ix, IntField.LOG_COLS), iv2(ix, IntField.TEL, 2)
    ref, off = fv2(f, ix, Field.REF, COLUMNS), fv2(f, ix, Field.OFFSETS, 3)
    euler, mass, inertia = (
        fv2(f, ix, Field.EULER, 3),
        fv1(f, ix, Field.MASS),
        fv2(f, ix, Field.INERTIA, 3),
    )
    fw, tb = fv2(f, ix, Field.FORCE_WORLD, 3), fv2(f, ix, Field.TORQUE_BODY, 3)
    mo = fv3(f, ix, Field.MOTION, mass.shape[0], 9)
    _put(out, cols[0], fv2(f, ix, Field.POSITION, 3))
    _put(out, cols[1], fv2(f, ix, Field.QUAT, 4))
    _put(out, cols[2], fv2(f, ix, Field.VELOCITY, 3))
    _put(out, cols[3], euler)
    for i in range(mass.shape[0]):
        slot = scheduled_slot(ref[b], off[i], mo[min(b, mo.shape[0] - 1), i])
        for c in range(3):
            out[cols[4] + 3 * i + c] = slot[c]
            out[cols[5] + 3 * i + c] = fw[i, c] / mass[i]
        (out[cols[6] + 3 * i], out[cols[6] + 3 * i + 1],
         out[cols[6] + 3 * i + 2]) = body_to_euler_rates(
            euler[i, 0], euler[i, 1], tb[i, 0] / inertia[i, 0], tb[i, 1] / inertia[i, 1],
            tb[i, 2] / inertia[i, 2])  # fmt: skip
    _put(out, cols[7], fv2(f, ix, Field.WRENCH, 4))
    _put(out, cols[8], fv2(f, ix, Field.THRUSTS, 4))
    for q in range(rotor_force.shape[0]):
        out[cols[9] + q] = rotor_force[q]
    near, partner = fv1(f, ix, Field.NEAR), iv1(ix, IntField.PARTNER)
    for i in range(near.shape[0]):
        out[cols[10] + i], out[cols[11] + i] = near[i], partner[i]
    body, par = fv2(f, ix, Field.BODY_NEXT, 6), fv1(f, ix, Field.PAR)
    rotor_body_next(ctrl, act, iv2(ix, IntField.ACT_ADR, 4), iv2(ix, IntField.CTRL_LIMITED, 4),
                    fv2(f, ix, Field.CTRL_LO, 4), fv2(f, ix, Field.CTRL_HI, 4),
                    fv2(f, ix, Field.LAG_TAU, 4), fv2(f, ix, Field.LAG_GAIN, 4),
                    fv2(f, ix, Field.ROTOR_FACTOR, 4), fv3(f, ix, Field.ROTOR_WRENCH, 4, 6),
                    fv2(f, ix, Field.ROTOR_NEXT, 4), fv2(f, ix, Field.FORCE_NEXT, 4),
                    body)  # fmt: skip
    d_p, d_a = fv2(f, ix, Field.COMPOSITE_P, 3), fv2(f, ix, Field.COMPOSITE_A, 3)
    composite_rows(body, fw, tb, fv3(f, ix, Field.ROTATION, 3, 3), euler,
                   fv2(f, ix, Field.EULER_RATE, 3), mass, inertia, fv2(f, ix, Field.NOMINAL, 4),
                   par[_GRAVITY], par[_LIFT], par[_RIGID], d_p, d_a)  # fmt: skip
    _put(out, cols[12], d_p)
    _put(out, cols[13], d_a)
    world = iv1(ix, IntField.WORLD_COLS)  # the world series a run has (-1: not logged)
    for k, field in ((0, Field.WIND), (1, Field.DOWNWASH), (2, Field.COMM_AGE)):
        if world[k] >= 0:
            src = fv1(f, ix, field)
            for q in range(src.shape[0]):
                out[world[k] + q] = src[q]
    for k in range(tel.shape[0]):  # the controller's telemetry fields, as they are
        src = fv1(cf, ci, tel[k, 0])
        for q in range(src.shape[0]):
            out[tel[k, 1] + q] = src[q]


@njit
def _rotors(f, ix, ctrl, act, xfrc):
    """Plant.apply_rotors (wrench route): the rotor forces of the coming step (exact motor
    filter, times each rotor's factor) at the rotor sites, added to the truth wrench."""
    nxt, force = fv2(f, ix, Field.ROTOR_NEXT, 4), fv2(f, ix, Field.FORCE_NEXT, 4)
    rotor_forces_next(ctrl, act, iv2(ix, IntField.ACT_ADR, 4), iv2(ix, IntField.CTRL_LIMITED, 4),
                      fv2(f, ix, Field.CTRL_LO, 4), fv2(f, ix, Field.CTRL_HI, 4),
                      fv2(f, ix, Field.LAG_TAU, 4), fv2(f, ix, Field.LAG_GAIN, 4),
                      fv2(f, ix, Field.ROTOR_FACTOR, 4), nxt, force)  # fmt: skip
    add_rotor_wrench(force, fv3(f, ix, Field.ROTOR_WRENCH, 4, 6),
                     fv3(f, ix, Field.ROTATION, 3, 3), iv1(ix, IntField.BODY_IDS),
                     fv2(f, ix, Field.FORCE_WORLD, 3), fv2(f, ix, Field.TORQUE_WORLD, 3),
                     fv1(f, ix, Field.SCRATCH), xfrc)  # fmt: skip


def _make(compute, commit, breach_field: int, coupled_field: int, profiled: bool):
    tag = "".join(c if c.isalnum() else "_" for c in f"{compute.__module__}.{compute.__qualname__}")
    tag += "__profiled" if profiled else ""

    def make(law_version: int):
        def closed_loop_step(k, f, ix, cf, ci, log):
            """Physics step ``k`` around ``mj_step``; :class:`Code` bits (``k < 0``: the law
            version, to compile or load the kernel without touching anything)."""
            if k < 0:
                return law_version
            par, qp = fv1(f, ix, Field.PAR), iv1(ix, IntField.PAR)
            b = k - qp[_START]
            if b < 0 or b >= qp[_BLOCK]:
                return Code.INPUTS
            ext = iv2(ix, IntField.EXT, 3)
            qpos, qvel, ctrl = ext_f64(ext, _QPOS), ext_f64(ext, _QVEL), ext_f64(ext, _CTRL)
            act, rotor_force = ext_f64(ext, _ACT), ext_f64(ext, _FORCE)
            xfrc, warnings = ext_f64(ext, _XFRC).reshape((-1, 6)), ext_i32(ext, _WARN)
            n, t, wrench_route = qp[_N], k * par[_DT], qp[_WRENCH] != 0
            prof = fv1(f, ix, Field.PROFILE)  # laps only in the profiled kernel, if prof[0]
            t0 = cycles() if profiled and prof[0] != 0.0 else 0
            if t0 and prof[-1] > 0.0:  # since the last call's end
                prof[1 + _P_OUTSIDE] += t0 - prof[-1]
            if k > 0 and wrench_route:  # the rotors' state after the mj_step of step k - 1
                advance_rotors(fv2(f, ix, Field.ROTOR_NEXT, 4), fv2(f, ix, Field.FORCE_NEXT, 4),
                               iv2(ix, IntField.ACT_ADR, 4), act, rotor_force)  # fmt: skip
            t0 = lap(prof, _P_ROTORS, t0) if profiled else 0
            _read_state(qpos, qvel, f, ix)
            t0 = lap(prof, _P_STATE, t0) if profiled else 0
            row, log_now = qp[_ROW], k % qp[_EVERY_LOG] == 0
            t_seen = 0.0 if k == 0 else (k - 1) * par[_DT] + par[_DT]
            _distances(f, ix, t_seen)
            t0 = lap(prof, _P_DIST, t0) if profiled else 0
            if k > 0 and _diverged(f, ix, warnings):
                return Code.DIVERGED
            t0 = lap(prof, _P_DIVERGED, t0) if profiled else 0
            code = 0
            if k % qp[_EVERY_CTRL] == 0 and k < qp[_STEPS]:
                _desired_and_measured(f, ix, b, b // qp[_EVERY_CTRL], qp[_NOISY] != 0)
                if iv1(ix, IntField.COMM_PAR)[0]:  # distributed coupling: the messages
                    _channel(f, ix, cf, ci, k // qp[_EVERY_CTRL], b // qp[_EVERY_CTRL],
                             coupled_field)  # fmt: skip
                t0 = lap(prof, _P_MEASURE, t0) if profiled else 0
                rot = fv3(f, ix, Field.M_ROTATION, 3, 3)
                compute(t, fv2(f, ix, Field.X_D, 3), fv2(f, ix, Field.V_D, 3),
                        fv2(f, ix, Field.A_D, 3), fv2(f, ix, Field.YAW_D, 3),
                        fv2(f, ix, Field.M_POSITION, 3), fv2(f, ix, Field.M_VELOCITY, 3),
                        fv2(f, ix, Field.M_EULER, 3), fv2(f, ix, Field.M_EULER_RATE, 3), rot,
                        fv2(f, ix, Field.COMM_RECEIVED, 9), fv2(f, ix, Field.WRENCH, 4), cf,
                        ci)  # fmt: skip
                t0 = lap(prof, _P_COMPUTE, t0) if profiled else 0
                breach, seen = iv2(ci, breach_field, 3), iv2(ix, IntField.IN_BREACH, 3)
                new = iv2(ix, IntField.NEW_BREACH, 3)
                for i in range(n):
                    for c in range(3):
                        new[i, c] = 1 if breach[i, c] and not seen[i, c] else 0
                        if new[i, c]:
                            code |= Code.NEW_BREACH | (Code.STOP if qp[_STOP] else 0)
                if not _mix_and_command(f, ix, ctrl):
                    return code | Code.BAD_THRUST
                t0 = lap(prof, _P_MIX, t0) if profiled else 0
                _applied_wrench(f, ix, ctrl, act)
                commit(fv2(f, ix, Field.APPLIED, 4), rot, cf, ci)
                for i in range(n):
                    for c in range(3):
                        seen[i, c] |= breach[i, c]
                t0 = lap(prof, _P_COMMIT, t0) if profiled else 0
            _truth(f, ix, b, qp[_PER_DRONE], qp[_WIND], rotor_force)
            t0 = lap(prof, _P_TRUTH, t0) if profiled else 0
            if log_now:
                _log_row(f, ix, cf, ci, b, log[row], rotor_force, ctrl, act)
                qp[_ROW] = row + 1
            t0 = lap(prof, _P_LOG, t0) if profiled else 0
            if not wrench_route or k == qp[_STEPS] or code & Code.STOP:
                truth_to_xfrc(iv1(ix, IntField.BODY_IDS), fv2(f, ix, Field.FORCE_WORLD, 3),
                              fv2(f, ix, Field.TORQUE_WORLD, 3), xfrc)  # fmt: skip
            else:
                _rotors(f, ix, ctrl, act, xfrc)
            if profiled and t0:
                prof[-1] = lap(prof, _P_APPLY, t0)
            return code

        # A name of its own per controller and variant: numba names compiled code after the
        # qualname and a per-process counter, so two kernels cached by different processes
        # could otherwise carry one symbol, and a process loading both would run one body for
        # both (numba issue #10486).
        closed_loop_step.__qualname__ = f"closed_loop_step__{tag}"
        return closed_loop_step

    return make


_KERNELS: dict[tuple[str, str, bool], CompiledStep] = {}


def kernel_for(compiled: CompiledController, profiled: bool = False) -> CompiledStep:
    """The closed-loop kernel for a controller's compiled step (made once per process);
    ``profiled``: the kernel with the laps of ``ppfc-mj bench --profile`` (without, they are
    compiled out)."""
    key = (compiled.compute.__module__, compiled.compute.__qualname__, profiled)
    if key not in _KERNELS:
        _KERNELS[key] = CompiledStep(
            _make(
                compiled.compute,
                compiled.commit,
                int(compiled.breach),
                -1 if compiled.coupled is None else int(compiled.coupled),
                profiled,
            ),  # fmt: skip
            "closed-loop kernel" + (" (profiled)" if profiled else ""),
            sys.modules[__name__],
            sys.modules[compiled.compute.__module__],
        )
    return _KERNELS[key]
