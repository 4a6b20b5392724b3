"""The PPF controller's compiled step: the loops of :mod:`.controller`, calling the same laws.

:func:`compute` and :func:`commit` do, drone by drone and axis by axis, what
:class:`~ppfc_mj.control.ppfc.controller.PPFController` does on whole arrays, through the same law
functions; only the inverse coupling's products differ in algorithm (sparse CSR and LU here,
dense ``H`` and ``H^-1`` there; the distributed coupling is the same laws on both:
:mod:`ppfc_mj.control.laws.coupling`). Its buffers (:func:`pack`) are filled from a numpy
controller, so both backends start from the same objects.

Buffer fields: :class:`Field` (float) and :class:`IntField` (int); scalars in ``Field.PAR``
(:class:`Param`) and ``IntField.PAR`` (:class:`IntParam`).
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from ppfc_mj.control.base import CompiledController, required_telemetry_fields
from ppfc_mj.control.laws.attitude import (
    attitude_accel,
    gyroscopic,
    rigid_body_euler_accel,
    rigid_body_torque,
    wrap_angle,
)
from ppfc_mj.control.laws.command_filter import filter_step
from ppfc_mj.control.laws.coupling import (
    SparseCoupling,
    csr_matvec3,
    distributed_couple3,
    distributed_errors3,
    lu_solve3,
)
from ppfc_mj.control.laws.funnel import funnel_rates, funnel_value, transform_error
from ppfc_mj.control.laws.network import held_step, rbf_basis, rbf_weight_step
from ppfc_mj.control.laws.observer import (
    discrete_gain,
    observer_advance,
    observer_estimate,
    thrust_accel,
    torque_accel,
)
from ppfc_mj.control.laws.position import (
    collective_thrust,
    desired_roll_pitch,
    formation_accel_demand,
    limit_thrust_vector,
    literal_accel_demand,
    sliding_variable,
    virtual_input,
)
from ppfc_mj.control.safety.compiled import filter_on, safe_change
from ppfc_mj.jitkit import Layout, cycles, fv1, fv2, fv3, iv1, iv2, lap
from ppfc_mj.lawkit import compiled_part

__all__ = ["Field", "IntField", "Param", "IntParam", "pack", "compute", "commit", "COMPILED",
           "PARTS"]  # fmt: skip


class Param(IntEnum):
    """Scalars in ``Field.PAR``."""

    DT, GRAVITY, IOTA_MAX = 0, 1, 2
    BETA_POS, BETA_ATT, WIDTH_POS, WIDTH_ATT = 3, 4, 5, 6
    NET_SCALE, NET_GAMMA, NET_LEAK, NET_WIDTH_POS, NET_WIDTH_ATT = 7, 8, 9, 10, 11
    FILT_WN, FILT_ZETA, NET_STEP, MAX_TAN = 12, 13, 14, 15


class IntParam(IntEnum):
    """Scalars in ``IntField.PAR``."""

    N, J, OBS_ON, NET_ON, NORM, DISTRIBUTED, LITERAL, STARTED, MEASURED_YAW, RIGID = range(10)


class Field(IntEnum):
    """Float fields."""

    PAR = 0
    KP1, KP2, KA1, KA2, RHO0, RHO_INF, DECAY = 1, 2, 3, 4, 5, 6, 7
    MASS, INERTIA, OBS_GAIN_POS, OBS_GAIN_ATT, CENTRES_POS, CENTRES_ATT = 8, 9, 10, 11, 12, 13
    H_VAL, L_VAL, U_VAL, DIAG = 14, 15, 16, 17
    X_TILDE, X_TILDE_DOT, FORMATION_ERROR, ERR_DOT, FUNNEL, IOTA, EPS, SLIDING = range(18, 26)
    E_DDOT, DIRECT, COUPLED, Y = 26, 27, 28, 29
    XI_POS, DHAT_POS, XI_ATT, DHAT_ATT = 30, 31, 32, 33
    W_POS, W_ATT, PHI_POS, PHI_ATT, NN_POS, NN_ATT = 34, 35, 36, 37, 38, 39
    FILT_VALUE, FILT_RATE, FILT_ACCEL, EULER_DESIRED, S_POS, S_ATT, F2 = range(40, 47)
    EULER_COMMAND, MIN_UZ, ATT_ACCEL, SEEN_EULER, SEEN_RATE = 47, 48, 49, 50, 51
    SAFE_PAR, SAFE_DRONES, SAFE_OBSTACLES, SAFE_ROWS, SAFE_LAM, SAFE_WORK = range(52, 58)
    FILTER_CORRECTION, FILTER_ACTIVE, BARRIER_MIN, FILTER_STATUS, FILTER_SOURCE = range(58, 63)
    PROFILE = 63  # [on, cycles of each of PARTS] (ppfc-mj bench --profile)


PARTS = ("compute: formation error (H X_tilde)", "compute: funnel, transform, demand",
         "compute: coupling solve (H^-1)", "compute: networks' outputs",
         "compute: observers' estimates", "compute: thrust, safety filter, attitude law",
         "commit: observers", "commit: networks' weights")  # fmt: skip
"""The step's parts in ``Field.PROFILE``, in order."""
(_P_ERROR, _P_FUNNEL, _P_SOLVE, _P_NETWORKS, _P_OBSERVERS, _P_ATTITUDE, _P_COMMIT_OBS,
 _P_COMMIT_NET) = range(len(PARTS))  # fmt: skip


