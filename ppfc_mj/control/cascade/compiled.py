"""The baselines' compiled step: their shared buffer layout and loops (the cascades' and, for
its formation error and coupling, the geometric controller's).

:func:`formation_error`, :func:`wrench_from_demand` and :func:`body_torque` do, drone by drone
and axis by axis, what :class:`~ppfc_mj.control.cascade.CascadeController` does on arrays,
through the same laws; a baseline's ``compute`` calls them around the loops of its own law
(``ppfc_mj.control.pid.compiled``, ``ppfc_mj.control.smc.compiled``). The inverse coupling's
products use the sparse CSR and LU forms of :mod:`ppfc_mj.control.laws.coupling` (dense ``H``
and ``H^-1`` on numpy: equal up to rounding); the distributed coupling is the same laws on both
backends, from the ``received`` sums of the channel.

Layout: :class:`Field` are the float fields every cascade has; a baseline appends its own with
:func:`extend` (the shared loops only see these first ones, whose numbers do not change).
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import IntEnum
from typing import Any

from ppfc_mj.control.base import CompiledController, required_telemetry_fields
from ppfc_mj.control.laws.attitude import rigid_body_torque
from ppfc_mj.control.laws.cascade import cascade_thrust
from ppfc_mj.control.laws.command_filter import filter_step
from ppfc_mj.control.laws.coupling import (
    SparseCoupling,
    csr_matvec3,
    distributed_couple3,
    distributed_errors3,
    lu_solve3,
)
from ppfc_mj.control.laws.funnel import funnel_value
from ppfc_mj.control.laws.observer import (
    discrete_gain,
    observer_advance,
    thrust_accel,
)
from ppfc_mj.control.laws.observer import observer_estimate as ndo_estimate
from ppfc_mj.control.laws.position import desired_roll_pitch, limit_thrust_vector, virtual_input
from ppfc_mj.control.safety.compiled import filter_on, safe_change
from ppfc_mj.jitkit import Layout, fv1, fv2, iv1, iv2
from ppfc_mj.lawkit import compiled_part

__all__ = [
    "Param",
    "IntParam",
    "Field",
    "IntField",
    "extend",
    "pack",
    "formation_error",
    "couple",
    "wrench_from_demand",
    "body_torque",
    "no_state",
    "compiled_controller",
    "safe_flyable",
    "observer_estimate",
    "observer_commit",
]


class Param(IntEnum):
    """Scalars in ``Field.PAR``."""

    DT, GRAVITY, MAX_TAN, FILT_WN, FILT_ZETA, THRUST_MAP, OBS_ON, OBS_GAIN = range(8)


class IntParam(IntEnum):
    """Scalars in ``IntField.PAR``."""

    N, STARTED, DISTRIBUTED = range(3)


class Field(IntEnum):
    """The float fields of every cascade, ``(n, 3)`` unless :func:`pack` says otherwise."""

    PAR, MASS, INERTIA, MIN_UZ, RHO0, RHO_INF, DECAY = range(7)
    H_VAL, L_VAL, U_VAL, DIAG = range(7, 11)
    X_TILDE, X_TILDE_DOT, FORMATION_ERROR, ERR_DOT, FUNNEL, IOTA = range(11, 17)
    E_DDOT, COUPLED, Y = range(17, 20)
    FILT_VALUE, FILT_RATE, FILT_ACCEL, EULER_COMMAND, EULER_DESIRED = range(20, 25)
    RATE_D, ACCEL_D, ALPHA = range(25, 28)
    SAFE_PAR, SAFE_DRONES, SAFE_OBSTACLES, SAFE_ROWS, SAFE_LAM, SAFE_WORK = range(28, 34)
    FILTER_CORRECTION, FILTER_ACTIVE, BARRIER_MIN, FILTER_STATUS, FILTER_SOURCE = range(34, 39)
    LIMITED, OBS_XI, OBS_DHAT = range(39, 42)  # thrust vector cut (1/0); the observer's xi, D_hat


class IntField(IntEnum):
    """Int fields."""

    PAR = 0
    H_PTR, H_IDX, L_PTR, L_IDX, U_PTR, U_IDX = range(1, 7)
    BREACH = 7


def extend(name: str, *own: str) -> Any:
    """An ``IntEnum`` with every :class:`Field` (same numbers) followed by ``own``, ``(n, 3)``
    fields of a baseline's law (gains, states, telemetry)."""
    members = [(m.name, int(m)) for m in Field]
    members += [(label, len(Field) + k) for k, label in enumerate(own)]
    return IntEnum(name, members)


