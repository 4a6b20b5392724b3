"""The PPF controller's compiled step: the loops of :mod:`.controller`, calling the same laws.

:func:`compute` and :func:`commit` do, drone by drone and axis by axis, what
:class:`~ppfc_mj.control.ppfc.controller.PPFController` does on whole arrays, through the same law
functions; only the coupling products differ in algorithm (sparse CSR and LU here, dense ``H``
and ``H^-1`` there; :mod:`ppfc_mj.control.laws.coupling`). Its buffers (:func:`pack`) are filled
from a numpy controller, so both backends start from the same objects.

Buffer fields: :class:`PF` (float) and :class:`PI` (int); scalars in ``PF.PAR`` (:class:`PS`)
and ``PI.PAR`` (:class:`PQ`).
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from ppfc_mj.control.base import CompiledController
from ppfc_mj.control.laws.attitude import attitude_torque, gyroscopic, wrap_angle
from ppfc_mj.control.laws.command_filter import filter_step
from ppfc_mj.control.laws.coupling import csr, csr_matvec3, lu_factors, lu_solve3
from ppfc_mj.control.laws.funnel import funnel_rates, funnel_value, transform_error
from ppfc_mj.control.laws.network import rbf_basis, rbf_weight_step
from ppfc_mj.control.laws.observer import (
    observer_advance,
    observer_estimate,
    thrust_accel,
    torque_accel,
)
from ppfc_mj.control.laws.position import (
    collective_thrust,
    desired_roll_pitch,
    formation_accel_demand,
    literal_accel_demand,
    sliding_variable,
    virtual_input,
)
from ppfc_mj.jitkit import Layout, fv1, fv2, fv3, iv1, iv2
from ppfc_mj.lawkit import compiled_part

__all__ = ["PF", "PI", "PS", "PQ", "pack", "compute", "commit", "COMPILED"]


class PS(IntEnum):
    """Scalars in ``PF.PAR``."""

    DT, GRAVITY, IOTA_MAX = 0, 1, 2
    BETA_POS, BETA_ATT, WIDTH_POS, WIDTH_ATT = 3, 4, 5, 6
    NET_SCALE, NET_GAMMA, NET_LEAK, NET_WIDTH_POS, NET_WIDTH_ATT = 7, 8, 9, 10, 11
    FILT_WN, FILT_ZETA = 12, 13


class PQ(IntEnum):
    """Scalars in ``PI.PAR``."""

    N, J, OBS_ON, NET_ON, NORM, DISTRIBUTED, LITERAL, STARTED = 0, 1, 2, 3, 4, 5, 6, 7


class PF(IntEnum):
    """Float fields."""

    PAR = 0
    KP1, KP2, KA1, KA2, RHO0, RHO_INF, DECAY = 1, 2, 3, 4, 5, 6, 7
    MASS, INERTIA, OBS_GAIN_POS, OBS_GAIN_ATT, CENTRES_POS, CENTRES_ATT = 8, 9, 10, 11, 12, 13
    H_VAL, OFF_VAL, L_VAL, U_VAL, DIAG = 14, 15, 16, 17, 18
    X_TILDE, X_TILDE_DOT, FORMATION_ERROR, ERR_DOT, FUNNEL, IOTA, EPS, SLIDING = range(19, 27)
    E_DDOT, DIRECT, COUPLED, Y = 27, 28, 29, 30
    XI_POS, DHAT_POS, XI_ATT, DHAT_ATT = 31, 32, 33, 34
    W_POS, W_ATT, PHI_POS, PHI_ATT, NN_POS, NN_ATT = 35, 36, 37, 38, 39, 40
    FILT_VALUE, FILT_RATE, FILT_ACCEL, EULER_DESIRED, S_POS, S_ATT, F2 = range(41, 48)


class PI(IntEnum):
    """Int fields."""

    PAR = 0
    H_PTR, H_IDX, OFF_PTR, OFF_IDX, L_PTR, L_IDX, U_PTR, U_IDX = range(1, 9)
    BREACH = 9


def pack(ctrl) -> Layout:
    """The buffers of ``ctrl`` (a reset :class:`PPFController`): parameters, sparse coupling."""
    g, net, n = ctrl.gains, ctrl.gains.network, ctrl.n_drones
    j = net.n_nodes
    h = ctrl.topology.coupling
    lower, upper = lu_factors(h)
    diag = np.diag(h)
    sparse = {"h": csr(h), "off": csr(h - np.diag(diag)), "l": csr(lower),
              "u": csr(np.triu(upper, 1))}  # fmt: skip
    nnz = {k: len(v[1]) for k, v in sparse.items()}
    n3 = (n, 3)
    floats = {field: n3 for field in PF}
    floats.update({
        PF.PAR: (len(PS),), PF.MASS: (n,), PF.CENTRES_POS: (j,), PF.CENTRES_ATT: (j,),
        PF.H_VAL: (nnz["h"],), PF.OFF_VAL: (nnz["off"],), PF.L_VAL: (nnz["l"],),
        PF.U_VAL: (nnz["u"],), PF.DIAG: (n,), PF.W_POS: (n, j, 3), PF.W_ATT: (n, j, 3),
        PF.PHI_POS: (n, j), PF.PHI_ATT: (n, j), PF.FILT_VALUE: (n, 2), PF.FILT_RATE: (n, 2),
        PF.FILT_ACCEL: (n, 2),
    })  # fmt: skip
    ints = {
        PI.PAR: (len(PQ),), PI.BREACH: n3,
        PI.H_PTR: (n + 1,), PI.H_IDX: (nnz["h"],), PI.OFF_PTR: (n + 1,), PI.OFF_IDX: (nnz["off"],),
        PI.L_PTR: (n + 1,), PI.L_IDX: (nnz["l"],), PI.U_PTR: (n + 1,), PI.U_IDX: (nnz["u"],),
    }  # fmt: skip
    b = Layout(floats, ints)
    par, qp = b.fv(PF.PAR), b.iv(PI.PAR)
    par[PS.DT], par[PS.GRAVITY], par[PS.IOTA_MAX] = ctrl.dt, ctrl.gravity, g.breach_clamp
    par[PS.BETA_POS], par[PS.BETA_ATT] = g.beta_position, g.beta_attitude
    par[PS.WIDTH_POS], par[PS.WIDTH_ATT] = g.width_position, g.width_attitude
    par[PS.NET_SCALE], par[PS.NET_GAMMA], par[PS.NET_LEAK] = net.scale, net.gamma, net.leakage
    par[PS.NET_WIDTH_POS] = ctrl.net_position.width
    par[PS.NET_WIDTH_ATT] = ctrl.net_attitude.width
    par[PS.FILT_WN], par[PS.FILT_ZETA] = g.filter_frequency, g.filter_damping
    qp[PQ.N], qp[PQ.J] = n, j
    qp[PQ.OBS_ON], qp[PQ.NET_ON] = g.observer_enabled, net.enabled
    qp[PQ.NORM] = g.thrust_mode == "norm"
    qp[PQ.DISTRIBUTED] = g.coupling == "distributed"
    qp[PQ.LITERAL] = g.position_law == "literal"
    for field, value in ((PF.KP1, ctrl.kp1), (PF.KP2, ctrl.kp2), (PF.KA1, ctrl.ka1),
                         (PF.KA2, ctrl.ka2), (PF.RHO0, ctrl.funnel.rho0),
                         (PF.RHO_INF, ctrl.funnel.rho_inf), (PF.DECAY, ctrl.funnel.decay),
                         (PF.MASS, ctrl.mass), (PF.INERTIA, ctrl.inertia),
                         (PF.OBS_GAIN_POS, g.observer_gain_position),
                         (PF.OBS_GAIN_ATT, g.observer_gain_attitude),
                         (PF.CENTRES_POS, ctrl.net_position.centres),
                         (PF.CENTRES_ATT, ctrl.net_attitude.centres)):  # fmt: skip
        b.fv(field)[...] = value
    for name, fields in (("h", (PI.H_PTR, PI.H_IDX, PF.H_VAL)),
                         ("off", (PI.OFF_PTR, PI.OFF_IDX, PF.OFF_VAL)),
                         ("l", (PI.L_PTR, PI.L_IDX, PF.L_VAL)),
                         ("u", (PI.U_PTR, PI.U_IDX, PF.U_VAL))):  # fmt: skip
        ptr, idx, val = sparse[name]
        b.iv(fields[0])[:], b.iv(fields[1])[:], b.fv(fields[2])[:] = ptr, idx, val
    # DIAG: h_ii for the distributed variant, U_ii for the LU solve.
    b.fv(PF.DIAG)[:] = diag if g.coupling == "distributed" else np.diag(upper)
    return b


@compiled_part
def _position_law(t, x_d, v_d, pos, vel, cf, ci):
    """E = H X_tilde, funnel, error transform, S and the E_ddot demand; returns nothing, sets
    the breach flags, then X_tilde_ddot = H^-1 E_ddot (+ the literal law's direct part)."""
    par, qp = fv1(cf, ci, PF.PAR), iv1(ci, PI.PAR)
    n = qp[PQ.N]
    x_tilde, x_tilde_dot = fv2(cf, ci, PF.X_TILDE, 3), fv2(cf, ci, PF.X_TILDE_DOT, 3)
    err, err_dot = fv2(cf, ci, PF.FORMATION_ERROR, 3), fv2(cf, ci, PF.ERR_DOT, 3)
    for i in range(n):
        for k in range(3):
            x_tilde[i, k] = pos[i, k] - x_d[i, k]
            x_tilde_dot[i, k] = vel[i, k] - v_d[i, k]
    h_ptr, h_idx, h_val = iv1(ci, PI.H_PTR), iv1(ci, PI.H_IDX), fv1(cf, ci, PF.H_VAL)
    csr_matvec3(h_ptr, h_idx, h_val, x_tilde, err)
    csr_matvec3(h_ptr, h_idx, h_val, x_tilde_dot, err_dot)
    kp1, kp2 = fv2(cf, ci, PF.KP1, 3), fv2(cf, ci, PF.KP2, 3)
    rho0, rho_inf = fv2(cf, ci, PF.RHO0, 3), fv2(cf, ci, PF.RHO_INF, 3)
    decay = fv2(cf, ci, PF.DECAY, 3)
    rho_t, iota_t = fv2(cf, ci, PF.FUNNEL, 3), fv2(cf, ci, PF.IOTA, 3)
    eps_t, s_t = fv2(cf, ci, PF.EPS, 3), fv2(cf, ci, PF.SLIDING, 3)
    e_ddot, direct = fv2(cf, ci, PF.E_DDOT, 3), fv2(cf, ci, PF.DIRECT, 3)
    s_pos, breach = fv2(cf, ci, PF.S_POS, 3), iv2(ci, PI.BREACH, 3)
    beta, width, iota_max = par[PS.BETA_POS], par[PS.WIDTH_POS], par[PS.IOTA_MAX]
    literal = qp[PQ.LITERAL] != 0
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
    coupled, y = fv2(cf, ci, PF.COUPLED, 3), fv2(cf, ci, PF.Y, 3)
    diag = fv1(cf, ci, PF.DIAG)
    if qp[PQ.DISTRIBUTED]:  # each drone divides by h_ii and uses its neighbours' last values
        csr_matvec3(iv1(ci, PI.OFF_PTR), iv1(ci, PI.OFF_IDX),
                    fv1(cf, ci, PF.OFF_VAL), coupled, y)  # fmt: skip
        for i in range(n):
            for k in range(3):
                coupled[i, k] = (e_ddot[i, k] - y[i, k]) / diag[i]
    else:
        lu_solve3(iv1(ci, PI.L_PTR), iv1(ci, PI.L_IDX), fv1(cf, ci, PF.L_VAL),
                  iv1(ci, PI.U_PTR), iv1(ci, PI.U_IDX), fv1(cf, ci, PF.U_VAL),
                  diag, e_ddot, y, coupled)  # fmt: skip


@compiled_part
def _networks_and_observers(vel, rate, cf, ci):
    """Network outputs ``W^T Phi / L`` and observer estimates (both start on the first call)."""
    par, qp = fv1(cf, ci, PF.PAR), iv1(ci, PI.PAR)
    n, nodes = qp[PQ.N], qp[PQ.J]
    if qp[PQ.NET_ON]:
        scale = par[PS.NET_SCALE]
        for z, field_c, width, field_phi, field_w, field_out in (
            (vel, PF.CENTRES_POS, par[PS.NET_WIDTH_POS], PF.PHI_POS, PF.W_POS, PF.NN_POS),
            (rate, PF.CENTRES_ATT, par[PS.NET_WIDTH_ATT], PF.PHI_ATT, PF.W_ATT, PF.NN_ATT),
        ):
            centres, phi = fv1(cf, ci, field_c), fv2(cf, ci, field_phi, nodes)
            w, out = fv3(cf, ci, field_w, nodes, 3), fv2(cf, ci, field_out, 3)
            for i in range(n):
                for j in range(nodes):
                    phi[i, j] = rbf_basis(z[i, 0], z[i, 1], z[i, 2], centres[j], width)
                for k in range(3):
                    acc = phi[i, 0] * w[i, 0, k]
                    for j in range(1, nodes):
                        acc += phi[i, j] * w[i, j, k]
                    out[i, k] = acc / scale
    xi_x, d_x = fv2(cf, ci, PF.XI_POS, 3), fv2(cf, ci, PF.DHAT_POS, 3)
    xi_a, d_a = fv2(cf, ci, PF.XI_ATT, 3), fv2(cf, ci, PF.DHAT_ATT, 3)
    if qp[PQ.STARTED] == 0:  # xi(0) = q_dot(0)
        xi_x[:, :] = vel
        xi_a[:, :] = rate
    if qp[PQ.OBS_ON]:
        gx, ga = fv2(cf, ci, PF.OBS_GAIN_POS, 3), fv2(cf, ci, PF.OBS_GAIN_ATT, 3)
        for i in range(n):
            for k in range(3):
                d_x[i, k] = observer_estimate(gx[i, k], vel[i, k], xi_x[i, k])
                d_a[i, k] = observer_estimate(ga[i, k], rate[i, k], xi_a[i, k])


@compiled_part
def compute(t, x_d, v_d, a_d, yaw_d, pos, vel, euler, rate, rot, wrench, cf, ci):
    """:meth:`PPFController.compute` (see :class:`~ppfc_mj.control.base.CompiledController`)."""
    par, qp = fv1(cf, ci, PF.PAR), iv1(ci, PI.PAR)
    n = qp[PQ.N]
    _position_law(t, x_d, v_d, pos, vel, cf, ci)
    _networks_and_observers(vel, rate, cf, ci)
    coupled, direct = fv2(cf, ci, PF.COUPLED, 3), fv2(cf, ci, PF.DIRECT, 3)
    nn_x, nn_a = fv2(cf, ci, PF.NN_POS, 3), fv2(cf, ci, PF.NN_ATT, 3)
    d_x, d_a = fv2(cf, ci, PF.DHAT_POS, 3), fv2(cf, ci, PF.DHAT_ATT, 3)
    mass, inertia = fv1(cf, ci, PF.MASS), fv2(cf, ci, PF.INERTIA, 3)
    ka1, ka2 = fv2(cf, ci, PF.KA1, 3), fv2(cf, ci, PF.KA2, 3)
    fv_, fr, fa = fv2(cf, ci, PF.FILT_VALUE, 2), fv2(cf, ci, PF.FILT_RATE, 2), \
        fv2(cf, ci, PF.FILT_ACCEL, 2)  # fmt: skip
    euler_d, s_att, f2 = fv2(cf, ci, PF.EULER_DESIRED, 3), fv2(cf, ci, PF.S_ATT, 3), \
        fv2(cf, ci, PF.F2, 3)  # fmt: skip
    g, wn, zeta, dt = par[PS.GRAVITY], par[PS.FILT_WN], par[PS.FILT_ZETA], par[PS.DT]
    beta, width = par[PS.BETA_ATT], par[PS.WIDTH_ATT]
    first, norm = qp[PQ.STARTED] == 0, qp[PQ.NORM] != 0
    for i in range(n):
        m = mass[i]
        ux = virtual_input(a_d[i, 0], coupled[i, 0] + direct[i, 0], nn_x[i, 0], d_x[i, 0], 0.0, m)
        uy = virtual_input(a_d[i, 1], coupled[i, 1] + direct[i, 1], nn_x[i, 1], d_x[i, 1], 0.0, m)
        uz = virtual_input(a_d[i, 2], coupled[i, 2] + direct[i, 2], nn_x[i, 2], d_x[i, 2], g, m)
        wrench[i, 0] = collective_thrust(ux, uy, uz, euler[i, 0], euler[i, 1], norm)
        phi_d, theta_d = desired_roll_pitch(ux, uy, uz, yaw_d[i, 0])
        if first:
            fv_[i, 0], fv_[i, 1] = phi_d, theta_d
            fr[i, 0] = fr[i, 1] = fa[i, 0] = fa[i, 1] = 0.0
        fv_[i, 0], fr[i, 0], fa[i, 0] = filter_step(fv_[i, 0], fr[i, 0], phi_d, wn, zeta, dt)
        fv_[i, 1], fr[i, 1], fa[i, 1] = filter_step(fv_[i, 1], fr[i, 1], theta_d, wn, zeta, dt)
        euler_d[i, 0], euler_d[i, 1], euler_d[i, 2] = fv_[i, 0], fv_[i, 1], yaw_d[i, 0]
        f2[i, 0], f2[i, 1], f2[i, 2] = gyroscopic(
            rate[i, 0], rate[i, 1], rate[i, 2], inertia[i, 0], inertia[i, 1], inertia[i, 2]
        )
        for k in range(3):
            rate_d = fr[i, k] if k < 2 else yaw_d[i, 1]
            accel_d = fa[i, k] if k < 2 else yaw_d[i, 2]
            wrench[i, 1 + k], s_att[i, k] = attitude_torque(
                wrap_angle(euler[i, k] - euler_d[i, k]), rate[i, k] - rate_d, accel_d, f2[i, k],
                nn_a[i, k], d_a[i, k], inertia[i, k], ka1[i, k], ka2[i, k], beta, width,
            )  # fmt: skip
    qp[PQ.STARTED] = 1


@compiled_part
def commit(applied, rot, cf, ci):
    """:meth:`PPFController.commit`: observers and networks advance with the applied wrench."""
    par, qp = fv1(cf, ci, PF.PAR), iv1(ci, PI.PAR)
    n, nodes, dt = qp[PQ.N], qp[PQ.J], par[PS.DT]
    nn_x, nn_a = fv2(cf, ci, PF.NN_POS, 3), fv2(cf, ci, PF.NN_ATT, 3)
    if qp[PQ.OBS_ON]:
        mass, inertia = fv1(cf, ci, PF.MASS), fv2(cf, ci, PF.INERTIA, 3)
        xi_x, d_x = fv2(cf, ci, PF.XI_POS, 3), fv2(cf, ci, PF.DHAT_POS, 3)
        xi_a, d_a = fv2(cf, ci, PF.XI_ATT, 3), fv2(cf, ci, PF.DHAT_ATT, 3)
        f2 = fv2(cf, ci, PF.F2, 3)
        g = par[PS.GRAVITY]
        for i in range(n):
            for k in range(3):
                fall = g if k == 2 else 0.0
                a_x = thrust_accel(applied[i, 0], rot[i, k, 2], mass[i], fall, nn_x[i, k])
                xi_x[i, k] = observer_advance(xi_x[i, k], a_x, d_x[i, k], dt)
                a_a = torque_accel(applied[i, 1 + k], inertia[i, k], f2[i, k], nn_a[i, k])
                xi_a[i, k] = observer_advance(xi_a[i, k], a_a, d_a[i, k], dt)
    if qp[PQ.NET_ON]:
        gamma, scale, leak = par[PS.NET_GAMMA], par[PS.NET_SCALE], par[PS.NET_LEAK]
        for field_phi, field_s, field_w in ((PF.PHI_POS, PF.S_POS, PF.W_POS),
                                            (PF.PHI_ATT, PF.S_ATT, PF.W_ATT)):  # fmt: skip
            phi, signal = fv2(cf, ci, field_phi, nodes), fv2(cf, ci, field_s, 3)
            w = fv3(cf, ci, field_w, nodes, 3)
            for i in range(n):
                for j in range(nodes):
                    for k in range(3):
                        w[i, j, k] = rbf_weight_step(w[i, j, k], phi[i, j], signal[i, k], gamma,
                                                     scale, leak, dt)  # fmt: skip


COMPILED = CompiledController(
    pack=pack,
    compute=compute,
    commit=commit,
    telemetry={
        "formation_error": PF.FORMATION_ERROR,
        "funnel": PF.FUNNEL,
        "iota": PF.IOTA,
        "eps": PF.EPS,
        "sliding": PF.SLIDING,
        "d_hat_position": PF.DHAT_POS,
        "d_hat_attitude": PF.DHAT_ATT,
        "network_position": PF.NN_POS,
        "network_attitude": PF.NN_ATT,
        "euler_desired": PF.EULER_DESIRED,
    },
    breach=PI.BREACH,
)