class IntField(IntEnum):
    """Int fields."""

    PAR = 0
    H_PTR, H_IDX, L_PTR, L_IDX, U_PTR, U_IDX = range(1, 7)
    BREACH = 7


def pack(ctrl) -> Layout:
    """The buffers of ``ctrl`` (a reset :class:`PPFController`): parameters, sparse coupling."""
    g, net, n = ctrl.gains, ctrl.gains.network, ctrl.n_drones
    j = net.n_nodes
    coupling = SparseCoupling.of(ctrl.topology.coupling, g.coupling == "distributed")
    coupling_floats, coupling_ints = coupling.shapes(Field, IntField)
    safety = ctrl.safety_buffers()
    n3 = (n, 3)
    floats = {field: n3 for field in Field}
    floats.update(
        {
            Field.PAR: (len(Param),),
            Field.MASS: (n,),
            Field.MIN_UZ: (n,),
            Field.CENTRES_POS: (j,),
            Field.CENTRES_ATT: (j,),
            **coupling_floats,
            Field.W_POS: (n, j, 3),
            Field.W_ATT: (n, j, 3),
            Field.PHI_POS: (n, j),
            Field.PHI_ATT: (n, j),
            Field.FILT_VALUE: (n, 2),
            Field.FILT_RATE: (n, 2),
            Field.FILT_ACCEL: (n, 2),
            Field.PROFILE: (1 + len(PARTS),),
            **safety.shapes(Field),
        }
    )
    ints = {
        IntField.PAR: (len(IntParam),),
        IntField.BREACH: n3,
        **coupling_ints,
    }
    b = Layout(floats, ints)
    par, qp = b.fv(Field.PAR), b.iv(IntField.PAR)
    par[Param.DT], par[Param.GRAVITY], par[Param.IOTA_MAX] = ctrl.dt, ctrl.gravity, g.breach_clamp
    par[Param.BETA_POS], par[Param.BETA_ATT] = g.beta_position, g.beta_attitude
    par[Param.WIDTH_POS], par[Param.WIDTH_ATT] = g.width_position, g.width_attitude
    par[Param.NET_SCALE], par[Param.NET_GAMMA], par[Param.NET_LEAK] = (
        net.scale,
        net.gamma,
        net.leakage,
    )
    par[Param.NET_WIDTH_POS] = ctrl.net_position.width
    par[Param.NET_WIDTH_ATT] = ctrl.net_attitude.width
    par[Param.FILT_WN], par[Param.FILT_ZETA] = g.filter_frequency, g.filter_damping
    par[Param.NET_STEP] = held_step(np.float64(net.leakage), ctrl.dt)
    par[Param.MAX_TAN] = ctrl.max_tan
    qp[IntParam.N], qp[IntParam.J] = n, j
    qp[IntParam.OBS_ON], qp[IntParam.NET_ON] = g.observer_enabled, net.enabled
    qp[IntParam.NORM] = g.thrust_mode == "norm"
    qp[IntParam.DISTRIBUTED] = g.coupling == "distributed"
    qp[IntParam.LITERAL] = g.position_law == "literal"
    qp[IntParam.MEASURED_YAW] = g.roll_pitch_yaw == "measured"
    qp[IntParam.RIGID] = g.attitude_model == "rigid_body"
    for field, value in (
        (Field.KP1, ctrl.kp1),
        (Field.KP2, ctrl.kp2),
        (Field.KA1, ctrl.ka1),
        (Field.KA2, ctrl.ka2),
        (Field.RHO0, ctrl.funnel.rho0),
        (Field.RHO_INF, ctrl.funnel.rho_inf),
        (Field.DECAY, ctrl.funnel.decay),
        (Field.MASS, ctrl.mass),
        (Field.MIN_UZ, ctrl.min_uz),
        (Field.INERTIA, ctrl.inertia),
        (Field.OBS_GAIN_POS, discrete_gain(np.asarray(g.observer_gain_position), ctrl.dt)),
        (Field.OBS_GAIN_ATT, discrete_gain(np.asarray(g.observer_gain_attitude), ctrl.dt)),
        (Field.CENTRES_POS, ctrl.net_position.centres),
        (Field.CENTRES_ATT, ctrl.net_attitude.centres),
    ):
        b.fv(field)[...] = value
    coupling.fill(b, Field, IntField)
    safety.fill(b, Field)
    return b


