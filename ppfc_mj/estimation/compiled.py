"""The estimators' step compiled: :class:`CompiledFilter`, the twin of
:class:`~ppfc_mj.estimation.filters.Ekf` and :class:`~ppfc_mj.estimation.filters.Complementary`
that an estimating run on the compiled backend (``controller.backend: numba``) uses.

One compiled function (:func:`_make_step`, a :class:`~ppfc_mj.jitkit.CompiledStep`) loops over
the drones and calls the laws of :mod:`ppfc_mj.estimation.laws` and :mod:`ppfc_mj.rotation` on
scalars, in the order of the numpy twin's ``step`` (no law is copied; ``tests/test_estimation.py``
holds the two equal to 1e-12). The numpy filter costs about 180 us a control step at 4 drones, in
some 150 small array operations; this one a few microseconds.

The state lives in a few arrays the step updates in place: ``x`` ``(n, 16)`` (position,
velocity, accelerometer bias, attitude quaternion wxyz, gyroscope bias), the covariances ``P``
``(6, n, 3)`` and ``A`` ``(3, n, 3)`` (as in the numpy filter), the history rings, the logged
series ``(8, n, 3)`` in :data:`~ppfc_mj.estimation.filters.ESTIMATES` order and ``out``
``(n, 12)``: the Euler rates and the row-major rotation handed to the controller.
"""

from __future__ import annotations

import functools
import sys
from types import SimpleNamespace
from typing import Any

import numpy as np

from ppfc_mj.estimation.filters import (
    ESTIMATES,
    Estimate,
    EstimatorSpec,
    complementary_gains,
    history_rings,
    initial_covariances,
)
from ppfc_mj.estimation.laws import (
    att_predict,
    att_update,
    cf_update,
    kf_predict,
    kf_update,
    residual,
)
from ppfc_mj.jitkit import CompiledStep
from ppfc_mj.rotation import (
    body_to_euler_rates,
    quat_exp,
    quat_mul,
    quat_to_rotation,
    rotation_to_euler,
)

__all__ = ["CompiledFilter", "filter_step"]

EKF, COMPLEMENTARY = 0, 1
_P, _V, _B, _Q, _BG = 0, 3, 6, 9, 13  # columns of x


