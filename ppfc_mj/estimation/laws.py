"""The estimators' equations, one copy each (:mod:`ppfc_mj.lawkit` laws: elementwise, numpy on
``(n, 3)`` arrays, compilable on scalars).

Translation (per drone and world axis, :func:`kf_predict`, :func:`kf_update`): a linear Kalman
filter on ``x = [p, v, b]`` (position m, velocity m/s, accelerometer bias m/s^2 in the world
frame), driven by the accelerometer's world-frame acceleration ``u = R_hat f + g`` and the
semi-implicit step MuJoCo integrates with::

    v+ = v + T (u - b),   p+ = p + T v+,   b+ = b + w_b
    F = [[1, T, -T^2], [0, 1, -T], [0, 0, 1]],  G = [T^2, T, 0]
    P+ = F P F^T + G G^T q_a + diag(0, 0, q_b)

with ``q_a`` the accelerometer's white-noise variance per sample (m^2/s^4) and ``q_b`` the bias
walk's variance per step. A position fix ``z`` (variance ``r``) corrects with
``y = z - p_ref``, ``S = P_pp + r``, ``K = P[:, 0] / S``, ``x += K y``, ``P -= K P[0, :]``.
``P`` is held as its six distinct entries ``[pp, pv, pb, vv, vb, bb]``.

Attitude (per drone and body axis, :func:`att_predict`, :func:`att_update`): a multiplicative
filter on the attitude error ``dtheta`` (rad) and the gyroscope bias ``b_g`` (rad/s):
``q+ = q (x) exp((w_m - b_g) T)``, ``dtheta+ = dtheta - T db_g`` (the cross-coupling
``-[w]x dtheta T`` of the three axes is neglected: exact at rest, an approximation of
order ``|w| T`` per step otherwise), with ``P = [tt, tb, bb]``.

Complementary filters (:func:`cf_update`): the same prediction with fixed gains instead of ``P``.
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.lawkit import law

__all__ = ["kf_predict", "kf_update", "att_predict", "att_update", "cf_update", "residual"]


@law
def kf_predict(p, v, b, pp, pv, pb, vv, vb, bb, u, dt, qa, qb):
    """One prediction of the translational filter over ``dt`` s (module docstring):
    returns ``p, v, b`` and the six covariance entries."""
    v1 = v + dt * (u - b)
    p1 = p + dt * v1
    dt2 = dt * dt
    f00 = pp + dt * pv - dt2 * pb  # rows of F P
    f01 = pv + dt * vv - dt2 * vb
    f02 = pb + dt * vb - dt2 * bb
    f11 = vv - dt * vb
    f12 = vb - dt * bb
    return (
        p1, v1, b,
        f00 + dt * f01 - dt2 * f02 + dt2 * dt2 * qa,
        f01 - dt * f02 + dt2 * dt * qa,
        f02,
        f11 - dt * f12 + dt2 * qa,
        f12,
        bb + qb,
    )  # fmt: skip


@law
def kf_update(p, v, b, pp, pv, pb, vv, vb, bb, y, r, ok):
    """The correction of the translational filter by a position fix with innovation ``y`` (m)
    and variance ``r`` (m^2), where ``ok`` is 1.0 (a fix arrived); unchanged where 0.0."""
    s = np.maximum(pp + r, 1e-300)
    kp, kv, kb = ok * pp / s, ok * pv / s, ok * pb / s
    return (
        p + kp * y, v + kv * y, b + kb * y,
        pp - kp * pp, pv - kp * pv, pb - kp * pb,
        vv - kv * pv, vb - kv * pb, bb - kb * pb,
    )  # fmt: skip


@law
def att_predict(tt, tb, bb, dt, qg, qgb):
    """The attitude error's covariance over ``dt`` s: gyroscope white-noise variance ``qg``
    ((rad/s)^2 per sample), bias-walk variance ``qgb`` per step."""
    return tt - 2.0 * dt * tb + dt * dt * (bb + qg), tb - dt * bb, bb + qgb


@law
def att_update(tt, tb, bb, r, ok):
    """The attitude fix's gains ``k_theta, k_b`` and the corrected covariance (fix variance
    ``r`` rad^2 per axis; ``ok`` as for :func:`kf_update`)."""
    s = np.maximum(tt + r, 1e-300)
    kt, kb = ok * tt / s, ok * tb / s
    return kt, kb, tt - kt * tt, tb - kt * tb, bb - kb * tb


@law
def residual(rw, rx, ry, rz, mw, mx, my, mz):
    """The small rotation vector (rad) from the reference attitude ``r`` to the fix ``m``:
    ``2 sign(e_w) e_vec`` of ``e = r^-1 (x) m`` (first order in the angle)."""
    ew = rw * mw + rx * mx + ry * my + rz * mz
    ex = rw * mx - rx * mw - ry * mz + rz * my
    ey = rw * my + rx * mz - ry * mw - rz * mx
    ez = rw * mz - rx * my + ry * mx - rz * mw
    sign = 2.0 * (ew >= 0.0) - 1.0
    return 2.0 * sign * ex, 2.0 * sign * ey, 2.0 * sign * ez


@law
def cf_update(p, v, y, kp, kv, ok):
    """The complementary filter's correction: ``p += kp y``, ``v += kv y`` where ``ok``."""
    return p + ok * kp * y, v + ok * kv * y
