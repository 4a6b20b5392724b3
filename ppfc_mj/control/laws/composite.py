"""The composite disturbances the observers are meant to estimate, from the truth (for the log).

Each observer (:mod:`.observer`) models its channel as ``q_ddot = a_model + D``; ``D`` is the
*composite* disturbance: everything the controller's nominal model does not explain. These laws
compute it from the **true** state and the **true** wrench, with the controller's **nominal**
model (``controller_context`` mass and inertia, which ``controller.model`` may change) and its
model choice (``controller.attitude_model``). The plant logs it beside the injected part
(``d_true_*``) so that the recording and the metrics compare the estimate with what it estimates.

Position (world frame, m/s^2)::

    D_X  = a_true - (U1 R e3 / m_hat - g_hat e3)
    a_true = (R f_rotors + F_effects) / m - g e3        (Newton, the centre of mass)

Attitude (ZYX Euler-angle accelerations, rad/s^2)::

    D_Xi = Xi_ddot_true - a_model
    Xi_ddot_true = T (J^-1 (tau - omega x J omega) - W_dot Xi_dot),  tau = tau_rotors + tau_effects
    a_model = tau_rotors / I_hat + f2(Xi_dot, I_hat)                     (paper)
            = T (I_hat^-1 (tau_rotors - omega x I_hat omega) - W_dot Xi_dot)  (rigid_body)

``f_rotors``, ``tau_rotors`` (body frame, about the centre of mass) and ``U1`` (their thrust
along body z) are what the rotors really apply in the coming physics step; ``F_effects``,
``tau_effects`` the truth effects of that step. The network's output is *not* subtracted: it is
part of the controller, not of the plant, so the observer's own target is ``D - nn`` (the
observer's ``a_model`` holds ``nn``) and ``D_hat + nn`` is the controller's estimate of ``D``.
Contact forces are not in ``a_true``.
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.control.laws.attitude import gyroscopic, rigid_body_euler_accel
from ppfc_mj.control.laws.observer import thrust_accel, torque_accel
from ppfc_mj.lawkit import compiled_part, law, where
from ppfc_mj.rotation import rotate

__all__ = ["composite_position", "composite_attitude", "composite_rows", "composite_arrays"]


@law
def composite_position(rot, f0, f1, f2, e0, e1, e2, mass, gravity, mass_hat, lift):
    """``D_X`` (m/s^2, 3 components) of one drone: rotation ``rot[..., 3, 3]``, the rotors' body
    force ``(f0, f1, f2)`` (``U1 = f2``), the effects' world force ``(e0, e1, e2)``, true mass and
    gravity, the model's mass ``mass_hat`` and lift ``g_hat``."""
    r0, r1, r2 = rotate(rot, f0, f1, f2)
    return (
        (r0 + e0) / mass - thrust_accel(f2, rot[..., 0, 2], mass_hat, 0.0, 0.0),
        (r1 + e1) / mass - thrust_accel(f2, rot[..., 1, 2], mass_hat, 0.0, 0.0),
        ((r2 + e2) / mass - gravity) - thrust_accel(f2, rot[..., 2, 2], mass_hat, lift, 0.0),
    )


@law
def composite_attitude(t0, t1, t2, e0, e1, e2, phi, theta, d_phi, d_theta, d_psi, ix, iy, iz,
                       jx, jy, jz, rigid):  # fmt: skip
    """``D_Xi`` (rad/s^2, 3 components) of one drone: the rotors' body torque ``t``, the effects'
    body torque ``e``, the true Euler angles and rates, true inertias ``i``, nominal ``j``;
    ``rigid`` > 0.5: the ``rigid_body`` model, else the paper's."""
    a0, a1, a2 = rigid_body_euler_accel(t0 + e0, t1 + e1, t2 + e2, phi, theta, d_phi, d_theta,
                                        d_psi, ix, iy, iz)  # fmt: skip
    b0, b1, b2 = rigid_body_euler_accel(t0, t1, t2, phi, theta, d_phi, d_theta, d_psi, jx, jy, jz)
    g0, g1, g2 = gyroscopic(d_phi, d_theta, d_psi, jx, jy, jz)
    rb = rigid > 0.5
    return (
        a0 - where(rb, b0, torque_accel(t0, jx, g0, 0.0)),
        a1 - where(rb, b1, torque_accel(t1, jy, g1, 0.0)),
        a2 - where(rb, b2, torque_accel(t2, jz, g2, 0.0)),
    )


@compiled_part
def composite_rows(body, force_world, torque_body, rot, euler, euler_rate, mass, inertia,
                   nominal, gravity, lift, rigid, out_position, out_attitude):  # fmt: skip
    """The compiled step's loop over the drones: ``body`` ``(n, 6)`` the rotors' body wrench,
    ``nominal`` ``(n, 4)`` ``[m_hat, Ix_hat, Iy_hat, Iz_hat]``; ``D_X``, ``D_Xi`` into the
    ``(n, 3)`` outputs (:func:`composite_arrays` is its numpy twin)."""
    for i in range(body.shape[0]):
        b, fw, tb = body[i], force_world[i], torque_body[i]
        e, w, nm = euler[i], euler_rate[i], nominal[i]
        p = composite_position(rot[i], b[0], b[1], b[2], fw[0], fw[1], fw[2], mass[i], gravity,
                               nm[0], lift)  # fmt: skip
        a = composite_attitude(b[3], b[4], b[5], tb[0], tb[1], tb[2], e[0], e[1], w[0], w[1], w[2],
                               inertia[i, 0], inertia[i, 1], inertia[i, 2], nm[1], nm[2], nm[3],
                               rigid)  # fmt: skip
        for c in range(3):
            out_position[i, c], out_attitude[i, c] = p[c], a[c]


def composite_arrays(
    body: np.ndarray,
    force_world: np.ndarray,
    torque_body: np.ndarray,
    rot: np.ndarray,
    euler: np.ndarray,
    euler_rate: np.ndarray,
    mass: np.ndarray,
    inertia: np.ndarray,
    nominal: np.ndarray,
    gravity: float,
    lift: float,
    rigid: float,
) -> tuple[np.ndarray, np.ndarray]:
    """``(D_X, D_Xi)``, ``(n, 3)`` each, for all drones (arguments as :func:`composite_rows`)."""
    b, fw, tb, e, w = body, force_world, torque_body, euler, euler_rate
    p = composite_position(rot, b[:, 0], b[:, 1], b[:, 2], fw[:, 0], fw[:, 1], fw[:, 2], mass,
                           gravity, nominal[:, 0], lift)  # fmt: skip
    a = composite_attitude(b[:, 3], b[:, 4], b[:, 5], tb[:, 0], tb[:, 1], tb[:, 2], e[:, 0],
                           e[:, 1], w[:, 0], w[:, 1], w[:, 2], inertia[:, 0], inertia[:, 1],
                           inertia[:, 2], nominal[:, 1], nominal[:, 2], nominal[:, 3],
                           rigid)  # fmt: skip
    return np.stack(np.broadcast_arrays(*p), axis=1), np.stack(np.broadcast_arrays(*a), axis=1)