def _make_step(version: int):
    """The step of both filters over every drone (module docstring); ``kind`` picks one."""

    def step(k, kind, c, prm, ipr, x, P, A, ph, qh, accel, gyro, fix, fix_ok, att, att_ok, log,
             out):  # fmt: skip
        if k < 0:
            return version
        dt, gravity, qa, qb, qg, qgb = prm[0], prm[1], prm[2], prm[3], prm[4], prm[5]
        fix_var, att_var, kp, kv, ka, ki = prm[6], prm[7], prm[8], prm[9], prm[10], prm[11]
        fix_delay, att_delay, compensate = ipr[0], ipr[1], ipr[2] != 0
        depth = ph.shape[0]
        g = np.array([0.0, 0.0, -gravity])
        w, u, y, ra, dth = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
        for i in range(x.shape[0]):
            s = x[i]
            for a in range(3):  # the attitude, propagated with the bias-corrected gyro
                w[a] = gyro[i, a] - s[_BG + a]
            qw, qx, qy, qz = s[_Q], s[_Q + 1], s[_Q + 2], s[_Q + 3]
            if c > 0:
                ew, ex, ey, ez = quat_exp(w[0] * dt, w[1] * dt, w[2] * dt)
                qw, qx, qy, qz = quat_mul(qw, qx, qy, qz, ew, ex, ey, ez)
                norm = np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
                qw, qx, qy, qz = qw / norm, qx / norm, qy / norm, qz / norm
                r = quat_to_rotation(qw, qx, qy, qz)  # u = R_hat f + g
                for a in range(3):
                    u[a] = (r[3 * a] * accel[i, 0] + r[3 * a + 1] * accel[i, 1]
                            + r[3 * a + 2] * accel[i, 2] + g[a])  # fmt: skip
                if kind == EKF:
                    for a in range(3):
                        A[0, i, a], A[1, i, a], A[2, i, a] = att_predict(
                            A[0, i, a], A[1, i, a], A[2, i, a], dt, qg, qgb
                        )
                    f2 = (u[0] - g[0]) ** 2 + (u[1] - g[1]) ** 2 + (u[2] - g[2]) ** 2
                    tt = A[0, i, 0] + A[0, i, 1] + A[0, i, 2]
                    for a in range(3):  # the tilt's variance as in Ekf._tilt
                        pr = kf_predict(s[_P + a], s[_V + a], s[_B + a], P[0, i, a], P[1, i, a],
                                        P[2, i, a], P[3, i, a], P[4, i, a], P[5, i, a], u[a], dt,
                                        qa + f2 * (tt - A[0, i, a]) * 0.5, qb)  # fmt: skip
                        s[_P + a], s[_V + a], s[_B + a] = pr[0], pr[1], pr[2]
                        for m in range(6):
                            P[m, i, a] = pr[3 + m]
                else:
                    for a in range(3):
                        s[_V + a] = s[_V + a] + dt * u[a]
                        s[_P + a] = s[_P + a] + dt * s[_V + a]
            # the innovations, against the estimate of the fix's time where compensated
            lp = (c - fix_delay) % depth if compensate and fix_delay > 0 else -1
            for a in range(3):
                y[a] = fix[i, a] - (ph[lp, i, a] if lp >= 0 else s[_P + a])
            if compensate and att_delay > 0:
                la = (c - att_delay) % depth
                rw, rx, ry, rz = qh[la, i, 0], qh[la, i, 1], qh[la, i, 2], qh[la, i, 3]
            else:
                rw, rx, ry, rz = qw, qx, qy, qz
            ra[0], ra[1], ra[2] = residual(rw, rx, ry, rz, att[i, 0], att[i, 1], att[i, 2],
                                           att[i, 3])  # fmt: skip
            for a in range(3):
                log[6, i, a] = y[a] if fix_ok[i] > 0 else np.nan
                log[7, i, a] = ra[a] if att_ok[i] > 0 else np.nan
            ok = att_ok[i]  # the attitude fix's correction
            for a in range(3):
                if kind == EKF:
                    kt, kb, A[0, i, a], A[1, i, a], A[2, i, a] = att_update(
                        A[0, i, a], A[1, i, a], A[2, i, a], att_var, ok
                    )
                    dth[a] = kt * ra[a]
                    s[_BG + a] = s[_BG + a] + kb * ra[a]
                else:
                    dth[a] = ok * ka * ra[a]
                    s[_BG + a] = s[_BG + a] - ok * ki * ra[a]
            ew, ex, ey, ez = quat_exp(dth[0], dth[1], dth[2])
            qw, qx, qy, qz = quat_mul(qw, qx, qy, qz, ew, ex, ey, ez)
            for a in range(3):  # the position fix's correction, and the rings shifted by it
                p0 = s[_P + a]
                if kind == EKF:
                    up = kf_update(s[_P + a], s[_V + a], s[_B + a], P[0, i, a], P[1, i, a],
                                   P[2, i, a], P[3, i, a], P[4, i, a], P[5, i, a], y[a], fix_var,
                                   fix_ok[i])  # fmt: skip
                    s[_P + a], s[_V + a], s[_B + a] = up[0], up[1], up[2]
                    for m in range(6):
                        P[m, i, a] = up[3 + m]
                    log[3, i, a], log[4, i, a], log[5, i, a] = P[0, i, a], P[3, i, a], A[0, i, a]
                else:
                    s[_P + a], s[_V + a] = cf_update(s[_P + a], s[_V + a], y[a], kp, kv,
                                                     fix_ok[i])  # fmt: skip
                for d in range(depth):
                    ph[d, i, a] += s[_P + a] - p0
            for d in range(depth):
                qh[d, i, 0], qh[d, i, 1], qh[d, i, 2], qh[d, i, 3] = quat_mul(
                    qh[d, i, 0], qh[d, i, 1], qh[d, i, 2], qh[d, i, 3], ew, ex, ey, ez
                )
            s[_Q], s[_Q + 1], s[_Q + 2], s[_Q + 3] = qw, qx, qy, qz
            now = c % depth  # the estimate of now, kept for later late fixes; what is handed on
            for a in range(3):
                ph[now, i, a] = s[_P + a]
            qh[now, i, 0], qh[now, i, 1], qh[now, i, 2], qh[now, i, 3] = qw, qx, qy, qz
            r = quat_to_rotation(qw, qx, qy, qz)
            phi, theta, psi = rotation_to_euler(r[0], r[3], r[6], r[7], r[8])
            out[i, 0], out[i, 1], out[i, 2] = body_to_euler_rates(phi, theta, w[0], w[1], w[2])
            for m in range(9):
                out[i, 3 + m] = r[m]
            for a in range(3):
                log[0, i, a], log[1, i, a] = s[_P + a], s[_V + a]
            log[2, i, 0], log[2, i, 1], log[2, i, 2] = phi, theta, psi
        return version

    return step


