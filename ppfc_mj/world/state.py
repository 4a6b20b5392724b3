"""Drone states: the initial state of a scenario and the state the plant reads each step."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ppfc_mj.errors import ScenarioError

__all__ = ["InitialState", "DroneState"]


def _vec3(name: str, value: Sequence[float]) -> tuple[float, float, float]:
    try:
        v = tuple(float(x) for x in value)
    except (TypeError, ValueError) as err:
        raise ScenarioError(None, name, f"needs 3 numbers, got {value!r}") from err
    if len(v) != 3:
        raise ScenarioError(None, name, f"needs 3 numbers, got {len(v)}")
    if not all(math.isfinite(x) for x in v):
        raise ScenarioError(None, name, f"must be finite, got {list(v)}")
    return v  # type: ignore[return-value]


@dataclass(frozen=True)
class InitialState:
    """One drone's state at ``t = 0``.

    Attributes:
        position: centre of mass in the world frame, m.
        velocity: linear velocity in the world frame, m/s.
        attitude: ZYX Euler angles (phi, theta, psi), rad.
        body_rates: angular velocity in the body frame (free-joint ``qvel[3:6]``), rad/s.
    """

    position: tuple[float, float, float]
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    attitude: tuple[float, float, float] = (0.0, 0.0, 0.0)
    body_rates: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("position", "velocity", "attitude", "body_rates"):
            object.__setattr__(self, name, _vec3(name, getattr(self, name)))


@dataclass
class DroneState:
    """True state of ``n`` drones; :meth:`~ppfc_mj.world.plant.Plant.read` overwrites it.

    Attributes:
        position: ``(n, 3)`` world frame, m.
        velocity: ``(n, 3)`` world frame, m/s.
        quat_wxyz: ``(n, 4)`` attitude quaternion, scalar first.
        rotation: ``(n, 3, 3)`` body -> world rotation matrices.
        euler: ``(n, 3)`` ZYX Euler angles (phi, theta, psi), rad.
        euler_rate: ``(n, 3)`` Euler rates ``T(phi, theta) @ body_rate``, rad/s.
        body_rate: ``(n, 3)`` angular velocity in the body frame, rad/s.
    """

    position: np.ndarray
    velocity: np.ndarray
    quat_wxyz: np.ndarray
    rotation: np.ndarray
    euler: np.ndarray
    euler_rate: np.ndarray
    body_rate: np.ndarray

    @classmethod
    def zeros(cls, n: int) -> DroneState:
        """Preallocated state for ``n`` drones (identity attitude)."""
        quat = np.zeros((n, 4))
        quat[:, 0] = 1.0
        return cls(
            position=np.zeros((n, 3)),
            velocity=np.zeros((n, 3)),
            quat_wxyz=quat,
            rotation=np.tile(np.eye(3), (n, 1, 1)),
            euler=np.zeros((n, 3)),
            euler_rate=np.zeros((n, 3)),
            body_rate=np.zeros((n, 3)),
        )
