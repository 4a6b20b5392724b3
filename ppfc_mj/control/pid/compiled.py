"""The cascaded PID's compiled step: :class:`~ppfc_mj.control.pid.PIDController` drone by drone,
through the same laws and the cascade's shared loops (:mod:`ppfc_mj.control.cascade.compiled`)."""

from __future__ import annotations

from typing import Any

from ppfc_mj.control.cascade import compiled as cascade
from ppfc_mj.control.cascade.compiled import IntField, IntParam, Param
from ppfc_mj.control.laws.attitude import wrap_angle
from ppfc_mj.control.laws.pid import attitude_rate_loop, conditional_integral, pid_accel_demand
from ppfc_mj.jitkit import Layout, fv1, fv2, iv1
from ppfc_mj.lawkit import compiled_part

__all__ = ["Field", "pack", "compute", "commit", "COMPILED"]

Field = cascade.extend(
    "Field", "KP", "KD", "KI", "INTEGRAL_LIMIT", "ANGLE_GAIN", "RATE_GAIN", "RATE_INTEGRAL",
    "RATE_INTEGRAL_LIMIT", "INTEGRAL", "RATE_STATE", "RATE_ERROR",
)  # fmt: skip
"""The cascade's fields, then the PID's gains (``(n, 3)``) and states."""


def pack(ctrl: Any) -> Layout:
    """The buffers of ``ctrl`` (a reset :class:`PIDController`)."""
    own = (
        (Field.KP, ctrl.kp),
        (Field.KD, ctrl.kd),
        (Field.KI, ctrl.ki),
        (Field.INTEGRAL_LIMIT, ctrl.integral_limit),
        (Field.ANGLE_GAIN, ctrl.angle_gain),
        (Field.RATE_GAIN, ctrl.rate_gain),
        (Field.RATE_INTEGRAL, ctrl.rate_integral),
        (Field.RATE_INTEGRAL_LIMIT, ctrl.rate_integral_limit),
        (Field.INTEGRAL, ctrl.integral),
        (Field.RATE_STATE, ctrl.rate_state),
    )
    return cascade.pack(ctrl, Field, own)


@compiled_part
def compute(t, x_d, v_d, a_d, yaw_d, pos, vel, euler, rate, rot, received, wrench, cf, ci):
    """:meth:`PIDController.compute` (see :class:`~ppfc_mj.control.base.CompiledController`)."""
    n = iv1(ci, IntField.PAR)[IntParam.N]
    cascade.formation_error(t, x_d, v_d, pos, vel, received, cf, ci)
    err, err_dot = fv2(cf, ci, Field.FORMATION_ERROR, 3), fv2(cf, ci, Field.ERR_DOT, 3)
    kp, kd, ki = fv2(cf, ci, Field.KP, 3), fv2(cf, ci, Field.KD, 3), fv2(cf, ci, Field.KI, 3)
    integral, e_ddot = fv2(cf, ci, Field.INTEGRAL, 3), fv2(cf, ci, Field.E_DDOT, 3)
    for i in range(n):
        for k in range(3):
            e_ddot[i, k] = pid_accel_demand(err[i, k], err_dot[i, k], integral[i, k], kp[i, k],
                                            kd[i, k], ki[i, k])  # fmt: skip
    cascade.wrench_from_demand(a_d, yaw_d, pos, vel, rot, received, wrench, cf, ci)
    euler_d, rate_d = fv2(cf, ci, Field.EULER_DESIRED, 3), fv2(cf, ci, Field.RATE_D, 3)
    accel_d = fv2(cf, ci, Field.ACCEL_D, 3)
    angle_gain, rate_gain = fv2(cf, ci, Field.ANGLE_GAIN, 3), fv2(cf, ci, Field.RATE_GAIN, 3)
    rate_integral, state = fv2(cf, ci, Field.RATE_INTEGRAL, 3), fv2(cf, ci, Field.RATE_STATE, 3)
    alpha, rate_error = fv2(cf, ci, Field.ALPHA, 3), fv2(cf, ci, Field.RATE_ERROR, 3)
    for i in range(n):
        for k in range(3):
            alpha[i, k], rate_error[i, k] = attitude_rate_loop(
                wrap_angle(euler[i, k] - euler_d[i, k]), rate[i, k], rate_d[i, k], accel_d[i, k],
                state[i, k], angle_gain[i, k], rate_gain[i, k], rate_integral[i, k],
            )  # fmt: skip
    cascade.body_torque(euler, rate, wrench, cf, ci)


@compiled_part
def commit(applied, rot, cf, ci):
    """:meth:`PIDController.commit`: the observer and both integrals advance one control
    period (the position integral holds where the thrust vector was cut, ``Field.LIMITED``)."""
    cascade.observer_commit(applied, rot, cf, ci)
    n, dt = iv1(ci, IntField.PAR)[IntParam.N], fv1(cf, ci, Field.PAR)[Param.DT]
    err, integral = fv2(cf, ci, Field.FORMATION_ERROR, 3), fv2(cf, ci, Field.INTEGRAL, 3)
    ki, limit = fv2(cf, ci, Field.KI, 3), fv2(cf, ci, Field.INTEGRAL_LIMIT, 3)
    rate_error, state = fv2(cf, ci, Field.RATE_ERROR, 3), fv2(cf, ci, Field.RATE_STATE, 3)
    gain = fv2(cf, ci, Field.RATE_INTEGRAL, 3)
    rate_limit = fv2(cf, ci, Field.RATE_INTEGRAL_LIMIT, 3)
    hold = fv2(cf, ci, Field.LIMITED, 3)
    for i in range(n):
        for k in range(3):
            held = hold[i, k] != 0.0
            integral[i, k] = conditional_integral(integral[i, k], err[i, k], dt, ki[i, k],
                                                  limit[i, k], held)  # fmt: skip
            state[i, k] = conditional_integral(state[i, k], rate_error[i, k], dt, gain[i, k],
                                               rate_limit[i, k], False)  # fmt: skip


COMPILED = cascade.compiled_controller(Field, pack, compute, commit, integral=Field.INTEGRAL,
                                       thrust_limited=Field.LIMITED)  # fmt: skip
