"""The estimators: from the sensors' readings to the state the controller sees.

``estimator.kind`` picks one (:func:`make_estimator`): ``ekf`` (:class:`Ekf`), a Kalman filter
that predicts with the IMU at every control step and corrects with the position and attitude
fixes (:mod:`ppfc_mj.estimation.laws`), or ``complementary`` (:class:`Complementary`), the same
prediction with fixed gains. Both start from the drones' known initial state (their launch
state, ``drones[*]``) and see nothing else of the truth: only :class:`Readings`-like arrays
(``accel``, ``gyro``, ``fix``, ``fix_ok``, ``att``, ``att_ok``).

Latency: a fix of ``d`` control steps ago is compared with the estimate of then (a ring of the
last ``d + 1`` estimates, each shifted by the corrections made since) and its correction applied
now, with the current covariance (the delayed-state approximation; unbiased for a fix that is
late by ``d`` steps).
``latency_compensation: false`` compares it with the estimate of now instead (a biased filter,
kept to show the bias).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ppfc_mj.estimation.laws import (
    att_predict,
    att_update,
    cf_update,
    kf_predict,
    kf_update,
    residual,
)
from ppfc_mj.rotation import (
    body_to_euler_rates,
    quat_exp,
    quat_mul,
    quat_to_rotation,
    rotation_to_euler,
)

__all__ = ["EstimatorSpec", "Estimate", "Ekf", "Complementary", "make_estimator", "ESTIMATES",
           "complementary_gains", "history_rings", "initial_covariances"]  # fmt: skip

ESTIMATES: dict[str, int] = {
    "estimate_position": 3,  # m, world
    "estimate_velocity": 3,  # m/s, world
    "estimate_euler": 3,  # rad, ZYX
    "estimate_var_position": 3,  # m^2: the covariance diagonal (NaN for complementary)
    "estimate_var_velocity": 3,  # m^2/s^2
    "estimate_var_attitude": 3,  # rad^2, body axes
    "innovation_position": 3,  # m: fix minus the estimate it is compared with (NaN: no fix)
    "innovation_attitude": 3,  # rad: the attitude fix's residual rotation vector (NaN: none)
}
"""The series an estimating run logs (per drone), in log order."""


@dataclass(frozen=True)
class EstimatorSpec:
    """An estimator's model of its sensors (the sensors' datasheet values) and its settings.

    Attributes:
        kind: ``ekf`` or ``complementary``. dt: control period, s. gravity: m/s^2.
        qa: accelerometer white-noise variance per sample, (m/s^2)^2; qb: accelerometer
            bias-walk variance per step, (m/s^2)^2; qg, qgb: the gyroscope's, (rad/s)^2.
        accel_bias_var, gyro_bias_var: initial bias variances.
        fix_var: position fix variance, m^2; fix_delay: its latency in control steps;
        fix_period: s between fixes. att_var, att_delay, att_period: the attitude fix's.
        compensate: compare a late fix with the estimate of its time.
        position_bandwidth, attitude_bandwidth, bias_bandwidth: the complementary filter's
            crossover frequencies, rad/s.
    """

    kind: str
    dt: float
    gravity: float
    qa: float
    qb: float
    qg: float
    qgb: float
    accel_bias_var: float
    gyro_bias_var: float
    fix_var: float
    fix_delay: int
    fix_period: float
    att_var: float
    att_delay: int
    att_period: float
    compensate: bool = True
    position_bandwidth: float = 6.0
    attitude_bandwidth: float = 10.0
    bias_bandwidth: float = 0.5


@dataclass
class Estimate:
    """What the estimator hands the controller: ``(n, 3)`` position m, velocity m/s, ZYX
    angles rad, their rates rad/s, ``(n, 3, 3)`` rotation body -> world."""

    position: np.ndarray
    velocity: np.ndarray
    euler: np.ndarray
    euler_rate: np.ndarray
    rotation: np.ndarray


def _rotation(q: np.ndarray) -> np.ndarray:
    r = np.stack(np.broadcast_arrays(*quat_to_rotation(*q.T)), axis=-1)
    return r.reshape(len(q), 3, 3)


class _Filter:
    """What both estimators share: the state, the history ring, the prediction's attitude."""

    def __init__(self, spec: EstimatorSpec, p0: np.ndarray, v0: np.ndarray, q0: np.ndarray):
        n = len(p0)
        self.s, self.n = spec, n
        self.p, self.v = np.array(p0, dtype=float), np.array(v0, dtype=float)
        self.b = np.zeros((n, 3))  # accelerometer bias, world frame
        self.q, self.bg = np.array(q0, dtype=float), np.zeros((n, 3))
        self._ph, self._qh = history_rings(spec, self.p, self.q)
        self._g = np.array([0.0, 0.0, -spec.gravity])
        self.logged = {name: np.full((n, w), np.nan) for name, w in ESTIMATES.items()}

    def _attitude(self, c: int, gyro: np.ndarray) -> np.ndarray:
        """Propagate ``q`` with the bias-corrected gyro; the body rates used (rad/s)."""
        w = gyro - self.bg
        if c > 0:
            e = quat_exp(*(w * self.s.dt).T)
            self.q = np.stack(quat_mul(*self.q.T, *e), axis=-1)
            self.q /= np.linalg.norm(self.q, axis=1, keepdims=True)
        return w

    def _reference(self, c: int, delay: int, hist: np.ndarray, now: np.ndarray) -> np.ndarray:
        if not self.s.compensate or delay == 0:
            return now
        return hist[(c - delay) % len(hist)]

    def _innovations(self, c: int, rd: Any) -> tuple[np.ndarray, np.ndarray]:
        s = self.s
        y = rd.fix - self._reference(c, s.fix_delay, self._ph, self.p)
        qr = self._reference(c, s.att_delay, self._qh, self.q)
        ra = np.stack(residual(*qr.T, *rd.att.T), axis=-1)
        lg = self.logged
        lg["innovation_position"][...] = np.where(rd.fix_ok[:, None] > 0, y, np.nan)
        lg["innovation_attitude"][...] = np.where(rd.att_ok[:, None] > 0, ra, np.nan)
        return y, ra

    def _shift(self, dp: np.ndarray, dtheta: np.ndarray) -> None:
        """Apply a correction made now to the stored estimates too: a later late fix is then
        compared with the estimate of its time as corrected since (fixes closer together than
        their latency are not counted twice)."""
        self._ph += dp
        e = np.stack(quat_exp(*dtheta.T), axis=-1)
        self._qh[...] = np.stack(quat_mul(*np.moveaxis(self._qh, -1, 0), *e.T), axis=-1)

    def _finish(self, c: int, w: np.ndarray) -> Estimate:
        depth = len(self._ph)
        self._ph[c % depth], self._qh[c % depth] = self.p, self.q
        rot = _rotation(self.q)
        euler = np.stack(
            rotation_to_euler(rot[:, 0, 0], rot[:, 1, 0], rot[:, 2, 0], rot[:, 2, 1], rot[:, 2, 2]),
            axis=-1,
        )
        rates = np.stack(body_to_euler_rates(euler[:, 0], euler[:, 1], *w.T), axis=-1)
        lg = self.logged
        lg["estimate_position"][...], lg["estimate_velocity"][...] = self.p, self.v
        lg["estimate_euler"][...] = euler
        return Estimate(self.p.copy(), self.v.copy(), euler, rates, rot)

    def _world_accel(self, accel: np.ndarray) -> np.ndarray:
        """``u = R_hat f + g``: the accelerometer's acceleration in the world frame."""
        return np.einsum("nij,nj->ni", _rotation(self.q), accel) + self._g


