"""Attitude conventions of ppfc-mj, in one place.

- Attitude ``Xi = (phi, theta, psi)``: ZYX Euler angles in rad, ``R = Rz(psi) Ry(theta) Rx(phi)``
  maps body-frame vectors to the world frame (z up).
- Quaternions are MuJoCo's ``wxyz`` order (unit, scalar first); Rerun's ``xyzw`` is converted only
  at the logging boundary.
- Euler rates from body rates: ``Xi_dot = T(phi, theta) @ omega_body`` with
  ``T = [[1, s_phi t_theta, c_phi t_theta], [0, c_phi, -s_phi], [0, s_phi/c_theta, c_phi/c_theta]]``
  (singular at ``theta = +-pi/2``).

The conversions are laws (:mod:`ppfc_mj.lawkit`): elementwise functions of the components that
the plant's read-out, the sensors and the compiled step share. The array functions below
(``(..., k)`` in, ``(..., m)`` out) apply them to whole arrays.
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.lawkit import law

__all__ = [
    "quat_to_rotation",
    "rotation_to_euler",
    "body_to_euler_rates",
    "euler_to_rotation",
    "rotate",
    "quat_mul",
    "quat_exp",
    "euler_zyx_to_quat_wxyz",
    "quat_wxyz_to_euler_zyx",
    "quat_wxyz_to_matrix",
    "euler_zyx_to_matrix",
    "matrix_to_euler_zyx",
    "euler_rate_matrix",
    "body_rates_to_euler_rates",
]


# --- laws (elementwise) ------------------------------------------------------------------------


@law
def quat_to_rotation(w, x, y, z):
    """``R`` (row-major, 9 entries) of the quaternion ``(w, x, y, z)``, divided by ``|q|^2`` so
    that any nonzero ``q`` gives a rotation."""
    n2 = w * w + x * x + y * y + z * z
    return (
        (w * w + x * x - y * y - z * z) / n2,
        (2.0 * (x * y) - 2.0 * (w * z)) / n2,
        (2.0 * (x * z) + 2.0 * (w * y)) / n2,
        (2.0 * (x * y) + 2.0 * (w * z)) / n2,
        (w * w - x * x + y * y - z * z) / n2,
        (2.0 * (y * z) - 2.0 * (w * x)) / n2,
        (2.0 * (x * z) - 2.0 * (w * y)) / n2,
        (2.0 * (y * z) + 2.0 * (w * x)) / n2,
        (w * w - x * x - y * y + z * z) / n2,
    )


@law
def rotation_to_euler(r00, r10, r20, r21, r22):
    """ZYX angles from the entries of ``R``: ``phi = atan2(R21, R22)``,
    ``theta = -asin(R20)`` (clipped to [-pi/2, pi/2]), ``psi = atan2(R10, R00)``."""
    return (
        np.arctan2(r21, r22),
        np.arcsin(np.minimum(np.maximum(-r20, -1.0), 1.0)),
        np.arctan2(r10, r00),
    )


@law
def body_to_euler_rates(phi, theta, p, q, r):
    """``Xi_dot = T(phi, theta) @ (p, q, r)`` without forming ``T``."""
    sr, cr = np.sin(phi), np.cos(phi)
    psi_dot = (q * sr + r * cr) / np.cos(theta)
    return psi_dot * np.sin(theta) + p, q * cr - r * sr, psi_dot


@law
def euler_to_rotation(phi, theta, psi):
    """``R = Rz(psi) Ry(theta) Rx(phi)``, row-major, 9 entries."""
    cr, cp, cy = np.cos(phi), np.cos(theta), np.cos(psi)
    sr, sp, sy = np.sin(phi), np.sin(theta), np.sin(psi)
    return (
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
        -sp,
        cp * sr,
        cp * cr,
    )


@law
def rotate(rot, v0, v1, v2):
    """``R @ v`` for a rotation ``rot[..., 3, 3]`` and a vector given by its components."""
    return (
        rot[..., 0, 0] * v0 + rot[..., 0, 1] * v1 + rot[..., 0, 2] * v2,
        rot[..., 1, 0] * v0 + rot[..., 1, 1] * v1 + rot[..., 1, 2] * v2,
        rot[..., 2, 0] * v0 + rot[..., 2, 1] * v1 + rot[..., 2, 2] * v2,
    )


@law
def quat_mul(aw, ax, ay, az, bw, bx, by, bz):
    """The Hamilton product ``a (x) b`` of two quaternions (scalar first)."""
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


@law
def quat_exp(wx, wy, wz):
    """The unit quaternion of the rotation vector ``(wx, wy, wz)`` (rad): angle ``|w|`` about
    ``w / |w|``; ``(1, 0, 0, 0)`` for ``w = 0``."""
    angle = np.sqrt(wx * wx + wy * wy + wz * wz)
    half = 0.5 * angle
    s = np.sin(half) / np.maximum(angle, 1e-150)  # sin(|w|/2) / |w|, finite at w = 0
    return np.cos(half), wx * s, wy * s, wz * s


# --- array functions ---------------------------------------------------------------------------


def _matrix(entries: tuple, out: np.ndarray | None) -> np.ndarray:
    r = np.stack(np.broadcast_arrays(*entries), axis=-1)
    r = r.reshape(*r.shape[:-1], 3, 3)
    if out is None:
        return r
    out[...] = r
    return out


def quat_wxyz_to_matrix(quat_wxyz: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Rotation matrix (body -> world) of ``(..., 4)`` quaternions, scalar first (MuJoCo's
    ``qpos[3:7]``): ``(..., 3, 3)`` with ``v_world = R @ v_body``; exact for any nonzero ``q``."""
    q = np.asarray(quat_wxyz, dtype=float)
    return _matrix(quat_to_rotation(q[..., 0], q[..., 1], q[..., 2], q[..., 3]), out)


