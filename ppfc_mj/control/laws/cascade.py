"""What the cascaded baselines (``pid``, ``smc``) add to the shared position laws.

The collective thrust turns the (flyable) thrust vector ``u`` into the one force the rotors
make along the measured body z axis ``R e3`` (``controller.thrust_mapping``,
:func:`cascade_thrust`):

* ``tilt_compensated`` (the default, the PPF law's own): ``U1 = u_z / (cos phi cos theta)``,
  i.e. ``u_z / (R e3)_z`` with the floor :data:`~ppfc_mj.control.laws.position.MIN_TILT_COS`:
  the vertical part of ``u`` is held whatever the tilt;
* ``projected``: ``U1 = u . R e3``, the part of ``u`` the rotors produce with the attitude the
  drone has now (gym-pybullet-drones' DSL PID, Lee et al.'s geometric controller); a drone far
  from its commanded attitude (a 30 degree start) loses lift until the attitude loop catches up;
* ``norm``: ``U1 = |u|`` (PX4's multicopter position controller: ``thrust_body[2] =
  -|thr_sp|``).

The three agree when the attitude is the commanded one.
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.control.laws.position import MIN_TILT_COS
from ppfc_mj.lawkit import law

__all__ = ["THRUST_MAPPINGS", "projected_thrust", "cascade_thrust"]

THRUST_MAPPINGS = ("projected", "tilt_compensated", "norm")
"""``controller.thrust_mapping`` values; the code a compiled step receives is the index."""


@law
def projected_thrust(ux, uy, uz, zx, zy, zz):
    """``U1 = u . R e3`` (N) with ``(zx, zy, zz)`` the measured body z axis, world frame."""
    return (ux * zx + uy * zy) + uz * zz


@law
def cascade_thrust(ux, uy, uz, zx, zy, zz, mode):
    """``U1`` (N) of the thrust vector ``u`` for the mapping ``mode`` (the index in
    :data:`THRUST_MAPPINGS`): ``u . R e3``, ``u_z / max((R e3)_z, MIN_TILT_COS)`` or ``|u|``."""
    if mode == 0:
        return projected_thrust(ux, uy, uz, zx, zy, zz)
    if mode == 1:
        return uz / np.maximum(zz, MIN_TILT_COS)
    return np.sqrt((ux * ux + uy * uy) + uz * uz)
