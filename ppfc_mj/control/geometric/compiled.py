"""The geometric controller's compiled step: the loops of :mod:`.controller`, calling the same
laws on scalars.

:func:`compute` does, drone by drone, what
:class:`~ppfc_mj.control.geometric.controller.GeometricController` does on whole arrays, through
the same law functions; only the inverse coupling's products differ in algorithm (sparse CSR and
LU here, dense ``H`` and ``H^-1`` there; :mod:`ppfc_mj.control.laws.coupling`). Its buffers
(:func:`pack`) are filled from a numpy controller, so both backends start from the same objects.
"""

from __future__ import annotations

from ppfc_mj.control.cascade import compiled as cascade
from ppfc_mj.control.cascade.compiled import IntField, IntParam, Param
from ppfc_mj.control.laws.attitude import euler_rates_to_body
from ppfc_mj.control.laws.cascade import cascade_thrust
from ppfc_mj.control.laws.command_filter import filter_step
from ppfc_mj.control.laws.geometric import (
    body_columns,
    command_frame,
    desired_frame,
    formation_pd,
    geometric_moment,
)
from ppfc_mj.control.laws.position import limit_thrust_vector, virtual_input
from ppfc_mj.jitkit import Layout, fv1, fv2, iv1
from ppfc_mj.lawkit import compiled_part
from ppfc_mj.rotation import rotation_to_euler

__all__ = ["Field", "IntField", "Param", "IntParam", "pack", "compute", "commit", "COMPILED"]


Field = cascade.extend("GeometricField", "KX", "KV", "KR", "KOMEGA", "ATTITUDE_ERROR")
"""The cascades' float fields (:class:`ppfc_mj.control.cascade.compiled.Field`), then the gains
and the attitude error; ``FILT_*`` filter the three components of the thrust vector."""


def pack(ctrl) -> Layout:
    """The buffers of ``ctrl`` (a reset :class:`GeometricController`): the shared layout and
    coupling, then the gains."""
    own = (
        (Field.KX, ctrl.kx),
        (Field.KV, ctrl.kv),
        (Field.KR, ctrl.kr),
        (Field.KOMEGA, ctrl.komega),
    )
    return cascade.pack(ctrl, Field, own, settings=ctrl.params, filter_width=3)


@compiled_part
def _position_law(t, x_d, v_d, pos, vel, received, cf, ci):
    """``E = H X_tilde``, the funnel and the breach flags (the cascades' loop), ``E_ddot = -kx E
    - kv E_dot``, then ``X_tilde_ddot = H^-1 E_ddot`` (into ``COUPLED``; distributed: from
    ``received``)."""
    cascade.formation_error(t, x_d, v_d, pos, vel, received, cf, ci)
    n = iv1(ci, IntField.PAR)[IntParam.N]
    err, err_dot = fv2(cf, ci, Field.FORMATION_ERROR, 3), fv2(cf, ci, Field.ERR_DOT, 3)
    kx, kv, e_ddot = (
        fv2(cf, ci, Field.KX, 3),
        fv2(cf, ci, Field.KV, 3),
        fv2(cf, ci, Field.E_DDOT, 3),
    )
    for i in range(n):
        for k in range(3):
            e_ddot[i, k] = formation_pd(err[i, k], err_dot[i, k], kx[i, k], kv[i, k])
    cascade.couple(received, cf, ci)


@compiled_part
def _write_euler(out, frame):
    """ZYX Euler angles of ``R = [b1 b2 b3]`` into ``out[0:3]``."""
    b1, b2, b3 = frame
    out[0], out[1], out[2] = rotation_to_euler(b1[0], b1[1], b1[2], b2[2], b3[2])


