"""Sliding-mode control's compiled step: :class:`~ppfc_mj.control.smc.SMCController` drone by
drone, through the same laws and the cascade's shared loops
(:mod:`ppfc_mj.control.cascade.compiled`)."""

from __future__ import annotations

from typing import Any

from ppfc_mj.control.cascade import compiled as cascade
from ppfc_mj.control.cascade.compiled import IntField, IntParam, Param
from ppfc_mj.control.laws.attitude import wrap_angle
from ppfc_mj.control.laws.pid import conditional_integral
from ppfc_mj.control.laws.sliding import integral_sliding_accel, sliding_mode_accel
from ppfc_mj.jitkit import Layout, fv1, fv2, iv1
from ppfc_mj.lawkit import compiled_part

__all__ = ["Field", "pack", "compute", "commit", "COMPILED"]

Field = cascade.extend(
    "Field", "LAMBDA", "K", "BIG_K", "PHI", "LAMBDA_A", "K_A", "BIG_K_A", "PHI_A", "SLIDING",
    "INTEGRAL", "INTEGRAL_GAIN", "INTEGRAL_LIMIT", "INTEGRAL_ON",
)  # fmt: skip
"""The cascade's fields, then the sliding-mode gains (``(n, 3)``), ``s``, and the integral
surface's state, ``lambda^2`` (0 without it), limit and switch (1/0)."""


def pack(ctrl: Any) -> Layout:
    """The buffers of ``ctrl`` (a reset :class:`SMCController`)."""
    own = (
        (Field.LAMBDA, ctrl.lam),
        (Field.K, ctrl.k),
        (Field.BIG_K, ctrl.big_k),
        (Field.PHI, ctrl.phi),
        (Field.LAMBDA_A, ctrl.lam_a),
        (Field.K_A, ctrl.k_a),
        (Field.BIG_K_A, ctrl.big_k_a),
        (Field.PHI_A, ctrl.phi_a),
        (Field.INTEGRAL, ctrl.integral),
        (Field.INTEGRAL_GAIN, ctrl.integral_gain),
        (Field.INTEGRAL_LIMIT, ctrl.integral_limit),
        (Field.INTEGRAL_ON, float(ctrl.integral_on)),
    )
    return cascade.pack(ctrl, Field, own)


@compiled_part
def compute(t, x_d, v_d, a_d, yaw_d, pos, vel, euler, rate, rot, received, wrench, cf, ci):
    """:meth:`SMCController.compute` (see :class:`~ppfc_mj.control.base.CompiledController`)."""
    n = iv1(ci, IntField.PAR)[IntParam.N]
    cascade.formation_error(t, x_d, v_d, pos, vel, received, cf, ci)
    err, err_dot = fv2(cf, ci, Field.FORMATION_ERROR, 3), fv2(cf, ci, Field.ERR_DOT, 3)
    lam, k = fv2(cf, ci, Field.LAMBDA, 3), fv2(cf, ci, Field.K, 3)
    big_k, phi = fv2(cf, ci, Field.BIG_K, 3), fv2(cf, ci, Field.PHI, 3)
    e_ddot, s = fv2(cf, ci, Field.E_DDOT, 3), fv2(cf, ci, Field.SLIDING, 3)
    integral, on = fv2(cf, ci, Field.INTEGRAL, 3), fv2(cf, ci, Field.INTEGRAL_ON, 3)
    for i in range(n):
        for c in range(3):
            if on[i, c] != 0.0:
                e_ddot[i, c], s[i, c] = integral_sliding_accel(
                    err[i, c], err_dot[i, c], integral[i, c], lam[i, c], k[i, c], big_k[i, c],
                    phi[i, c],
                )  # fmt: skip
            else:
                e_ddot[i, c], s[i, c] = sliding_mode_accel(err[i, c], err_dot[i, c], lam[i, c],
                                                           k[i, c], big_k[i, c],
                                                           phi[i, c])  # fmt: skip
    cascade.wrench_from_demand(a_d, yaw_d, pos, vel, rot, received, wrench, cf, ci)
    euler_d, rate_d = fv2(cf, ci, Field.EULER_DESIRED, 3), fv2(cf, ci, Field.RATE_D, 3)
    accel_d, alpha = fv2(cf, ci, Field.ACCEL_D, 3), fv2(cf, ci, Field.ALPHA, 3)
    lam_a, k_a = fv2(cf, ci, Field.LAMBDA_A, 3), fv2(cf, ci, Field.K_A, 3)
    big_k_a, phi_a = fv2(cf, ci, Field.BIG_K_A, 3), fv2(cf, ci, Field.PHI_A, 3)
    for i in range(n):
        for c in range(3):
            law, _ = sliding_mode_accel(
                wrap_angle(euler[i, c] - euler_d[i, c]), rate[i, c] - rate_d[i, c], lam_a[i, c],
                k_a[i, c], big_k_a[i, c], phi_a[i, c],
            )  # fmt: skip
            alpha[i, c] = accel_d[i, c] + law
    cascade.body_torque(euler, rate, wrench, cf, ci)


@compiled_part
def commit(applied, rot, cf, ci):
    """:meth:`SMCController.commit`: the observer and the integral surface's state advance
    (held where the thrust vector was cut)."""
    cascade.observer_commit(applied, rot, cf, ci)
    n, dt = iv1(ci, IntField.PAR)[IntParam.N], fv1(cf, ci, Field.PAR)[Param.DT]
    err, integral = fv2(cf, ci, Field.FORMATION_ERROR, 3), fv2(cf, ci, Field.INTEGRAL, 3)
    gain, limit = fv2(cf, ci, Field.INTEGRAL_GAIN, 3), fv2(cf, ci, Field.INTEGRAL_LIMIT, 3)
    hold = fv2(cf, ci, Field.LIMITED, 3)
    for i in range(n):
        for c in range(3):
            integral[i, c] = conditional_integral(integral[i, c], err[i, c], dt, gain[i, c],
                                                  limit[i, c], hold[i, c] != 0.0)  # fmt: skip


COMPILED = cascade.compiled_controller(Field, pack, compute, commit, sliding=Field.SLIDING)
