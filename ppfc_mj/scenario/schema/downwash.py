"""Schema of ``truth.downwash``: the wake of the drones above (the model:
:mod:`ppfc_mj.world.effects.downwash`).

``false`` (the default) is off, ``true`` the default model, a mapping the model with its
parameters. Any of them is read as a :class:`DownwashConfig` or ``None`` (off), so a scenario
written back (``effective_yaml``) spells the parameters out.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BeforeValidator, Field

from ppfc_mj.scenario.schema.types import Float, Strict

__all__ = ["DownwashConfig", "Downwash", "DEFAULT_SPREAD"]

DEFAULT_SPREAD = 0.113
"""Growth rate ``db/dz`` of the wake's 1/e width: a round turbulent jet's velocity half-width
grows by 0.094 per unit distance (Pope, Turbulent Flows, 2000, ch. 5), the 1/e width of
``exp(-r^2 / b^2)`` is the half-width over ``sqrt(ln 2)``: ``0.094 / 0.8326 = 0.113``."""


class DownwashConfig(Strict):
    """``truth.downwash`` as a mapping: the model's parameters."""

    spread: Annotated[Float, Field(gt=0, le=1)] = DEFAULT_SPREAD


def _switch(value: Any) -> Any:
    """``true`` -> the default model, ``false`` / ``null`` -> off, a mapping as it is."""
    if value is True:
        return {}
    if value is False or value is None:
        return None
    if isinstance(value, (dict, DownwashConfig)):
        return value
    raise ValueError("must be true, false or a mapping of the model's keys (spread)")


Downwash = Annotated[DownwashConfig | None, BeforeValidator(_switch)]
"""The type of ``truth.downwash``."""
