"""Schema of ``truth.wind``: mean wind, Dryden turbulence, 1-cosine gusts, airspeed drag.

The model: :mod:`ppfc_mj.world.effects.wind` and :mod:`ppfc_mj.world.dryden`; every key with
unit and default: ``docs/scenarios.md``.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, ValidationInfo, field_validator

from ppfc_mj.scenario.schema.types import Float, NonNegFloat, PosFloat, Strict, Vec3, per_axis

__all__ = ["WindConfig", "TurbulenceConfig", "GustConfig", "MAX_ALTITUDE_M"]

MAX_ALTITUDE_M = 304.8
"""1000 ft: the top of the low-altitude Dryden model (``ppfc_mj.world.dryden.H_MAX_FT``)."""


class TurbulenceConfig(Strict):
    """``truth.wind.turbulence``: Dryden, low-altitude form; ``intensity`` or ``sigma``."""

    intensity: Literal["light", "moderate", "severe"] | None = None
    sigma: Vec3 | None = Field(default=None, validate_default=True)
    altitude: Annotated[Float, Field(ge=0, le=MAX_ALTITUDE_M)] | None = None
    airspeed: PosFloat | None = None

    _axis = field_validator("sigma", mode="before")(per_axis)

    @field_validator("sigma")
    @classmethod
    def _one_of(cls, sigma: Vec3 | None, info: ValidationInfo) -> Vec3 | None:
        """Exactly one of ``intensity`` and ``sigma``; ``sigma`` >= 0."""
        intensity = info.data.get("intensity")
        if sigma is not None and intensity is not None:
            raise ValueError(
                f"give intensity ({intensity}) or sigma, not both: sigma sets the intensities "
                "that intensity would set"
            )
        if sigma is None and intensity is None and "intensity" in info.data:
            raise ValueError("give intensity (light, moderate, severe) or sigma [u, v, w] m/s")
        if sigma is not None and min(sigma) < 0:
            raise ValueError("every intensity must be >= 0")
        return sigma


class GustConfig(Strict):
    """One 1-cosine gust: peak ``amplitude`` (m/s, world) at ``time + duration / 2``."""

    time: NonNegFloat
    duration: PosFloat
    amplitude: Vec3

    _axis = field_validator("amplitude", mode="before")(per_axis)


class WindConfig(Strict):
    """``truth.wind``: the wind the drones fly in; its airspeed drag replaces ``linear_drag``."""

    mean: Vec3 = (0.0, 0.0, 0.0)
    turbulence: TurbulenceConfig | None = None
    gusts: tuple[GustConfig, ...] = ()
    linear_drag: NonNegFloat = 0.01
    quadratic_drag: NonNegFloat = 0.01

    _axis = field_validator("mean", mode="before")(per_axis)
