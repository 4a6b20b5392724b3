"""Schema of ``safety_filter`` (the collision-avoidance filter) and ``obstacles``.

The filter's barrier, its parameters and what it guarantees: ``docs/safety_filter.md``; its
implementation: :mod:`ppfc_mj.control.safety`. Obstacles: :mod:`ppfc_mj.world.obstacles`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, ValidationInfo, field_validator

from ppfc_mj.scenario.schema.types import Int, PosFloat, Strict, Vec3

__all__ = ["SafetyFilterConfig", "ObstacleConfig"]


class SafetyFilterConfig(Strict):
    """``safety_filter``: ``kind: none`` (the default) or ``cbf``."""

    kind: Literal["none", "cbf"] = "none"
    # None: from the rules of ppfc_mj.control.safety.rules (docs/safety_filter.md)
    distance: PosFloat | None = None  # D_s, m: the centre distance every pair keeps
    obstacle_distance: PosFloat | None = None  # m: a drone centre's distance to a surface
    brake: PosFloat | None = None  # alpha_i, m/s^2: each drone's braking acceleration
    gamma: PosFloat | None = None  # s/m^2: h_dot >= -gamma h^3
    range: PosFloat = 2.0  # m: pairs and obstacles nearer than this get a row
    max_neighbours: Annotated[Int, Field(ge=1, le=64)] = 8
    floor: PosFloat = 0.001  # m: floor of d - D_s in the barrier
    actuator_limits: bool = True  # the thrust-limit rows in the QP


class ObstacleConfig(Strict):
    """One entry of ``obstacles``: a sphere or a vertical cylinder (``height`` its full
    height; ``center`` the middle of its axis)."""

    kind: Literal["sphere", "cylinder"]
    center: Vec3
    radius: PosFloat
    height: PosFloat | None = Field(default=None, validate_default=True)

    @field_validator("height")
    @classmethod
    def _height(cls, height: float | None, info: ValidationInfo) -> float | None:
        kind = info.data.get("kind")
        if kind == "cylinder" and height is None:
            raise ValueError("a cylinder needs its height (m)")
        if kind == "sphere" and height is not None:
            raise ValueError("a sphere has no height (only a cylinder has one)")
        return height