@compiled_part
def _position_law(t, x_d, v_d, pos, vel, received, cf, ci):
    """``E = H X_tilde``, the funnel and the breach flags, the error transform, ``S`` and the
    ``E_ddot`` demand, then ``X_tilde_ddot = H^-1 E_ddot`` (the literal law's direct part is
    added by :func:`compute`); distributed, each drone's own from ``received``."""
    par, qp = fv1(cf, ci, Field.PAR), iv1(ci, IntField.PAR)
    n, prof = qp[IntParam.N], fv1(cf, ci, Field.PROFILE)
    t0 = cycles() if prof[0] != 0.0 else 0
    x_tilde, x_tilde_dot = fv2(cf, ci, Field.X_TILDE, 3), fv2(cf, ci, Field.X_TILDE_DOT, 3)
    err, err_dot = fv2(cf, ci, Field.FORMATION_ERROR, 3), fv2(cf, ci, Field.ERR_DOT, 3)
    for i in range(n):
        for k in range(3):
            x_tilde[i, k] = pos[i, k] - x_d[i, k]
            x_tilde_dot[i, k] = vel[i, k] - v_d[i, k]
    diag, distributed = fv1(cf, ci, Field.DIAG), qp[IntParam.DISTRIBUTED] != 0
    if distributed:
        distributed_errors3(diag, x_tilde, x_tilde_dot, received, err, err_dot)
    else:
        h_ptr, h_idx = iv1(ci, IntField.H_PTR), iv1(ci, IntField.H_IDX)
        h_val = fv1(cf, ci, Field.H_VAL)
        csr_matvec3(h_ptr, h_idx, h_val, x_tilde, err)
        csr_matvec3(h_ptr, h_idx, h_val, x_tilde_dot, err_dot)
    t0 = lap(prof, _P_ERROR, t0)
    kp1, kp2 = fv2(cf, ci, Field.KP1, 3), fv2(cf, ci, Field.KP2, 3)
    rho0, rho_inf = fv2(cf, ci, Field.RHO0, 3), fv2(cf, ci, Field.RHO_INF, 3)
    decay = fv2(cf, ci, Field.DECAY, 3)
    rho_t, iota_t = fv2(cf, ci, Field.FUNNEL, 3), fv2(cf, ci, Field.IOTA, 3)
    eps_t, s_t = fv2(cf, ci, Field.EPS, 3), fv2(cf, ci, Field.SLIDING, 3)
    e_ddot, direct = fv2(cf, ci, Field.E_DDOT, 3), fv2(cf, ci, Field.DIRECT, 3)
    s_pos, breach = fv2(cf, ci, Field.S_POS, 3), iv2(ci, IntField.BREACH, 3)
    beta, width, iota_max = par[Param.BETA_POS], par[Param.WIDTH_POS], par[Param.IOTA_MAX]
    literal = qp[IntParam.LITERAL] != 0
    for k in range(3):
        last0 = last_inf = last_decay = np.nan  # drones with equal funnels share its values
        rho = rho_dot = eta = eta_dot = 0.0
        for i in range(n):
            if rho0[i, k] != last0 or rho_inf[i, k] != last_inf or decay[i, k] != last_decay:
                last0, last_inf, last_decay = rho0[i, k], rho_inf[i, k], decay[i, k]
                rho, rho_dot, rho_ddot = funnel_value(last0, last_inf, last_decay, t)
                eta, eta_dot = funnel_rates(rho, rho_dot, rho_ddot)
            e, ed = err[i, k], err_dot[i, k]
            rho_t[i, k] = rho
            iota_t[i, k] = e / rho
            breach[i, k] = 1 if abs(iota_t[i, k]) >= 1.0 else 0
            _, eps, eps_dot, r, mu = transform_error(e, ed, rho, rho_dot, eta, eta_dot, iota_max)
            s = sliding_variable(kp1[i, k], eps, eps_dot)
            eps_t[i, k], s_t[i, k], s_pos[i, k] = eps, s, r * s
            if literal:
                e_ddot[i, k], direct[i, k] = literal_accel_demand(
                    s, eps_dot, r, mu, kp1[i, k], kp2[i, k], beta, width
                )
            else:
                e_ddot[i, k] = formation_accel_demand(
                    s, eps_dot, r, mu, kp1[i, k], kp2[i, k], beta, width
                )
                direct[i, k] = 0.0
    t0 = lap(prof, _P_FUNNEL, t0)
    coupled, y = fv2(cf, ci, Field.COUPLED, 3), fv2(cf, ci, Field.Y, 3)
    if distributed:  # each drone divides by h_ii and uses its neighbours' last values
        distributed_couple3(diag, e_ddot, received, coupled)
    else:
        lu_solve3(iv1(ci, IntField.L_PTR), iv1(ci, IntField.L_IDX), fv1(cf, ci, Field.L_VAL),
                  iv1(ci, IntField.U_PTR), iv1(ci, IntField.U_IDX), fv1(cf, ci, Field.U_VAL),
                  diag, e_ddot, y, coupled)  # fmt: skip
    lap(prof, _P_SOLVE, t0)


