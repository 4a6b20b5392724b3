"""Drone states: the initial state of a scenario and the state the plant reads each step
(:meth:`Plant.read <ppfc_mj.world.plant.Plant.read>`; :func:`read_state`, its loop for the
compiled kernel)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ppfc_mj.errors import ScenarioError
from ppfc_mj.lawkit import compiled_part
from ppfc_mj.rotation import body_to_euler_rates, quat_to_rotation, rotation_to_euler

__all__ = ["InitialState", "DroneState", "read_state"]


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


@compiled_part
def read_state(qpos, qvel, pos, vel, quat, rot, euler, rate, body):
    """:meth:`Plant.read <ppfc_mj.world.plant.Plant.read>` for the kernel: :class:`DroneState`'s
    arrays (``position``, ``velocity``, ``quat_wxyz``, ``rotation``, ``euler``, ``euler_rate``,
    ``body_rate``, in that order) from the drones' free joints in ``qpos`` (7 per drone) and
    ``qvel`` (6 per drone)."""
    for i in range(pos.shape[0]):
        for c in range(3):
            pos[i, c], vel[i, c], body[i, c] = qpos[7 * i + c], qvel[6 * i + c], qvel[6 * i + 3 + c]
        for c in range(4):
            quat[i, c] = qpos[7 * i + 3 + c]
        r = rot[i]
        (r[0, 0], r[0, 1], r[0, 2], r[1, 0], r[1, 1], r[1, 2], r[2, 0], r[2, 1],
         r[2, 2]) = quat_to_rotation(quat[i, 0], quat[i, 1], quat[i, 2], quat[i, 3])  # fmt: skip
        euler[i, 0], euler[i, 1], euler[i, 2] = rotation_to_euler(
            r[0, 0], r[1, 0], r[2, 0], r[2, 1], r[2, 2]
        )
        rate[i, 0], rate[i, 1], rate[i, 2] = body_to_euler_rates(
            euler[i, 0], euler[i, 1], body[i, 0], body[i, 1], body[i, 2]
        )
