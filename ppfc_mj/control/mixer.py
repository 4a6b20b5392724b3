"""Rotor allocation: body wrench ``[U1, tau_x, tau_y, tau_z]`` <-> four rotor thrusts (pure numpy).

Rotor ``k`` sits at body position ``(x_k, y_k, 0)`` and pushes ``F_k`` (N) along body +z; its
drag torque is ``s_k c_q F_k`` about body z (spin sign ``s_k``, ``c_q`` in m). Then

    [U1, tau_x, tau_y, tau_z]^T = M F,   M = [[1, 1, 1, 1], [y_k], [-x_k], [s_k c_q]],

with ``U1`` in N and torques in N m (control-law note, "Mixer"). ``M`` must have rank 4; equal
spin signs on neighbouring (or all) rotors make the yaw row a multiple of another row and are
rejected. The mixer is built from the compiled MuJoCo model's site positions and gears
(``Scene.mixer()``), never from a typed-in table.

Saturation policy, for drones with finite thrust limits only (ideal rotors get ``F = M^-1 w``):

1. Roll/pitch first. ``F_rp = M^-1 [0, tau_x, tau_y, 0]``. If its spread ``max - min`` exceeds
   ``thrust_max - thrust_min``, ``tau_x`` and ``tau_y`` are scaled down together (direction kept)
   until it fits.
2. Collective thrust next. The per-rotor collective ``c = U1 / 4`` is clipped to
   ``[thrust_min - min(F_rp), thrust_max - max(F_rp)]`` (non-empty after step 1).
3. Yaw last, with whatever headroom remains: ``F_yaw = M^-1 [0, 0, 0, tau_z]`` scaled by the
   largest ``s`` in [0, 1] that keeps every rotor within its limits.
4. A final clip to the limits removes rounding.

Rationale: an independent 6-DOF check of this testbed found that keeping collective thrust before
roll/pitch breaches the prescribed-performance funnel on a realistic platform (a drone starting
30 degrees tilted cannot turn in time); roll/pitch first held. Step 2 assumes a balanced rotor
layout (``M^-1 [1, 0, 0, 0] = 1/4`` on every rotor, true for any symmetric X); limited drones
with another layout are rejected.
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.errors import PlatformError
from ppfc_mj.lawkit import law, where

__all__ = ["Mixer", "ideal_thrusts", "saturated_thrusts", "yaw_room", "body_wrench"]


@law
def ideal_thrusts(w0, w1, w2, w3, inv):
    """``F = M^-1 w`` for the wrench ``(U1, tau_x, tau_y, tau_z)`` and ``inv[..., 4, 4] = M^-1``."""
    return (
        inv[..., 0, 0] * w0 + inv[..., 0, 1] * w1 + inv[..., 0, 2] * w2 + inv[..., 0, 3] * w3,
        inv[..., 1, 0] * w0 + inv[..., 1, 1] * w1 + inv[..., 1, 2] * w2 + inv[..., 1, 3] * w3,
        inv[..., 2, 0] * w0 + inv[..., 2, 1] * w1 + inv[..., 2, 2] * w2 + inv[..., 2, 3] * w3,
        inv[..., 3, 0] * w0 + inv[..., 3, 1] * w1 + inv[..., 3, 2] * w2 + inv[..., 3, 3] * w3,
    )


@law
def body_wrench(f0, f1, f2, f3, alloc):
    """``[U1, tau_x, tau_y, tau_z] = M F`` for rotor thrusts ``F`` and ``alloc[..., 4, 4] = M``."""
    return ideal_thrusts(f0, f1, f2, f3, alloc)


@law
def yaw_room(f_yaw, base, lo, hi):
    """Largest ``s`` with ``lo <= base + s f_yaw <= hi`` for one rotor (``inf`` without yaw)."""
    head = where(f_yaw < 0.0, lo - base, hi - base)
    moves = f_yaw != 0.0
    return where(moves, head / where(moves, f_yaw, 1.0), np.inf)


@law
def saturated_thrusts(w0, w1, w2, w3, inv, lo, hi):
    """Rotor thrusts for a wrench under ``lo <= F <= hi``: roll/pitch, then collective thrust,
    then yaw (steps 1-4 of the module docstring)."""
    rp0 = inv[..., 0, 1] * w1 + inv[..., 0, 2] * w2
    rp1 = inv[..., 1, 1] * w1 + inv[..., 1, 2] * w2
    rp2 = inv[..., 2, 1] * w1 + inv[..., 2, 2] * w2
    rp3 = inv[..., 3, 1] * w1 + inv[..., 3, 2] * w2
    f_max = np.maximum(np.maximum(rp0, rp1), np.maximum(rp2, rp3))
    f_min = np.minimum(np.minimum(rp0, rp1), np.minimum(rp2, rp3))
    spread, span = f_max - f_min, hi - lo
    over = spread > span
    s = where(over, span / where(over, spread, 1.0), 1.0)
    c = np.minimum(np.maximum(w0 * 0.25, lo - f_min * s), hi - f_max * s)
    b0, b1, b2, b3 = rp0 * s + c, rp1 * s + c, rp2 * s + c, rp3 * s + c
    y0, y1, y2, y3 = (
        inv[..., 0, 3] * w3,
        inv[..., 1, 3] * w3,
        inv[..., 2, 3] * w3,
        inv[..., 3, 3] * w3,
    )
    room = np.minimum(
        np.minimum(yaw_room(y0, b0, lo, hi), yaw_room(y1, b1, lo, hi)),
        np.minimum(yaw_room(y2, b2, lo, hi), yaw_room(y3, b3, lo, hi)),
    )
    s_yaw = np.minimum(np.maximum(room, 0.0), 1.0)
    return (
        np.minimum(np.maximum(y0 * s_yaw + b0, lo), hi),
        np.minimum(np.maximum(y1 * s_yaw + b1, lo), hi),
        np.minimum(np.maximum(y2 * s_yaw + b2, lo), hi),
        np.minimum(np.maximum(y3 * s_yaw + b3, lo), hi),
    )


class Mixer:
    """Vectorized allocation for ``n`` quadrotors.

    Attributes:
        allocation: ``(n, 4, 4)`` matrices ``M`` with ``wrench = M @ F``.
        inverse: ``(n, 4, 4)`` matrices ``M^-1``.
        thrust_min: ``(n,)`` lower rotor limits, N (``-inf`` where unlimited).
        thrust_max: ``(n,)`` upper rotor limits, N (``+inf`` where unlimited).
        limited: ``(n,)`` bool, True where either limit is finite (the saturation policy applies).
    """

    def __init__(
        self,
        rotor_xy: np.ndarray,
        yaw_coeff: np.ndarray,
        thrust_min: np.ndarray,
        thrust_max: np.ndarray,
    ) -> None:
        """Build the allocation from rotor geometry and limits.

        Args:
            rotor_xy: ``(n, 4, 2)`` rotor positions ``(x_k, y_k)`` in the body frame, m.
            yaw_coeff: ``(n, 4)`` signed yaw torque per newton of thrust, ``s_k c_q``, m.
            thrust_min: ``(n,)`` lower rotor thrust limit, N; ``-inf`` where unlimited.
            thrust_max: ``(n,)`` upper rotor thrust limit, N; ``+inf`` where unlimited.

        Raises:
            ValueError: bad shapes or limits. :class:`~ppfc_mj.errors.PlatformError` (a
                ``ValueError``) naming the drones whose allocation matrix is singular, or whose
                limited rotors are not laid out symmetrically.
        """
        xy = np.asarray(rotor_xy, dtype=float)
        yc = np.asarray(yaw_coeff, dtype=float)
        if xy.ndim != 3 or xy.shape[1:] != (4, 2):
            raise ValueError(f"rotor_xy must have shape (n, 4, 2), got {xy.shape}")
        n = xy.shape[0]
        if n < 1:
            raise ValueError("the mixer needs at least one drone")
        if yc.shape != (n, 4):
            raise ValueError(f"yaw_coeff must have shape ({n}, 4), got {yc.shape}")
        lo = np.array(thrust_min, dtype=float).reshape(-1)
        hi = np.array(thrust_max, dtype=float).reshape(-1)
        if lo.shape != (n,) or hi.shape != (n,):
            raise ValueError(f"thrust limits must have shape ({n},), got {lo.shape}, {hi.shape}")
        if np.isnan(lo).any() or np.isnan(hi).any() or not np.all(lo < hi):
            raise ValueError(f"need thrust_min < thrust_max per drone, got {lo} and {hi}")
        if not (np.isfinite(xy).all() and np.isfinite(yc).all()):
            raise ValueError("rotor positions and yaw coefficients must be finite")

        self.n = n
        self.allocation = np.empty((n, 4, 4))
        self.allocation[:, 0, :] = 1.0
        self.allocation[:, 1, :] = xy[:, :, 1]
        self.allocation[:, 2, :] = -xy[:, :, 0]
        self.allocation[:, 3, :] = yc
        rank = np.linalg.matrix_rank(self.allocation)
        singular = np.flatnonzero(rank < 4)
        if singular.size:
            names = ", ".join(f"drone {i} (rank {rank[i]})" for i in singular)
            raise PlatformError(
                "allocation",
                f"singular rotor allocation matrix for {names}: yaw or a torque axis cannot be "
                "commanded; diagonally opposite rotors must spin the same way, neighbours "
                "opposite",
            )
        self.inverse = np.linalg.inv(self.allocation)
        self.thrust_min = lo
        self.thrust_max = hi
        self.limited = np.isfinite(lo) | np.isfinite(hi)
        unbalanced = np.flatnonzero(
            self.limited & ~np.all(np.abs(self.inverse[:, :, 0] - 0.25) < 1e-9, axis=1)
        )
        if unbalanced.size:
            raise PlatformError(
                "allocation",
                f"drones {unbalanced.tolist()} have rotor limits but an unbalanced rotor layout; "
                "the saturation policy needs collective thrust shared equally by the 4 rotors",
            )

    def thrusts_to_wrench(self, thrusts: np.ndarray) -> np.ndarray:
        """``[U1, tau_x, tau_y, tau_z] = M F``: ``(n, 4)`` thrusts in N -> ``(n, 4)`` N, N m."""
        f = np.asarray(thrusts, dtype=float)
        return np.stack(body_wrench(f[:, 0], f[:, 1], f[:, 2], f[:, 3], self.allocation), axis=1)

    def wrench_to_thrusts(self, wrench: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Rotor thrusts ``F`` (N) for ``(n, 4)`` wrenches ``[U1 (N), tau_x, tau_y, tau_z (N m)]``.

        Ideal drones get ``F = M^-1 w`` exactly; drones with limits follow the saturation
        policy of the module docstring (roll/pitch, then collective thrust, then yaw).

        Returns:
            ``(n, 4)`` rotor thrusts, within ``[thrust_min, thrust_max]`` per drone.
        """
        w = np.asarray(wrench, dtype=float)
        if w.shape != (self.n, 4):
            raise ValueError(f"wrench must have shape ({self.n}, 4), got {w.shape}")
        parts = w[:, 0], w[:, 1], w[:, 2], w[:, 3]
        thrusts = np.stack(ideal_thrusts(*parts, self.inverse), axis=1)
        if self.limited.any():
            with np.errstate(invalid="ignore"):  # open limits: inf - inf in unused branches
                sat = saturated_thrusts(*parts, self.inverse, self.thrust_min, self.thrust_max)
            thrusts = np.where(self.limited[:, None], np.stack(sat, axis=1), thrusts)
        if out is None:
            return thrusts
        out[...] = thrusts
        return out
