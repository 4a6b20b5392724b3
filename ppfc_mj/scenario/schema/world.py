"""Schema of the world: physics, platforms, truth effects and sensors."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator

from ppfc_mj.scenario.schema.types import (
    Float,
    NonNegFloat,
    PosFloat,
    Strict,
    Vec3,
    per_axis,
)
from ppfc_mj.scenario.schema.wind import WindConfig

__all__ = [
    "PhysicsConfig",
    "PlatformConfig",
    "PlatformOverride",
    "SinusoidConfig",
    "TruthConfig",
    "SensorConfig",
]


class PhysicsConfig(Strict):
    timestep: Annotated[Float, Field(gt=0, le=0.01)] = 0.001
    control_rate: PosFloat = 1000.0
    gravity: PosFloat = 9.8
    floor_collisions: bool = False
    rotor_route: Literal["actuators", "wrench"] = "actuators"


class PlatformConfig(Strict):
    mass: Float = 1.0
    inertia: Vec3 = (1.25, 1.25, 2.5)
    arm_length: Float = 0.1
    yaw_coefficient: Float = 0.01
    rotor_radius: Float = 0.025
    thrust_min: Float | None = None
    thrust_max: Float | None = None
    motor_time_constant: Float = 0.0

    _axis = field_validator("inertia", mode="before")(per_axis)


class PlatformOverride(Strict):
    mass: Float | None = None
    inertia: Vec3 | None = None
    arm_length: Float | None = None
    yaw_coefficient: Float | None = None
    rotor_radius: Float | None = None
    thrust_min: Float | None = None
    thrust_max: Float | None = None
    motor_time_constant: Float | None = None

    _axis = field_validator("inertia", mode="before")(per_axis)


class SinusoidConfig(Strict):
    amplitude: Vec3
    frequency: Vec3 = (1.0, 1.0, 1.0)
    phase: Vec3 = (0.0, 0.0, 0.0)

    _axis = field_validator("amplitude", "frequency", "phase", mode="before")(per_axis)


class TruthConfig(Strict):
    linear_drag: Float = 0.01
    angular_drag: Float = 0.012
    force: tuple[SinusoidConfig, ...] = (SinusoidConfig(amplitude=(0.1, 0.1, 0.1)),)
    torque: tuple[SinusoidConfig, ...] = (SinusoidConfig(amplitude=(0.1, 0.1, 0.1)),)
    wind: WindConfig | None = None


class SensorConfig(Strict):
    """``sensors``: the sensor model (``kind``, from ``ppfc_mj.world.sensors``) and its keys."""

    kind: Literal["gaussian"] = "gaussian"
    position_noise: NonNegFloat = 0.0
    velocity_noise: NonNegFloat = 0.0
    attitude_noise: NonNegFloat = 0.0
    rate_noise: NonNegFloat = 0.0
