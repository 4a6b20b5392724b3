"""Drag of the paper's plant: ``Delta_f1 = -c_f X_dot`` and ``Delta_f2 = -c_t Xi_dot``.

As wrenches: ``force = -m c_f X_dot`` (N, world frame) and ``torque = -I c_t Xi_dot`` (N m, body
frame, element-wise ``I``). Scenario keys ``truth.linear_drag`` (``c_f``, 1/s) and
``truth.angular_drag`` (``c_t``, 1/s); the paper's values are 0.01 and 0.012.

With ``truth.wind`` given, the force is the airspeed drag of :mod:`ppfc_mj.world.effects.wind`
instead: ``truth.linear_drag`` then applies no force (the angular drag stays).
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.world.effects.base import TruthEffect, truth_effect

__all__ = ["LinearDrag"]


@truth_effect("drag")
class LinearDrag(TruthEffect):
    def __init__(self, linear: float, angular: float, mass: np.ndarray, inertia: np.ndarray):
        mass = np.asarray(mass, dtype=float)
        self.force = np.repeat(-mass[:, None] * linear, 3, axis=1)  # (n, 3), N s/m
        self.torque = -np.asarray(inertia, dtype=float) * angular  # (n, 3), N m s

    @classmethod
    def from_truth(cls, truth: dict, mass: np.ndarray, inertia: np.ndarray) -> LinearDrag | None:
        linear, angular = truth.get("linear_drag", 0.0), truth.get("angular_drag", 0.0)
        if truth.get("wind") is not None:  # the wind's airspeed drag replaces the still-air one
            linear = 0.0
        if linear == 0.0 and angular == 0.0:
            return None
        return cls(linear, angular, mass, inertia)

    def damping(self) -> tuple[np.ndarray, np.ndarray]:
        return self.force, self.torque
