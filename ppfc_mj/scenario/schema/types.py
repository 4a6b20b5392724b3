"""The schema's building blocks: strict models and the number types every key uses."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

__all__ = ["Strict", "Float", "Int", "PosFloat", "NonNegFloat", "Vec3", "Seed", "per_axis"]


def _not_bool(value: Any) -> Any:
    """Reject ``true``/``false`` where a number is expected (pydantic would read 1 or 0)."""
    if isinstance(value, bool):
        raise ValueError("must be a number, not true/false")
    return value


Float = Annotated[float, BeforeValidator(_not_bool)]
Int = Annotated[int, BeforeValidator(_not_bool)]
PosFloat = Annotated[Float, Field(gt=0)]
NonNegFloat = Annotated[Float, Field(ge=0)]
Vec3 = tuple[Float, Float, Float]
Seed = Annotated[Int, Field(ge=0)]


def per_axis(value: Any) -> Any:
    """Accept a scalar for a per-axis quantity and repeat it on x, y, z."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return (value, value, value)
    if value is None or isinstance(value, (list, tuple)):
        return value
    raise ValueError("must be a number (the same on x, y, z) or a list [x, y, z]")


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)
