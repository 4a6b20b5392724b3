"""Platform parameters of one quadrotor: the inputs of the MJCF template and the controller's model.

Pure data, no MuJoCo. The same template builds the paper's ideal drone (Table 1, ideal
bidirectional rotors) and a realistic one (small inertia, rotors within [0, F_max], motor lag).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ppfc_mj.errors import PlatformError

__all__ = [
    "Platform",
    "PAPER_PLATFORM",
    "REALISTIC_PLATFORM",
    "CRAZYFLIE2_PLATFORM",
    "PRESETS",
    "HULL_HALF_HEIGHT_M",
]

HULL_HALF_HEIGHT_M = 0.02
"""Half height of the collision hull (a flat cylinder), m: the scene writes it into every drone's
``hull`` geom (:mod:`ppfc_mj.world.scene`), whatever ``models/quadrotor.xml`` holds."""


@dataclass(frozen=True)
class Platform:
    """One quadrotor's physical parameters (SI units).

    Attributes:
        mass: total mass in kg (the only massive body; visual geoms add none).
        inertia: principal moments (Ixx, Iyy, Izz) about the centre of mass, kg m^2.
        arm_length: centre-to-rotor distance in m; rotors sit on an X at 45, 135, 225, 315 deg.
        yaw_coefficient: c_q, yaw reaction torque per newton of rotor thrust, m.
        thrust_min: lower rotor thrust limit in N, or None for an ideal bidirectional rotor.
        thrust_max: upper rotor thrust limit in N, or None for an ideal rotor.
        motor_time_constant: first-order motor lag in s (0 = instantaneous thrust).
        rotor_radius: radius of the rotor discs, m. The collision geom is a flat cylinder of
            radius ``arm_length + rotor_radius`` (0.125 m for the paper's drone, so two coplanar
            drones touch exactly at the paper's 0.25 m safety distance) and half height
            :data:`HULL_HALF_HEIGHT_M`.
    """

    mass: float = 1.0
    inertia: tuple[float, float, float] = (1.25, 1.25, 2.5)
    arm_length: float = 0.1
    yaw_coefficient: float = 0.01
    thrust_min: float | None = None
    thrust_max: float | None = None
    motor_time_constant: float = 0.0
    rotor_radius: float = 0.025

    def __post_init__(self) -> None:
        object.__setattr__(self, "inertia", tuple(float(v) for v in self.inertia))
        self.validate()

    def validate(self) -> None:
        """Raise :class:`PlatformError` naming the first meaningless parameter."""
        _finite_positive("mass", self.mass)
        if len(self.inertia) != 3:
            raise PlatformError("inertia", f"needs 3 principal moments, got {len(self.inertia)}")
        for k, v in zip("xyz", self.inertia, strict=True):
            _finite_positive(f"inertia.{k}", v)
        a, b, c = self.inertia
        if a + b < c or a + c < b or b + c < a:
            raise PlatformError(
                "inertia",
                f"moments {list(self.inertia)} violate the triangle inequality "
                "(no rigid body has them)",
            )
        _finite_positive("arm_length", self.arm_length)
        if not math.isfinite(self.yaw_coefficient) or self.yaw_coefficient <= 0:
            raise PlatformError(
                "yaw_coefficient", f"must be a finite value > 0, got {self.yaw_coefficient}"
            )
        for name in ("thrust_min", "thrust_max"):
            v = getattr(self, name)
            if v is not None and not math.isfinite(v):
                raise PlatformError(name, f"must be finite or null, got {v}")
        if (
            self.thrust_min is not None
            and self.thrust_max is not None
            and self.thrust_min >= self.thrust_max
        ):
            raise PlatformError(
                "thrust_min",
                f"thrust_min ({self.thrust_min} N) must be below thrust_max ({self.thrust_max} N)",
            )
        if self.thrust_max is not None and 4 * self.thrust_max <= self.mass * 9.81:
            raise PlatformError(
                "thrust_max",
                f"4 rotors at {self.thrust_max} N cannot lift {self.mass} kg",
            )
        if not math.isfinite(self.motor_time_constant) or self.motor_time_constant < 0:
            raise PlatformError(
                "motor_time_constant", f"must be >= 0 s, got {self.motor_time_constant}"
            )
        _finite_positive("rotor_radius", self.rotor_radius)
        if self.rotor_radius > self.arm_length * math.sqrt(2) / 2:
            raise PlatformError(
                "rotor_radius",
                f"rotor discs of {self.rotor_radius} m overlap on {self.arm_length} m arms",
            )

    @property
    def collision_radius(self) -> float:
        """Radius of the drone's collision cylinder, m."""
        return self.arm_length + self.rotor_radius

    @property
    def limited(self) -> bool:
        """True when either rotor thrust limit is set."""
        return self.thrust_min is not None or self.thrust_max is not None


def _finite_positive(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise PlatformError(name, f"must be a finite value > 0, got {value}")


PAPER_PLATFORM = Platform()
"""Table 1 of the paper: 1 kg, I = diag(1.25, 1.25, 2.5), 0.1 m arms, ideal rotors."""

REALISTIC_PLATFORM = Platform(
    inertia=(0.0075, 0.0075, 0.013),
    thrust_min=0.0,
    thrust_max=6.0,
    motor_time_constant=0.03,
)
"""A physical 1 kg quadrotor: small inertia, rotors within [0, 6] N, 30 ms motor lag."""

CRAZYFLIE2_PLATFORM = Platform(
    mass=0.027,
    inertia=(1.4e-5, 1.4e-5, 2.17e-5),
    arm_length=0.0397,
    yaw_coefficient=7.94e-12 / 3.16e-10,  # km / kf of cf2x.urdf: 0.0251 m
    rotor_radius=0.0231,
    thrust_min=0.0,
    thrust_max=2.25 * 0.027 * 9.81 / 4,  # thrust-to-weight 2.25: 0.149 N per rotor
    motor_time_constant=0.02,
)
"""Bitcraze's Crazyflie 2.x as gym-pybullet-drones' ``cf2x.urdf`` gives it (mass, inertia, arm,
propeller radius, ``kf``, ``km``, thrust-to-weight 2.25); the 20 ms motor lag is not in the
URDF (its rotors are instantaneous): an assumption of the order of brushed coreless motors.
Sources and a second identification (Foerster 2015): ``docs/platforms.md``."""

PRESETS: dict[str, Platform] = {
    "paper": PAPER_PLATFORM,
    "quad_1kg": REALISTIC_PLATFORM,
    "crazyflie2": CRAZYFLIE2_PLATFORM,
}
"""The named airframes of ``platform.preset`` (``docs/platforms.md``)."""