class Ekf(_Filter):
    """The Kalman filter of :mod:`ppfc_mj.estimation.laws` (translation per world axis,
    multiplicative attitude per body axis)."""

    def __init__(self, spec: EstimatorSpec, p0: np.ndarray, v0: np.ndarray, q0: np.ndarray):
        super().__init__(spec, p0, v0, q0)
        n = self.n
        self.P, self.A = initial_covariances(spec, n)

    def _tilt(self, u: np.ndarray, tt: np.ndarray) -> np.ndarray:
        """``(n, 3)`` the variance (m/s^2)^2 the attitude error adds to ``u``, treated as
        white: ``|f|^2`` times the attitude variance of the two other axes (the filter does not
        carry the attitude-translation cross-covariance: the documented approximation)."""
        f2 = np.sum((u - self._g) ** 2, axis=1, keepdims=True)
        return f2 * (tt.sum(axis=1, keepdims=True) - tt) * 0.5

    def step(self, c: int, rd: Any) -> Estimate:
        """The estimate at control step ``c`` from its readings ``rd``."""
        s, P, A = self.s, self.P, self.A
        w = self._attitude(c, rd.gyro)
        if c > 0:
            A[...] = att_predict(A[0], A[1], A[2], s.dt, s.qg, s.qgb)
            u = self._world_accel(rd.accel)
            out = kf_predict(self.p, self.v, self.b, *P, u, s.dt, s.qa + self._tilt(u, A[0]), s.qb)
            self.p, self.v, self.b = out[0], out[1], out[2]
            P[...] = out[3:]
        y, ra = self._innovations(c, rd)
        ok = rd.att_ok[:, None]
        kt, kb, A[0], A[1], A[2] = att_update(A[0], A[1], A[2], s.att_var, ok)
        dtheta = kt * ra
        self.q = np.stack(quat_mul(*self.q.T, *quat_exp(*dtheta.T)), axis=-1)
        self.bg = self.bg + kb * ra
        out = kf_update(self.p, self.v, self.b, *P, y, s.fix_var, rd.fix_ok[:, None])
        self._shift(out[0] - self.p, dtheta)
        self.p, self.v, self.b = out[0], out[1], out[2]
        P[...] = out[3:]
        lg = self.logged
        lg["estimate_var_position"][...], lg["estimate_var_velocity"][...] = P[0], P[3]
        lg["estimate_var_attitude"][...] = A[0]
        return self._finish(c, w)