def pack(
    ctrl: Any,
    fields: Any,
    own: Sequence[tuple[Any, Any]] = (),
    settings: Any = None,
    filter_width: int = 2,
) -> Layout:
    """The buffers of ``ctrl`` (a reset baseline) with the float fields ``fields`` (from
    :func:`extend`): the shared parameters and the sparse coupling, then the baseline's ``own``
    ``(field, value)`` pairs (its gains and initial states). ``settings`` holds
    ``filter_frequency`` and ``filter_damping`` (default ``ctrl.settings``); the command filter
    smooths ``filter_width`` values per drone (the cascades' roll and pitch: 2; the geometric
    controller's thrust vector: 3)."""
    n = ctrl.n_drones
    distributed = ctrl.formation.distributed
    coupling = SparseCoupling.of(ctrl.topology.coupling, distributed)
    coupling_floats, coupling_ints = coupling.shapes(fields, IntField)
    safety = ctrl.safety_buffers()
    floats = {field: (n, 3) for field in fields}
    floats.update(
        {
            fields.PAR: (len(Param),),
            fields.MASS: (n,),
            fields.MIN_UZ: (n,),
            **coupling_floats,
            fields.FILT_VALUE: (n, filter_width),
            fields.FILT_RATE: (n, filter_width),
            fields.FILT_ACCEL: (n, filter_width),
            **safety.shapes(fields),
        }
    )
    ints = {IntField.PAR: (len(IntParam),), IntField.BREACH: (n, 3), **coupling_ints}
    b = Layout(floats, ints)
    s = ctrl.settings if settings is None else settings
    par = b.fv(fields.PAR)
    par[Param.DT], par[Param.GRAVITY], par[Param.MAX_TAN] = ctrl.dt, ctrl.gravity, ctrl.max_tan
    par[Param.FILT_WN], par[Param.FILT_ZETA] = s.filter_frequency, s.filter_damping
    par[Param.THRUST_MAP], par[Param.OBS_ON] = s.thrust_code, float(s.observer)
    par[Param.OBS_GAIN] = discrete_gain(s.observer_gain, ctrl.dt)
    b.iv(IntField.PAR)[IntParam.N] = n
    b.iv(IntField.PAR)[IntParam.DISTRIBUTED] = distributed
    for field, value in (
        (fields.MASS, ctrl.mass),
        (fields.INERTIA, ctrl.inertia),
        (fields.MIN_UZ, ctrl.min_uz),
        (fields.RHO0, ctrl.funnel.rho0),
        (fields.RHO_INF, ctrl.funnel.rho_inf),
        (fields.DECAY, ctrl.funnel.decay),
        *own,
    ):
        b.fv(field)[...] = value
    coupling.fill(b, fields, IntField)
    safety.fill(b, fields)
    return b


@compiled_part
def formation_error(t, x_d, v_d, pos, vel, received, cf, ci):
    """``E = H X_tilde``, ``E_dot`` (distributed: each drone's own, from ``received``), the
    funnel ``rho``, ``iota = E / rho`` and the breach flags ``|iota| >= 1``."""
    qp = iv1(ci, IntField.PAR)
    n = qp[IntParam.N]
    x_tilde, x_tilde_dot = fv2(cf, ci, Field.X_TILDE, 3), fv2(cf, ci, Field.X_TILDE_DOT, 3)
    for i in range(n):
        for k in range(3):
            x_tilde[i, k] = pos[i, k] - x_d[i, k]
            x_tilde_dot[i, k] = vel[i, k] - v_d[i, k]
    err, err_dot = fv2(cf, ci, Field.FORMATION_ERROR, 3), fv2(cf, ci, Field.ERR_DOT, 3)
    if qp[IntParam.DISTRIBUTED]:
        distributed_errors3(fv1(cf, ci, Field.DIAG), x_tilde, x_tilde_dot, received, err, err_dot)
    else:
        h_ptr, h_idx = iv1(ci, IntField.H_PTR), iv1(ci, IntField.H_IDX)
        h_val = fv1(cf, ci, Field.H_VAL)
        csr_matvec3(h_ptr, h_idx, h_val, x_tilde, err)
        csr_matvec3(h_ptr, h_idx, h_val, x_tilde_dot, err_dot)
    rho0, rho_inf = fv2(cf, ci, Field.RHO0, 3), fv2(cf, ci, Field.RHO_INF, 3)
    decay, rho_t = fv2(cf, ci, Field.DECAY, 3), fv2(cf, ci, Field.FUNNEL, 3)
    iota, breach = fv2(cf, ci, Field.IOTA, 3), iv2(ci, IntField.BREACH, 3)
    for i in range(n):
        for k in range(3):
            rho = funnel_value(rho0[i, k], rho_inf[i, k], decay[i, k], t)[0]
            rho_t[i, k] = rho
            iota[i, k] = err[i, k] / rho
            breach[i, k] = 1 if abs(iota[i, k]) >= 1.0 else 0