@functools.cache
def filter_step() -> CompiledStep:
    """The compiled filter step (built once per process, cached on disk by law digest)."""
    return CompiledStep(_make_step, "estimator step", sys.modules[__name__])


class CompiledFilter:
    """``ekf`` or ``complementary`` (``spec.kind``) on the compiled step, started at the known
    state ``p0, v0`` ``(n, 3)``, ``q0`` ``(n, 4)``; the numpy filters' attributes as views."""

    def __init__(self, spec: EstimatorSpec, p0: np.ndarray, v0: np.ndarray, q0: np.ndarray):
        n = len(p0)
        self.s, self.n = spec, n
        self.kind = {"ekf": EKF, "complementary": COMPLEMENTARY}[spec.kind]
        self.x = np.zeros((n, 16))
        self.x[:, _P : _P + 3], self.x[:, _V : _V + 3], self.x[:, _Q : _Q + 4] = p0, v0, q0
        self.P, self.A = initial_covariances(spec, n)  # not read by the complementary step
        self._ph, self._qh = history_rings(spec, self.p, self.q)
        self._prm = np.array([spec.dt, spec.gravity, spec.qa, spec.qb, spec.qg, spec.qgb,
                              spec.fix_var, spec.att_var, *complementary_gains(spec)])  # fmt: skip
        self._ipr = np.array([spec.fix_delay, spec.att_delay, int(spec.compensate)], np.int64)
        assert set(ESTIMATES.values()) == {3}
        self._log = np.full((len(ESTIMATES), n, 3), np.nan)
        self.logged = {name: self._log[k] for k, name in enumerate(ESTIMATES)}
        self._out = np.zeros((n, 12))
        self._step = filter_step()
        self._step.prepare(*self._args(0, _blank(n)))

    p = property(lambda self: self.x[:, _P : _P + 3])
    v = property(lambda self: self.x[:, _V : _V + 3])
    b = property(lambda self: self.x[:, _B : _B + 3])
    q = property(lambda self: self.x[:, _Q : _Q + 4])
    bg = property(lambda self: self.x[:, _BG : _BG + 3])

    def _args(self, c: int, rd: Any) -> tuple:
        return (self.kind, c, self._prm, self._ipr, self.x, self.P, self.A, self._ph,
                self._qh, rd.accel, rd.gyro, rd.fix, rd.fix_ok, rd.att, rd.att_ok, self._log,
                self._out)  # fmt: skip

    def step(self, c: int, rd: Any) -> Estimate:
        """The estimate at control step ``c`` from its readings ``rd`` (as the numpy twin's)."""
        self._step.function(0, *self._args(c, rd))
        lg, out = self._log, self._out
        return Estimate(lg[0].copy(), lg[1].copy(), lg[2].copy(), out[:, :3].copy(),
                        out[:, 3:].reshape(self.n, 3, 3).copy())  # fmt: skip


def _blank(n: int) -> SimpleNamespace:
    """Readings of the right types for :meth:`CompiledStep.prepare` (not flown)."""
    z = np.zeros((n, 3))
    return SimpleNamespace(accel=z, gyro=z, fix=z, fix_ok=np.zeros(n),
                           att=np.tile([1.0, 0, 0, 0], (n, 1)), att_ok=np.zeros(n))  # fmt: skip
