"""A formation PD with a compiled step: the second controller of docs/tutorial-controller.md.

``examples/my_controller.py`` writes a whole controller on numpy. This one reuses the cascade the
shipped PID and sliding-mode baselines share (:class:`~ppfc_mj.control.cascade.CascadeController`:
formation error ``E = H X_tilde``, the coupling, the flyable thrust vector, the safety filter, the
command filter and the rigid-body torque) and brings only its two laws, once each::

    E_ddot_des = -kp E - kd E_dot                          position: PD on the formation error
    alpha = Xi_d_ddot - kr e - kw (Xi_dot - Xi_d_dot)      attitude: PD on the wrapped error e

:func:`pd_accel` is a *law* (``ppfc_mj.lawkit.law``): numpy applies it to ``(n, 3)`` arrays in
:meth:`CascadePD.position_law`, and the compiled step :func:`compute` calls the very same
function on scalars inside its loops, so the two backends cannot drift apart. Select it with
``controller.kind: my_cascade:CascadePD`` and ``controller.backend: numba`` (the default) or
``numpy``; gains come from ``controller.params`` (1/s^2 and 1/s, per axis or one number)::

    PYTHONPATH=examples ppfc-mj run scenarios/paper_safe.yaml \\
        --set controller.kind=my_cascade:CascadePD --set controller.params.kp=16
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppfc_mj.control.base import CompiledController, ControllerContext
from ppfc_mj.control.cascade import CASCADE_TELEMETRY, CascadeController
from ppfc_mj.control.cascade import compiled as cascade
from ppfc_mj.control.cascade.compiled import IntField, IntParam
from ppfc_mj.control.cascade.controller import CascadeSettings, per_drone
from ppfc_mj.control.laws.attitude import wrap_angle
from ppfc_mj.jitkit import Layout, fv2, iv1
from ppfc_mj.lawkit import compiled_part, law

__all__ = ["CascadePD", "PDParams", "pd_accel"]

DEFAULTS = {"kp": 16.0, "kd": 8.0, "attitude_kp": 100.0, "attitude_kd": 20.0}
"""``controller.params`` keys and their defaults (1/s^2, 1/s, 1/s^2, 1/s)."""


@law
def pd_accel(e, e_dot, kp, kd):
    """PD acceleration ``-kp e - kd e_dot`` (per unit mass or inertia)."""
    return -kp * e - kd * e_dot


@dataclass(frozen=True)
class PDParams:
    """The gains ``(3,)`` each and the cascade's shared keys."""

    kp: np.ndarray
    kd: np.ndarray
    attitude_kp: np.ndarray
    attitude_kd: np.ndarray
    cascade: CascadeSettings


class CascadePD(CascadeController):
    """PD on the formation error and on the attitude, on the shipped cascade."""

    telemetry_widths = dict(CASCADE_TELEMETRY)  # the five required series, nothing of its own

    def __init__(self, context: ControllerContext, params: PDParams) -> None:
        n = context.n_drones
        self.kp, self.kd = per_drone(params.kp, n), per_drone(params.kd, n)
        self.kr, self.kw = per_drone(params.attitude_kp, n), per_drone(params.attitude_kd, n)
        super().__init__(context, params.cascade)

    @classmethod
    def params_from(cls, config: Mapping[str, Any]) -> PDParams:
        """``controller.params`` -> the gains (a ``ValueError`` is the scenario's error)."""
        given = dict(config.get("params") or {})
        unknown = sorted(set(given) - set(DEFAULTS))
        if unknown:
            raise ValueError(f"params: unknown key '{unknown[0]}' (takes {', '.join(DEFAULTS)})")
        gains = {}
        for key, default in DEFAULTS.items():
            value = np.broadcast_to(np.asarray(given.get(key, default), dtype=float), (3,))
            if not np.all(np.isfinite(value)) or np.any(value <= 0):
                raise ValueError(f"params.{key}: every gain must be a finite number > 0")
            gains[key] = value.copy()
        return PDParams(**gains, cascade=CascadeSettings.from_config(config))

    def reset_state(self) -> None:
        pass  # a PD has no state

    def position_law(self, err: np.ndarray, err_dot: np.ndarray) -> np.ndarray:
        return pd_accel(err, err_dot, self.kp, self.kd)

    def attitude_law(
        self, err: np.ndarray, rate: np.ndarray, rate_d: np.ndarray, accel_d: np.ndarray
    ) -> np.ndarray:
        return accel_d + pd_accel(err, rate - rate_d, self.kr, self.kw)

    def advance(self) -> None:
        pass

    def gains(self) -> dict[str, dict[str, list[float]]]:
        m = float(self.mass[0])
        return {
            "per_unit": {"kp": self.kp[0].tolist(), "kd": self.kd[0].tolist()},
            "drone0": {"stiffness_N_per_m": (m * self.kp[0]).tolist()},
        }

    @classmethod
    def compiled(cls) -> CompiledController:
        return COMPILED


# --- the compiled step: the cascade's buffers plus four gain fields, the laws above on scalars

Field = cascade.extend("Field", "KP", "KD", "KR", "KW")


def pack(ctrl: CascadePD) -> Layout:
    """The buffers of a reset :class:`CascadePD`: the cascade's, then its gains."""
    own = ((Field.KP, ctrl.kp), (Field.KD, ctrl.kd), (Field.KR, ctrl.kr), (Field.KW, ctrl.kw))
    return cascade.pack(ctrl, Field, own)


@compiled_part
def compute(t, x_d, v_d, a_d, yaw_d, pos, vel, euler, rate, rot, received, wrench, cf, ci):
    """:meth:`CascadePD.compute`, drone by drone (``CompiledController.compute``'s arguments)."""
    n = iv1(ci, IntField.PAR)[IntParam.N]
    cascade.formation_error(t, x_d, v_d, pos, vel, received, cf, ci)
    err, err_dot = fv2(cf, ci, Field.FORMATION_ERROR, 3), fv2(cf, ci, Field.ERR_DOT, 3)
    kp, kd = fv2(cf, ci, Field.KP, 3), fv2(cf, ci, Field.KD, 3)
    e_ddot = fv2(cf, ci, Field.E_DDOT, 3)
    for i in range(n):
        for c in range(3):
            e_ddot[i, c] = pd_accel(err[i, c], err_dot[i, c], kp[i, c], kd[i, c])
    cascade.wrench_from_demand(a_d, yaw_d, pos, vel, rot, received, wrench, cf, ci)
    euler_d, rate_d = fv2(cf, ci, Field.EULER_DESIRED, 3), fv2(cf, ci, Field.RATE_D, 3)
    accel_d, alpha = fv2(cf, ci, Field.ACCEL_D, 3), fv2(cf, ci, Field.ALPHA, 3)
    kr, kw = fv2(cf, ci, Field.KR, 3), fv2(cf, ci, Field.KW, 3)
    for i in range(n):
        for c in range(3):
            e = wrap_angle(euler[i, c] - euler_d[i, c])
            alpha[i, c] = accel_d[i, c] + pd_accel(e, rate[i, c] - rate_d[i, c], kr[i, c],
                                                   kw[i, c])  # fmt: skip
    cascade.body_torque(euler, rate, wrench, cf, ci)


COMPILED = cascade.compiled_controller(Field, pack, compute)
