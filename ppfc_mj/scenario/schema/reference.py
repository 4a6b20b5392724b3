"""Schema of the reference: the leader's path and yaw (unions discriminated by ``kind``)."""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field

from ppfc_mj.scenario.schema.types import (
    Float,
    PosFloat,
    Strict,
    Vec3,
)

__all__ = ["PATH_CONFIGS", "YAW_CONFIGS", "ReferenceConfig"]


class HelixConfig(Strict):
    kind: Literal["helix"]
    radius: PosFloat = 2.0
    angular_rate: Float = 1.0
    climb_rate: Float = 1.0
    phase: Float = 0.0
    center: Vec3 = (0.0, 0.0, 0.0)


class HoverConfig(Strict):
    kind: Literal["hover"]
    position: Vec3 = (0.0, 0.0, 1.0)


class LineConfig(Strict):
    kind: Literal["line"]
    start: Vec3 = (0.0, 0.0, 1.0)
    velocity: Vec3 = (0.5, 0.0, 0.0)


class WaypointsConfig(Strict):
    kind: Literal["waypoints"]
    points: tuple[Vec3, ...] = Field(min_length=2)
    times: tuple[Float, ...]


class SineYawConfig(Strict):
    kind: Literal["sine"]
    amplitude: Float = 1.0
    frequency: Float = 1.0
    phase: Float = 0.0
    offset: Float = 0.0


class ConstantYawConfig(Strict):
    kind: Literal["constant"]
    value: Float = 0.0


PATH_CONFIGS = (HelixConfig, HoverConfig, LineConfig, WaypointsConfig)
"""One config class per path kind of :mod:`ppfc_mj.reference` (same ``kind`` names)."""
YAW_CONFIGS = (SineYawConfig, ConstantYawConfig)

PathConfig = Annotated[Union[PATH_CONFIGS], Field(discriminator="kind")]  # noqa: UP007
YawConfig = Annotated[Union[YAW_CONFIGS], Field(discriminator="kind")]  # noqa: UP007


class ReferenceConfig(Strict):
    path: PathConfig = HelixConfig(kind="helix")
    yaw: YawConfig = SineYawConfig(kind="sine")
    # fixed: offsets h_i in the world frame; path: in the frame of the path's direction of travel
    formation_heading: Literal["fixed", "path"] = "fixed"