@compiled_part
def couple(received, cf, ci):
    """``X_tilde_ddot_des = H^-1 E_ddot_des``: ``Field.E_DDOT`` into ``Field.COUPLED`` (LU;
    distributed: each drone's own, from ``received``)."""
    e_ddot, coupled = fv2(cf, ci, Field.E_DDOT, 3), fv2(cf, ci, Field.COUPLED, 3)
    if iv1(ci, IntField.PAR)[IntParam.DISTRIBUTED]:
        distributed_couple3(fv1(cf, ci, Field.DIAG), e_ddot, received, coupled)
        return
    lu_solve3(iv1(ci, IntField.L_PTR), iv1(ci, IntField.L_IDX), fv1(cf, ci, Field.L_VAL),
              iv1(ci, IntField.U_PTR), iv1(ci, IntField.U_IDX), fv1(cf, ci, Field.U_VAL),
              fv1(cf, ci, Field.DIAG), e_ddot, fv2(cf, ci, Field.Y, 3), coupled)  # fmt: skip


@compiled_part
def safe_flyable(i, ux, uy, uz, mass, min_uz, max_tan, pos, vel, cf, ci):
    """Drone ``i``'s flyable thrust vector through the safety filter where the run has it
    (:mod:`ppfc_mj.control.safety`), limited again where the filter changed it."""
    if not filter_on(cf, ci, Field.SAFE_PAR):
        return ux, uy, uz
    dx, dy, dz = safe_change(i, ux, uy, uz, mass, min_uz, max_tan, pos, vel, cf, ci,
                             Field.SAFE_PAR)  # fmt: skip
    if dx == 0.0 and dy == 0.0 and dz == 0.0:
        return ux, uy, uz
    return limit_thrust_vector(ux + dx, uy + dy, uz + dz, min_uz, max_tan)


@compiled_part
def observer_estimate(i, vel, first, cf, ci):
    """Drone ``i``'s position disturbance estimate ``D_hat = K_d (v - xi)`` (zeros with the
    observer off; ``xi(0) = v(0)`` on the first step), kept for :func:`observer_commit`."""
    xi, d_hat = fv2(cf, ci, Field.OBS_XI, 3), fv2(cf, ci, Field.OBS_DHAT, 3)
    par = fv1(cf, ci, Field.PAR)
    if par[Param.OBS_ON] == 0.0:
        return 0.0, 0.0, 0.0
    for k in range(3):
        if first:
            xi[i, k] = vel[i, k]
        d_hat[i, k] = ndo_estimate(par[Param.OBS_GAIN], vel[i, k], xi[i, k])
    return d_hat[i, 0], d_hat[i, 1], d_hat[i, 2]


@compiled_part
def observer_commit(applied, rot, cf, ci):
    """``commit`` of the observer: ``xi += dt (U1 R e3 / m - g e3 + D_hat)`` with the applied
    thrust and the measured ``R e3`` (nothing with the observer off)."""
    par = fv1(cf, ci, Field.PAR)
    if par[Param.OBS_ON] == 0.0:
        return
    n, dt, g = iv1(ci, IntField.PAR)[IntParam.N], par[Param.DT], par[Param.GRAVITY]
    xi, d_hat = fv2(cf, ci, Field.OBS_XI, 3), fv2(cf, ci, Field.OBS_DHAT, 3)
    mass = fv1(cf, ci, Field.MASS)
    for i in range(n):
        for k in range(3):
            fall = g if k == 2 else 0.0
            a_model = thrust_accel(applied[i, 0], rot[i, k, 2], mass[i], fall, 0.0)
            xi[i, k] = observer_advance(xi[i, k], a_model, d_hat[i, k], dt)