class Complementary(_Filter):
    """Fixed-gain filters: position and velocity corrected with ``kp = min(1, 2 w_p T_fix)``,
    ``kv = w_p^2 T_fix`` (a critically damped second-order loop of crossover ``w_p`` rad/s);
    attitude with ``k = min(1, w_a T_att)`` and the gyro bias integrated with ``w_b w_a T_att``
    (a Mahony-type filter). No accelerometer bias, no covariance (logged as NaN)."""

    def __init__(self, spec: EstimatorSpec, p0: np.ndarray, v0: np.ndarray, q0: np.ndarray):
        super().__init__(spec, p0, v0, q0)
        self.kp, self.kv, self.ka, self.ki = complementary_gains(spec)

    def step(self, c: int, rd: Any) -> Estimate:
        """The estimate at control step ``c`` from its readings ``rd``."""
        s = self.s
        w = self._attitude(c, rd.gyro)
        if c > 0:
            self.v = self.v + s.dt * self._world_accel(rd.accel)
            self.p = self.p + s.dt * self.v
        y, ra = self._innovations(c, rd)
        ok = rd.att_ok[:, None]
        dtheta = ok * self.ka * ra
        self.q = np.stack(quat_mul(*self.q.T, *quat_exp(*dtheta.T)), axis=-1)
        self.bg = self.bg - ok * self.ki * ra
        p, self.v = cf_update(self.p, self.v, y, self.kp, self.kv, rd.fix_ok[:, None])
        self._shift(p - self.p, dtheta)
        self.p = p
        return self._finish(c, w)


def history_rings(spec: EstimatorSpec, p: np.ndarray, q: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The rings of the last ``max(delays) + 1`` position and attitude estimates, each filled
    with the start ``p`` ``(n, 3)``, ``q`` ``(n, 4)`` (module docstring: latency)."""
    depth = max(spec.fix_delay, spec.att_delay) + 1
    return np.repeat(p[None], depth, axis=0), np.repeat(q[None], depth, axis=0)


def initial_covariances(spec: EstimatorSpec, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The EKF's ``P`` ``(6, n, 3)`` ``[pp, pv, pb, vv, vb, bb]`` and ``A`` ``(3, n, 3)``
    ``[tt, tb, bb]`` at the start: the known state, unknown biases."""
    P, A = np.zeros((6, n, 3)), np.zeros((3, n, 3))
    P[5], A[2] = spec.accel_bias_var, spec.gyro_bias_var
    return P, A


def complementary_gains(spec: EstimatorSpec) -> tuple[float, float, float, float]:
    """The complementary filter's ``kp, kv, ka, ki`` (:class:`Complementary`)."""
    wp, wa = spec.position_bandwidth, spec.attitude_bandwidth
    return (min(1.0, 2.0 * wp * spec.fix_period), wp * wp * spec.fix_period,
            min(1.0, wa * spec.att_period), spec.bias_bandwidth * wa * spec.att_period)  # fmt: skip


def make_estimator(spec: EstimatorSpec, p0: np.ndarray, v0: np.ndarray, q0: np.ndarray) -> Any:
    """The estimator of ``spec.kind`` started at the known state ``p0, v0`` ``(n, 3)``,
    ``q0`` ``(n, 4)`` (wxyz)."""
    return {"ekf": Ekf, "complementary": Complementary}[spec.kind](spec, p0, v0, q0)
