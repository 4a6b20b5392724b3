"""Downwash (``truth.downwash``): the wake of the drones above pushes a drone down.

Momentum theory (Leishman, Principles of Helicopter Aerodynamics, 2nd ed. 2006, ch. 2): a rotor
of thrust ``T`` drives a wake that carries a downward momentum flux ``T``. Below drone ``j`` the
wake is taken as a round turbulent jet along the world's ``-z`` (the drone's tilt is ignored)
whose velocity profile is Gaussian, ``u(r) = U exp(-r^2 / b^2)``, of 1/e width::

    b(dz) = R_j + spread * dz,      R_j = arm_length_j + rotor_radius_j

at the depth ``dz = z_j - z_i > 0`` below it. ``spread`` = 0.113 is the round jet's growth rate:
the velocity half-width grows by 0.094 per unit distance (Pope, Turbulent Flows, 2000, ch. 5,
Table 5.1), and the 1/e width is the half-width over ``sqrt(ln 2)``. The momentum flux density
``rho u^2`` is then ``T (2 / (pi b^2)) exp(-2 r^2 / b^2)`` (its integral over the plane is
``T``). Drone ``i`` intercepts it with its rotor discs, ``A_i = 4 pi r_i^2``, and feels it as a
downward world-frame force (its share capped at the whole wake)::

    F_i = - sum_{j: z_j > z_i} T_j min(1, 2 A_i / (pi b^2)) exp(-2 d_ij^2 / b^2)

with ``d_ij`` the horizontal distance and ``T_j`` the total rotor force drone ``j`` applied in
the last physics step (``Scene.rotor_force``, the same array on both backends; a negative total
of ideal bidirectional rotors drives no downward wake and counts as 0). The pair term is the law
:func:`downwash_force`; the numpy plant evaluates it on ``(n, n)`` arrays (:meth:`Downwash.force`),
the kernel in a double loop over the pairs with the upper drone above (:func:`add_downwash`):
O(n^2) per physics step. Measured on the compiled
backend (``benchmarks/bench_rotor_effects.py``, 2-core machine): under 1 us a step at 4 drones
(of 11-13 us: within the noise), 30 us at 64 level drones (``grid_64``, of 140 us), 280 us at
256 (of 730 us): fine for the formations stacked in height that need it, a cost in large flat
ones.

Not modelled: the wake's swirl and its deflection by wind or by the drone's own motion, ground
effect, a drone's influence on the drone above, and the torque of an off-centre wake.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ppfc_mj.lawkit import compiled_part, law, where
from ppfc_mj.world.platform import Platform

__all__ = ["Downwash", "downwash_force", "wake_thrust", "add_downwash"]


@law
def wake_thrust(f0, f1, f2, f3):
    """The momentum flux of a drone's wake, N: its four rotor forces summed in rotor order, 0
    where they sum to less (no downward wake)."""
    return np.maximum(((f0 + f1) + f2) + f3, 0.0)


@law
def downwash_force(thrust, dz, d2, reach, area, spread):
    """Downward force, N, on a drone with rotor area ``area`` (m^2) at depth ``dz`` (m) below a
    drone whose wake carries ``thrust`` (N) and starts ``reach`` (m) wide, ``d2`` (m^2) the
    squared horizontal distance between them; 0 unless ``dz > 0``."""
    b = reach + spread * np.maximum(dz, 0.0)
    b2 = b * b
    share = np.minimum(1.0, 2.0 * area / (np.pi * b2)) * np.exp(-2.0 * d2 / b2)
    return where(dz > 0.0, thrust * share, 0.0)


@compiled_part
def add_downwash(pos, rotor_force, par, push, force_world):
    """:meth:`Downwash.force` and its use in ``Plant.apply_truth`` for the kernel: ``push``
    ``(n, 1)`` the downward force on each drone, N, taken off ``force_world[:, 2]``. Every pair
    (O(n^2)) with the upper drone above; ``pos`` ``(n, 3)``, ``rotor_force`` ``(4 n,)`` the rotor
    forces of the last step (drone-major), ``par`` ``(n, 3)`` each drone's ``[reach, area,
    spread]`` (no rows: no downwash)."""
    for i in range(par.shape[0]):
        total = 0.0
        for j in range(par.shape[0]):
            if pos[j, 2] <= pos[i, 2]:  # not above: the law's 0, without its work
                continue
            q = 4 * j
            thrust = wake_thrust(rotor_force[q], rotor_force[q + 1], rotor_force[q + 2],
                                 rotor_force[q + 3])  # fmt: skip
            dx, dy = pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1]
            total += downwash_force(thrust, pos[j, 2] - pos[i, 2], dx * dx + dy * dy, par[j, 0],
                                    par[i, 1], par[i, 2])  # fmt: skip
        push[i, 0] = total
        force_world[i, 2] -= total


@dataclass(frozen=True)
class Downwash:
    """The downwash model of a run (see the module docstring).

    Attributes:
        spread: ``db/dz`` of the wake's 1/e width (dimensionless).
        reach: ``(n,)`` each drone's wake width at its rotors, ``arm_length + rotor_radius``, m.
        area: ``(n,)`` each drone's rotor disc area, ``4 pi rotor_radius^2``, m^2.
    """

    spread: float
    reach: np.ndarray
    area: np.ndarray

    @classmethod
    def of(cls, spread: float, platforms: Sequence[Platform]) -> Downwash:
        """The model for these drones."""
        reach = np.array([p.arm_length + p.rotor_radius for p in platforms], dtype=float)
        area = np.array([4.0 * np.pi * p.rotor_radius**2 for p in platforms], dtype=float)
        return cls(float(spread), reach, area)

    def force(self, position: np.ndarray, rotor_force: np.ndarray) -> np.ndarray:
        """``(n,)`` downward force on each drone, N (positive down).

        Args:
            position: ``(n, 3)`` drone positions, m.
            rotor_force: ``(n, 4)`` rotor forces of the last step, N.
        """
        f = rotor_force
        thrust = wake_thrust(f[:, 0], f[:, 1], f[:, 2], f[:, 3])
        dx = position[None, :, 0] - position[:, None, 0]  # [i, j]: drone j relative to drone i
        dy = position[None, :, 1] - position[:, None, 1]
        dz = position[None, :, 2] - position[:, None, 2]
        terms = downwash_force(thrust[None, :], dz, dx * dx + dy * dy, self.reach[None, :],
                               self.area[:, None], self.spread)  # fmt: skip
        return terms.sum(axis=1)