def euler_zyx_to_matrix(euler: np.ndarray) -> np.ndarray:
    """``R = Rz(psi) Ry(theta) Rx(phi)`` from ``(..., 3)`` angles in rad; ``(..., 3, 3)``."""
    e = np.asarray(euler, dtype=float)
    return _matrix(euler_to_rotation(e[..., 0], e[..., 1], e[..., 2]), None)


def matrix_to_euler_zyx(rotation: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """ZYX Euler angles (phi, theta, psi) in rad of ``(..., 3, 3)`` rotation matrices; phi and psi
    lie in (-pi, pi]."""
    r = np.asarray(rotation, dtype=float)
    angles = rotation_to_euler(r[..., 0, 0], r[..., 1, 0], r[..., 2, 0], r[..., 2, 1], r[..., 2, 2])
    if out is None:
        out = np.empty((*r.shape[:-2], 3))
    for k in range(3):
        out[..., k] = angles[k]
    return out


def euler_zyx_to_quat_wxyz(euler: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of ``R = Rz(psi) Ry(theta) Rx(phi)``,
    ``q = q_z(psi) q_y(theta) q_x(phi)``; ``(..., 3)`` rad -> ``(..., 4)``."""
    h = 0.5 * np.asarray(euler, dtype=float)
    cr, cp, cy = np.cos(h[..., 0]), np.cos(h[..., 1]), np.cos(h[..., 2])
    sr, sp, sy = np.sin(h[..., 0]), np.sin(h[..., 1]), np.sin(h[..., 2])
    return np.stack(
        (
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ),
        axis=-1,
    )


def quat_wxyz_to_euler_zyx(quat_wxyz: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """ZYX Euler angles of ``(..., 4)`` unit quaternions (wxyz); the inverse of
    :func:`euler_zyx_to_quat_wxyz` for ``|theta| < pi/2`` (``q`` and ``-q`` give the same)."""
    return matrix_to_euler_zyx(quat_wxyz_to_matrix(quat_wxyz), out=out)


def euler_rate_matrix(euler: np.ndarray) -> np.ndarray:
    """``T(phi, theta)`` with ``Xi_dot = T @ omega_body``; ``(..., 3)`` rad -> ``(..., 3, 3)``."""
    e = np.asarray(euler, dtype=float)
    sr, cr = np.sin(e[..., 0]), np.cos(e[..., 0])
    cp, tp = np.cos(e[..., 1]), np.tan(e[..., 1])
    out = np.zeros((*e.shape[:-1], 3, 3))
    out[..., 0, 0] = 1.0
    out[..., 0, 1] = sr * tp
    out[..., 0, 2] = cr * tp
    out[..., 1, 1] = cr
    out[..., 1, 2] = -sr
    out[..., 2, 1] = sr / cp
    out[..., 2, 2] = cr / cp
    return out


def body_rates_to_euler_rates(
    euler: np.ndarray, body_rate: np.ndarray, out: np.ndarray | None = None
) -> np.ndarray:
    """``Xi_dot = T(phi, theta) @ omega_body``: ``(..., 3)`` angles and body rates (MuJoCo's
    free-joint ``qvel[3:6]``) -> ``(..., 3)`` Euler rates, rad/s."""
    e = np.asarray(euler, dtype=float)
    w = np.asarray(body_rate, dtype=float)
    rates = body_to_euler_rates(e[..., 0], e[..., 1], w[..., 0], w[..., 1], w[..., 2])
    if out is None:
        out = np.empty(np.broadcast_shapes(e.shape, w.shape))
    for k in range(3):
        out[..., k] = rates[k]
    return out