@compiled_part
def _network_output(z, centres, width, scale, phi, weights, out):
    """``Phi(Z)`` and the output ``W^T Phi / L`` of every drone's network, node by node."""
    for i in range(out.shape[0]):
        for j in range(centres.shape[0]):
            phi[i, j] = rbf_basis(z[i, 0], z[i, 1], z[i, 2], centres[j], width)
        for k in range(3):
            acc = phi[i, 0] * weights[i, 0, k]
            for j in range(1, centres.shape[0]):
                acc += phi[i, j] * weights[i, j, k]
            out[i, k] = acc / scale


@compiled_part
def _networks_and_observers(vel, rate, cf, ci):
    """Network outputs ``W^T Phi / L`` and observer estimates (both start on the first call)."""
    par, qp = fv1(cf, ci, Field.PAR), iv1(ci, IntField.PAR)
    n, nodes, prof = qp[IntParam.N], qp[IntParam.J], fv1(cf, ci, Field.PROFILE)
    t0 = cycles() if prof[0] != 0.0 else 0
    if qp[IntParam.NET_ON]:
        scale = par[Param.NET_SCALE]
        _network_output(vel, fv1(cf, ci, Field.CENTRES_POS), par[Param.NET_WIDTH_POS], scale,
                        fv2(cf, ci, Field.PHI_POS, nodes), fv3(cf, ci, Field.W_POS, nodes, 3),
                        fv2(cf, ci, Field.NN_POS, 3))  # fmt: skip
        _network_output(rate, fv1(cf, ci, Field.CENTRES_ATT), par[Param.NET_WIDTH_ATT], scale,
                        fv2(cf, ci, Field.PHI_ATT, nodes), fv3(cf, ci, Field.W_ATT, nodes, 3),
                        fv2(cf, ci, Field.NN_ATT, 3))  # fmt: skip
    t0 = lap(prof, _P_NETWORKS, t0)
    xi_x, d_x = fv2(cf, ci, Field.XI_POS, 3), fv2(cf, ci, Field.DHAT_POS, 3)
    xi_a, d_a = fv2(cf, ci, Field.XI_ATT, 3), fv2(cf, ci, Field.DHAT_ATT, 3)
    if qp[IntParam.STARTED] == 0:  # xi(0) = q_dot(0)
        xi_x[:, :] = vel
        xi_a[:, :] = rate
    if qp[IntParam.OBS_ON]:
        gx, ga = fv2(cf, ci, Field.OBS_GAIN_POS, 3), fv2(cf, ci, Field.OBS_GAIN_ATT, 3)
        for i in range(n):
            for k in range(3):
                d_x[i, k] = observer_estimate(gx[i, k], vel[i, k], xi_x[i, k])
                d_a[i, k] = observer_estimate(ga[i, k], rate[i, k], xi_a[i, k])
    lap(prof, _P_OBSERVERS, t0)