@compiled_part
def wrench_from_demand(a_d, yaw_d, pos, vel, rot, received, wrench, cf, ci):
    """From ``E_ddot_des`` (``Field.E_DDOT``): ``H^-1 E_ddot_des`` (:func:`couple`), the
    flyable thrust vector (with the observer's ``D_hat``, through the safety filter,
    :func:`safe_flyable`: the measured ``pos``, ``vel``; ``Field.LIMITED`` where it was cut),
    ``U1`` of ``controller.thrust_mapping`` into ``wrench[:, 0]``, the roll/pitch command, the
    command filter, and the desired Euler angles, rates and accelerations the attitude law
    tracks."""
    par, qp = fv1(cf, ci, Field.PAR), iv1(ci, IntField.PAR)
    n = qp[IntParam.N]
    couple(received, cf, ci)
    coupled = fv2(cf, ci, Field.COUPLED, 3)
    mass, min_uz = fv1(cf, ci, Field.MASS), fv1(cf, ci, Field.MIN_UZ)
    fv_, fr = fv2(cf, ci, Field.FILT_VALUE, 2), fv2(cf, ci, Field.FILT_RATE, 2)
    fa, command = fv2(cf, ci, Field.FILT_ACCEL, 2), fv2(cf, ci, Field.EULER_COMMAND, 3)
    euler_d, rate_d = fv2(cf, ci, Field.EULER_DESIRED, 3), fv2(cf, ci, Field.RATE_D, 3)
    accel_d = fv2(cf, ci, Field.ACCEL_D, 3)
    g, max_tan, dt = par[Param.GRAVITY], par[Param.MAX_TAN], par[Param.DT]
    wn, zeta, first = par[Param.FILT_WN], par[Param.FILT_ZETA], qp[IntParam.STARTED] == 0
    mode, limited = int(par[Param.THRUST_MAP]), fv2(cf, ci, Field.LIMITED, 3)
    for i in range(n):
        m = mass[i]
        dx, dy, dz = observer_estimate(i, vel, first, cf, ci)
        ux0 = virtual_input(a_d[i, 0], coupled[i, 0], 0.0, dx, 0.0, m)
        uy0 = virtual_input(a_d[i, 1], coupled[i, 1], 0.0, dy, 0.0, m)
        uz0 = virtual_input(a_d[i, 2], coupled[i, 2], 0.0, dz, g, m)
        ux, uy, uz = limit_thrust_vector(ux0, uy0, uz0, min_uz[i], max_tan)
        ux, uy, uz = safe_flyable(i, ux, uy, uz, m, min_uz[i], max_tan, pos, vel, cf, ci)
        cut = 1.0 if (ux != ux0 or uy != uy0 or uz != uz0) else 0.0
        limited[i, 0] = limited[i, 1] = limited[i, 2] = cut
        wrench[i, 0] = cascade_thrust(ux, uy, uz, rot[i, 0, 2], rot[i, 1, 2], rot[i, 2, 2], mode)
        phi_c, theta_c = desired_roll_pitch(ux, uy, uz, yaw_d[i, 0])
        command[i, 0], command[i, 1], command[i, 2] = phi_c, theta_c, yaw_d[i, 0]
        if first:
            fv_[i, 0], fv_[i, 1] = phi_c, theta_c
            fr[i, 0] = fr[i, 1] = fa[i, 0] = fa[i, 1] = 0.0
        for k in range(2):
            fv_[i, k], fr[i, k], fa[i, k] = filter_step(fv_[i, k], fr[i, k], command[i, k], wn,
                                                        zeta, dt)  # fmt: skip
            euler_d[i, k], rate_d[i, k], accel_d[i, k] = fv_[i, k], fr[i, k], fa[i, k]
        euler_d[i, 2], rate_d[i, 2], accel_d[i, 2] = yaw_d[i, 0], yaw_d[i, 1], yaw_d[i, 2]
    qp[IntParam.STARTED] = 1


@compiled_part
def body_torque(euler, rate, wrench, cf, ci):
    """``wrench[:, 1:]``: the rigid-body torque of the attitude law's ``alpha``
    (``Field.ALPHA``) with the nominal inertia."""
    n = iv1(ci, IntField.PAR)[IntParam.N]
    alpha, inertia = fv2(cf, ci, Field.ALPHA, 3), fv2(cf, ci, Field.INERTIA, 3)
    for i in range(n):
        wrench[i, 1], wrench[i, 2], wrench[i, 3] = rigid_body_torque(
            alpha[i, 0], alpha[i, 1], alpha[i, 2], euler[i, 0], euler[i, 1], rate[i, 0],
            rate[i, 1], rate[i, 2], inertia[i, 0], inertia[i, 1], inertia[i, 2],
        )  # fmt: skip


@compiled_part
def no_state(applied, rot, cf, ci):
    """``commit`` of a baseline without states of its own: the observer's only."""
    observer_commit(applied, rot, cf, ci)


def compiled_controller(
    fields: Any, pack: Any, compute: Any, commit: Any = no_state, **own: Any
) -> CompiledController:
    """A cascade-layout baseline's :class:`CompiledController`: its ``pack``, ``compute`` and
    ``commit``, the required telemetry and its ``own`` series (name -> field of ``fields``),
    the cascade's breach flags and coupled accelerations."""
    return CompiledController(
        pack=pack,
        compute=compute,
        commit=commit,
        telemetry=required_telemetry_fields(fields, **own),
        breach=IntField.BREACH,
        coupled=fields.COUPLED,
        safety=fields.SAFE_PAR,
    )