@compiled_part
def compute(t, x_d, v_d, a_d, yaw_d, pos, vel, euler, rate, rot, received, wrench, cf, ci):
    """:meth:`GeometricController.compute` (see
    :class:`~ppfc_mj.control.base.CompiledController`)."""
    par, qp = fv1(cf, ci, Field.PAR), iv1(ci, IntField.PAR)
    n, first = qp[IntParam.N], qp[IntParam.STARTED] == 0
    _position_law(t, x_d, v_d, pos, vel, received, cf, ci)
    coupled, mass = fv2(cf, ci, Field.COUPLED, 3), fv1(cf, ci, Field.MASS)
    min_uz, inertia = fv1(cf, ci, Field.MIN_UZ), fv2(cf, ci, Field.INERTIA, 3)
    kr, komega = fv2(cf, ci, Field.KR, 3), fv2(cf, ci, Field.KOMEGA, 3)
    fv_, fr = fv2(cf, ci, Field.FILT_VALUE, 3), fv2(cf, ci, Field.FILT_RATE, 3)
    fa = fv2(cf, ci, Field.FILT_ACCEL, 3)
    euler_d, command = fv2(cf, ci, Field.EULER_DESIRED, 3), fv2(cf, ci, Field.EULER_COMMAND, 3)
    att_err = fv2(cf, ci, Field.ATTITUDE_ERROR, 3)
    g, max_tan, dt = par[Param.GRAVITY], par[Param.MAX_TAN], par[Param.DT]
    wn, zeta = par[Param.FILT_WN], par[Param.FILT_ZETA]
    mode = int(par[Param.THRUST_MAP])
    for i in range(n):
        m = mass[i]
        dx, dy, dz = cascade.observer_estimate(i, vel, first, cf, ci)
        ux = virtual_input(a_d[i, 0], coupled[i, 0], 0.0, dx, 0.0, m)
        uy = virtual_input(a_d[i, 1], coupled[i, 1], 0.0, dy, 0.0, m)
        uz = virtual_input(a_d[i, 2], coupled[i, 2], 0.0, dz, g, m)
        ux, uy, uz = limit_thrust_vector(ux, uy, uz, min_uz[i], max_tan)
        u = cascade.safe_flyable(i, ux, uy, uz, m, min_uz[i], max_tan, pos, vel, cf, ci)
        r = body_columns(rot[i])
        wrench[i, 0] = cascade_thrust(u[0], u[1], u[2], r[2][0], r[2][1], r[2][2], mode)
        for k in range(3):
            if first:  # the filter starts at rest on the first command
                fv_[i, k], fr[i, k] = u[k], 0.0
            fv_[i, k], fr[i, k], fa[i, k] = filter_step(fv_[i, k], fr[i, k], u[k], wn, zeta, dt)
        frame, omega_d, omega_d_dot = desired_frame(
            (fv_[i, 0], fv_[i, 1], fv_[i, 2]), (fr[i, 0], fr[i, 1], fr[i, 2]),
            (fa[i, 0], fa[i, 1], fa[i, 2]), yaw_d[i, 0], yaw_d[i, 1], yaw_d[i, 2],
        )  # fmt: skip
        _write_euler(euler_d[i], frame)
        _write_euler(command[i], command_frame(u, yaw_d[i, 0]))
        omega = euler_rates_to_body(euler[i, 0], euler[i, 1], rate[i, 0], rate[i, 1], rate[i, 2])
        moment, e_r, _ = geometric_moment(
            r, frame, omega, omega_d, omega_d_dot,
            (inertia[i, 0], inertia[i, 1], inertia[i, 2]), (kr[i, 0], kr[i, 1], kr[i, 2]),
            (komega[i, 0], komega[i, 1], komega[i, 2]),
        )  # fmt: skip
        for k in range(3):
            wrench[i, 1 + k] = moment[k]
            att_err[i, k] = e_r[k]
    qp[IntParam.STARTED] = 1


commit = cascade.no_state  # the observer's state only


COMPILED = cascade.compiled_controller(Field, pack, compute, attitude_error=Field.ATTITUDE_ERROR)
