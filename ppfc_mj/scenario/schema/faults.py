"""Schema of ``faults``: rotors that weaken or stick from a given time on.

Each entry names a drone, one of its rotors (0..3, the mixer's order) and a time; ``kind: weak``
(the default) scales what the rotor gives by ``thrust_factor``, ``kind: stuck`` holds the rotor's
command at ``value`` whatever the controller asks. The physics: :mod:`ppfc_mj.world.faults`.
Indices and times are checked against the run in :func:`ppfc_mj.runspec.build`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, ValidationInfo, field_validator

from ppfc_mj.scenario.schema.types import Float, Int, NonNegFloat, Strict

__all__ = ["FaultConfig", "FAULT_KINDS"]

FAULT_KINDS = ("weak", "stuck")


class FaultConfig(Strict):
    """One rotor fault (``faults[i]``)."""

    drone: Annotated[Int, Field(ge=0)]
    rotor: Annotated[Int, Field(ge=0)]
    time: NonNegFloat
    kind: Literal["weak", "stuck"] = "weak"
    thrust_factor: Annotated[Float, Field(ge=0, le=1)] | None = Field(
        default=None, validate_default=True
    )
    value: Float | None = Field(default=None, validate_default=True)

    @field_validator("thrust_factor")
    @classmethod
    def _factor(cls, factor: float | None, info: ValidationInfo) -> float | None:
        kind = info.data.get("kind")
        if kind == "weak" and factor is None:
            raise ValueError("a weak rotor needs its thrust_factor (0 = stopped .. 1 = intact)")
        if kind == "stuck" and factor is not None:
            raise ValueError("a stuck rotor has a value (N), not a thrust_factor")
        return factor

    @field_validator("value")
    @classmethod
    def _value(cls, value: float | None, info: ValidationInfo) -> float | None:
        kind = info.data.get("kind")
        if kind == "stuck" and value is None:
            raise ValueError("a stuck rotor needs the value (N) its command is stuck at")
        if kind == "weak" and value is not None:
            raise ValueError("only a stuck rotor has a value; a weak one has a thrust_factor")
        return value
