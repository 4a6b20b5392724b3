"""A formation that turns with the path: the heading columns and the one slot law.

With ``reference.formation_heading: path`` the offsets ``h_i`` are given in the frame of the
leader's horizontal direction of travel (x forward, y left, z up) and turn with it::

    theta = atan2(v_y, v_x)                     (v the path's velocity)
    theta_dot = (v_x a_y - v_y a_x) / (v_x^2 + v_y^2)
    theta_ddot = (theta_dot(t + DELTA) - theta_dot(t - DELTA)) / (2 DELTA)

    x_id = X_Ld + R h_i
    v_id = V_Ld + theta_dot S R h_i
    a_id = A_Ld + (theta_ddot S + theta_dot^2 S^2) R h_i

with ``R = Rz(theta)`` and ``S = [[0, -1], [1, 0]]`` acting on x, y (``S^2 = -1``); z is not
turned. The reference table carries ``cos theta``, ``sin theta``, ``theta_dot`` and
``theta_ddot`` (:data:`ppfc_mj.reference.COLUMNS`); a fixed formation has ``(1, 0, 0, 0)``
there, and :func:`formation_slot` then gives ``X_Ld + h_i`` and the leader's velocity and
acceleration, to the bit. ``theta_ddot`` is a central difference (error ``DELTA^2`` times
theta's fourth derivative over 6), so any path kind works without a jerk.

Where the horizontal speed is below :data:`MIN_SPEED` the heading is undefined: those rows hold
the fixed heading ``(1, 0, 0, 0)``, and :func:`ppfc_mj.runspec.build` refuses
``formation_heading: path`` on a run whose reference is that slow at any physics step (a hover,
a waypoint path at rest).
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.lawkit import law

__all__ = ["MIN_SPEED", "DELTA", "HEADING", "heading_columns", "turned_offset",
           "formation_slot", "slots", "horizontal_speed"]  # fmt: skip

MIN_SPEED = 0.1
"""m/s: the horizontal speed below which the path has no heading."""
DELTA = 1e-4
"""s: half the step of the central difference giving ``theta_ddot``."""
HEADING = 12
"""The first heading column of a reference row: ``cos theta, sin theta, theta_dot, theta_ddot``."""


def horizontal_speed(velocity: np.ndarray) -> np.ndarray:
    """``|(v_x, v_y)|`` of velocities ``(T, 3)``, m/s."""
    return np.hypot(velocity[:, 0], velocity[:, 1])


def _rate(vel: np.ndarray, acc: np.ndarray) -> np.ndarray:
    """``theta_dot``, rad/s; the speed floored at :data:`MIN_SPEED` so that it stays finite."""
    s2 = np.maximum(vel[:, 0] ** 2 + vel[:, 1] ** 2, MIN_SPEED**2)
    return (vel[:, 0] * acc[:, 1] - vel[:, 1] * acc[:, 0]) / s2


def heading_columns(path, t: np.ndarray, vel: np.ndarray, acc: np.ndarray) -> np.ndarray:
    """``(T, 4)``: ``cos theta, sin theta, theta_dot, theta_ddot`` of ``path`` at the times ``t``
    (``vel``, ``acc``: the path's velocity and acceleration there); ``(1, 0, 0, 0)`` where the
    horizontal speed is below :data:`MIN_SPEED`."""
    speed = horizontal_speed(vel)
    moving = speed >= MIN_SPEED
    safe = np.where(moving, speed, 1.0)
    out = np.zeros((t.size, 4))
    out[:, 0] = np.where(moving, vel[:, 0] / safe, 1.0)
    out[:, 1] = np.where(moving, vel[:, 1] / safe, 0.0)
    _, v_hi, a_hi = path(t + DELTA)
    _, v_lo, a_lo = path(t - DELTA)
    out[:, 2] = np.where(moving, _rate(vel, acc), 0.0)
    out[:, 3] = np.where(moving, (_rate(v_hi, a_hi) - _rate(v_lo, a_lo)) / (2.0 * DELTA), 0.0)
    return out


@law
def turned_offset(hx, hy, c, s, rate, accel):
    """x and y of ``R h``, of its rate ``rate S R h`` and of its acceleration
    ``(accel S + rate^2 S^2) R h``, for ``R = [[c, -s], [s, c]]``: six values."""
    px, py = c * hx - s * hy, s * hx + c * hy
    w2 = rate * rate
    return px, py, -rate * py, rate * px, -accel * py - w2 * px, accel * px - w2 * py


@law
def formation_slot(ref, h):
    """The slot ``h`` (x, y, z; turned by the heading columns) of the reference row ``ref``:
    ``x_id``, ``v_id``, ``a_id``, nine values (x, y, z of each)."""
    px, py, vx, vy, ax, ay = turned_offset(
        h[..., 0], h[..., 1], ref[..., HEADING], ref[..., HEADING + 1], ref[..., HEADING + 2],
        ref[..., HEADING + 3],
    )  # fmt: skip
    return (
        ref[..., 0] + px, ref[..., 1] + py, ref[..., 2] + h[..., 2],
        ref[..., 3] + vx, ref[..., 4] + vy, ref[..., 5],
        ref[..., 6] + ax, ref[..., 7] + ay, ref[..., 8],
    )  # fmt: skip


def slots(
    ref: np.ndarray, offsets: np.ndarray, motion: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Desired positions, velocities and accelerations ``(n, 3)`` each of every drone for one
    reference row ``ref`` and the offsets ``(n, 3)`` (:func:`formation_slot` on arrays), plus
    ``motion`` ``(n, 9)`` where given (``formation_schedule``: the law
    :func:`ppfc_mj.reference.schedule.scheduled_slot`)."""
    values = np.broadcast_arrays(*formation_slot(ref, offsets))
    out = np.stack(values, axis=-1)
    if motion is not None:
        out = out + motion
    return out[:, 0:3], out[:, 3:6], out[:, 6:9]
