"""Sliding-mode control's compiled step: :class:`~ppfc_mj.control.smc.SMCController` drone by
drone, through the same laws and the cascade's shared loops
(:mod:`ppfc_mj.control.cascade.compiled`)."""

from __future__ import annotations

from typing import Any

from ppfc_mj.control.cascade import compiled as cascade
from ppfc_mj.control.cascade.compiled import IntField, IntParam
from ppfc_mj.control.laws.attitude import wrap_angle
from ppfc_mj.control.laws.sliding import sliding_mode_accel
from ppfc_mj.jitkit import Layout, fv2, iv1
from ppfc_mj.lawkit import compiled_part

__all__ = ["Field", "pack", "compute", "commit", "COMPILED"]

Field = cascade.extend(
    "Field", "LAMBDA", "K", "BIG_K", "PHI", "LAMBDA_A", "K_A", "BIG_K_A", "PHI_A", "SLIDING",
)  # fmt: skip
"""The cascade's fields, then the sliding-mode gains (``(n, 3)``) and ``s``."""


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
    for i in range(n):
        for c in range(3):
            e_ddot[i, c], s[i, c] = sliding_mode_accel(err[i, c], err_dot[i, c], lam[i, c],
                                                       k[i, c], big_k[i, c], phi[i, c])  # fmt: skip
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


commit = cascade.no_state  # nothing to advance


COMPILED = cascade.compiled_controller(Field, pack, compute, sliding=Field.SLIDING)