@compiled_part
def compute(t, x_d, v_d, a_d, yaw_d, pos, vel, euler, rate, rot, received, wrench, cf, ci):
    """:meth:`PPFController.compute` (see :class:`~ppfc_mj.control.base.CompiledController`)."""
    par, qp = fv1(cf, ci, Field.PAR), iv1(ci, IntField.PAR)
    n = qp[IntParam.N]
    _position_law(t, x_d, v_d, pos, vel, received, cf, ci)
    _networks_and_observers(vel, rate, cf, ci)
    coupled, direct = fv2(cf, ci, Field.COUPLED, 3), fv2(cf, ci, Field.DIRECT, 3)
    nn_x, nn_a = fv2(cf, ci, Field.NN_POS, 3), fv2(cf, ci, Field.NN_ATT, 3)
    d_x, d_a = fv2(cf, ci, Field.DHAT_POS, 3), fv2(cf, ci, Field.DHAT_ATT, 3)
    mass, inertia = fv1(cf, ci, Field.MASS), fv2(cf, ci, Field.INERTIA, 3)
    ka1, ka2 = fv2(cf, ci, Field.KA1, 3), fv2(cf, ci, Field.KA2, 3)
    fv_, fr = fv2(cf, ci, Field.FILT_VALUE, 2), fv2(cf, ci, Field.FILT_RATE, 2)
    fa = fv2(cf, ci, Field.FILT_ACCEL, 2)
    euler_d, s_att = fv2(cf, ci, Field.EULER_DESIRED, 3), fv2(cf, ci, Field.S_ATT, 3)
    f2, command = fv2(cf, ci, Field.F2, 3), fv2(cf, ci, Field.EULER_COMMAND, 3)
    g, wn, zeta, dt = par[Param.GRAVITY], par[Param.FILT_WN], par[Param.FILT_ZETA], par[Param.DT]
    beta, width = par[Param.BETA_ATT], par[Param.WIDTH_ATT]
    first, norm = qp[IntParam.STARTED] == 0, qp[IntParam.NORM] != 0
    min_uz, max_tan = fv1(cf, ci, Field.MIN_UZ), par[Param.MAX_TAN]
    measured_yaw, rigid = qp[IntParam.MEASURED_YAW] != 0, qp[IntParam.RIGID] != 0
    accel = fv2(cf, ci, Field.ATT_ACCEL, 3)
    seen_euler, seen_rate = fv2(cf, ci, Field.SEEN_EULER, 3), fv2(cf, ci, Field.SEEN_RATE, 3)
    safe = filter_on(cf, ci, Field.SAFE_PAR)
    prof = fv1(cf, ci, Field.PROFILE)
    t0 = cycles() if prof[0] != 0.0 else 0
    for i in range(n):
        m = mass[i]
        ux = virtual_input(a_d[i, 0], coupled[i, 0] + direct[i, 0], nn_x[i, 0], d_x[i, 0], 0.0, m)
        uy = virtual_input(a_d[i, 1], coupled[i, 1] + direct[i, 1], nn_x[i, 1], d_x[i, 1], 0.0, m)
        uz = virtual_input(a_d[i, 2], coupled[i, 2] + direct[i, 2], nn_x[i, 2], d_x[i, 2], g, m)
        ux, uy, uz_flyable = limit_thrust_vector(ux, uy, uz, min_uz[i], max_tan)
        if safe:  # the safety filter (ppfc_mj.control.safety); limited again where it acted
            dx, dy, dz = safe_change(i, ux, uy, uz_flyable, m, min_uz[i], max_tan, pos, vel, cf,
                                     ci, Field.SAFE_PAR)  # fmt: skip
            if dx != 0.0 or dy != 0.0 or dz != 0.0:
                ux, uy, uz_flyable = limit_thrust_vector(ux + dx, uy + dy, uz_flyable + dz,
                                                         min_uz[i], max_tan)  # fmt: skip
            uz += dz
        wrench[i, 0] = collective_thrust(ux, uy, uz, euler[i, 0], euler[i, 1], norm)
        uz = uz_flyable
        psi = euler[i, 2] if measured_yaw else yaw_d[i, 0]
        phi_d, theta_d = desired_roll_pitch(ux, uy, uz, psi)
        command[i, 0], command[i, 1], command[i, 2] = phi_d, theta_d, yaw_d[i, 0]
        if first:
            fv_[i, 0], fv_[i, 1] = phi_d, theta_d
            fr[i, 0] = fr[i, 1] = fa[i, 0] = fa[i, 1] = 0.0
        fv_[i, 0], fr[i, 0], fa[i, 0] = filter_step(fv_[i, 0], fr[i, 0], phi_d, wn, zeta, dt)
        fv_[i, 1], fr[i, 1], fa[i, 1] = filter_step(fv_[i, 1], fr[i, 1], theta_d, wn, zeta, dt)
        euler_d[i, 0], euler_d[i, 1], euler_d[i, 2] = fv_[i, 0], fv_[i, 1], yaw_d[i, 0]
        if rigid:  # the rigid body has no f2: Euler's equation below
            f2[i, 0] = f2[i, 1] = f2[i, 2] = 0.0
        else:
            f2[i, 0], f2[i, 1], f2[i, 2] = gyroscopic(
                rate[i, 0], rate[i, 1], rate[i, 2], inertia[i, 0], inertia[i, 1], inertia[i, 2]
            )
        for k in range(3):
            rate_d = fr[i, k] if k < 2 else yaw_d[i, 1]
            accel_d = fa[i, k] if k < 2 else yaw_d[i, 2]
            accel[i, k], s_att[i, k] = attitude_accel(
                wrap_angle(euler[i, k] - euler_d[i, k]), rate[i, k] - rate_d, accel_d, f2[i, k],
                nn_a[i, k], d_a[i, k], ka1[i, k], ka2[i, k], beta, width,
            )  # fmt: skip
            seen_euler[i, k], seen_rate[i, k] = euler[i, k], rate[i, k]
        if rigid:
            wrench[i, 1], wrench[i, 2], wrench[i, 3] = rigid_body_torque(
                accel[i, 0], accel[i, 1], accel[i, 2], euler[i, 0], euler[i, 1], rate[i, 0],
                rate[i, 1], rate[i, 2], inertia[i, 0], inertia[i, 1], inertia[i, 2],
            )  # fmt: skip
        else:
            for k in range(3):  # attitude_torque: u_r = I a
                wrench[i, 1 + k] = inertia[i, k] * accel[i, k]
    lap(prof, _P_ATTITUDE, t0)
    qp[IntParam.STARTED] = 1


