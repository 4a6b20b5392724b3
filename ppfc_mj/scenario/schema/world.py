"""Schema of the world: physics, platforms, truth effects and sensors."""

from __future__ import annotations

import dataclasses
from typing import Annotated, Any, Literal

from pydantic import Field, field_validator, model_validator

from ppfc_mj.scenario.schema.downwash import Downwash
from ppfc_mj.scenario.schema.types import (
    Float,
    NonNegFloat,
    PosFloat,
    Strict,
    Vec3,
    per_axis,
)
from ppfc_mj.scenario.schema.wind import WindConfig
from ppfc_mj.world.platform import PRESETS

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


PresetName = Literal["paper", "quad_1kg", "crazyflie2"]
assert set(PresetName.__args__) == set(PRESETS), "platform.preset names the PRESETS"


class PlatformConfig(Strict):
    """``platform``: a named airframe (``preset``, ``docs/platforms.md``) and the keys that
    override it; every key a file leaves out comes from the preset (the paper's by default)."""

    preset: PresetName = "paper"
    mass: Float = 1.0
    inertia: Vec3 = (1.25, 1.25, 2.5)
    arm_length: Float = 0.1
    yaw_coefficient: Float = 0.01
    rotor_radius: Float = 0.025
    thrust_min: Float | None = None
    thrust_max: Float | None = None
    motor_time_constant: Float = 0.0

    _axis = field_validator("inertia", mode="before")(per_axis)

    @model_validator(mode="before")
    @classmethod
    def _from_preset(cls, data: Any) -> Any:
        """Fill the keys the file does not give from the preset."""
        if not isinstance(data, dict):
            return data
        name = data.get("preset", "paper")
        preset = PRESETS.get(name) if isinstance(name, str) else None
        if preset is None:  # the Literal reports it, with the valid names
            return data
        return {**dataclasses.asdict(preset), **data}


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
    downwash: Downwash = None  # off (false); true or a mapping: schema.downwash
    wind: WindConfig | None = None


class SensorConfig(Strict):
    """``sensors``: the sensor model (``kind``, from ``ppfc_mj.world.sensors``) and its keys."""

    kind: Literal["gaussian"] = "gaussian"
    position_noise: NonNegFloat = 0.0
    velocity_noise: NonNegFloat = 0.0
    attitude_noise: NonNegFloat = 0.0
    rate_noise: NonNegFloat = 0.0