@compiled_part
def commit(applied, rot, cf, ci):
    """:meth:`PPFController.commit`: observers and networks advance with the applied wrench."""
    par, qp = fv1(cf, ci, Field.PAR), iv1(ci, IntField.PAR)
    n, nodes, dt = qp[IntParam.N], qp[IntParam.J], par[Param.DT]
    nn_x, nn_a = fv2(cf, ci, Field.NN_POS, 3), fv2(cf, ci, Field.NN_ATT, 3)
    prof = fv1(cf, ci, Field.PROFILE)
    t0 = cycles() if prof[0] != 0.0 else 0
    if qp[IntParam.OBS_ON]:
        mass, inertia = fv1(cf, ci, Field.MASS), fv2(cf, ci, Field.INERTIA, 3)
        xi_x, d_x = fv2(cf, ci, Field.XI_POS, 3), fv2(cf, ci, Field.DHAT_POS, 3)
        xi_a, d_a = fv2(cf, ci, Field.XI_ATT, 3), fv2(cf, ci, Field.DHAT_ATT, 3)
        f2 = fv2(cf, ci, Field.F2, 3)
        g = par[Param.GRAVITY]
        rigid, model = qp[IntParam.RIGID] != 0, fv2(cf, ci, Field.ATT_ACCEL, 3)
        euler, rate = fv2(cf, ci, Field.SEEN_EULER, 3), fv2(cf, ci, Field.SEEN_RATE, 3)
        for i in range(n):
            if rigid:  # Euler-angle acceleration of the applied torque on the rigid body
                model[i, 0], model[i, 1], model[i, 2] = rigid_body_euler_accel(
                    applied[i, 1], applied[i, 2], applied[i, 3], euler[i, 0], euler[i, 1],
                    rate[i, 0], rate[i, 1], rate[i, 2], inertia[i, 0], inertia[i, 1], inertia[i, 2],
                )  # fmt: skip
            for k in range(3):
                fall = g if k == 2 else 0.0
                a_x = thrust_accel(applied[i, 0], rot[i, k, 2], mass[i], fall, nn_x[i, k])
                xi_x[i, k] = observer_advance(xi_x[i, k], a_x, d_x[i, k], dt)
                if rigid:
                    a_a = model[i, k] + nn_a[i, k]
                else:
                    a_a = torque_accel(applied[i, 1 + k], inertia[i, k], f2[i, k], nn_a[i, k])
                xi_a[i, k] = observer_advance(xi_a[i, k], a_a, d_a[i, k], dt)
    t0 = lap(prof, _P_COMMIT_OBS, t0)
    if qp[IntParam.NET_ON]:
        gamma, scale, leak = par[Param.NET_GAMMA], par[Param.NET_SCALE], par[Param.NET_LEAK]
        step = par[Param.NET_STEP]
        for field_phi, field_s, field_w in ((Field.PHI_POS, Field.S_POS, Field.W_POS),
                                            (Field.PHI_ATT, Field.S_ATT, Field.W_ATT)):  # fmt: skip
            phi, signal = fv2(cf, ci, field_phi, nodes), fv2(cf, ci, field_s, 3)
            w = fv3(cf, ci, field_w, nodes, 3)
            for i in range(n):
                for j in range(nodes):
                    for k in range(3):
                        w[i, j, k] = rbf_weight_step(w[i, j, k], phi[i, j], signal[i, k], gamma,
                                                     scale, leak, step)  # fmt: skip
    lap(prof, _P_COMMIT_NET, t0)


COMPILED = CompiledController(
    pack=pack,
    compute=compute,
    commit=commit,
    telemetry=required_telemetry_fields(
        Field,
        eps=Field.EPS,
        sliding=Field.SLIDING,
        d_hat_position=Field.DHAT_POS,
        d_hat_attitude=Field.DHAT_ATT,
        network_position=Field.NN_POS,
        network_attitude=Field.NN_ATT,
    ),
    breach=IntField.BREACH,
    coupled=Field.COUPLED,
    safety=Field.SAFE_PAR,
    parts=PARTS,
    profile=Field.PROFILE,
)
