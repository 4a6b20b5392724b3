"""Schema of the ``communication`` block: the channel between the drones (delay, loss, rate).

With the block the formation is flown distributed (``controller.coupling: distributed``): each
drone forms its own formation error from the messages it holds of its neighbours
(:mod:`ppfc_mj.world.comm`). Cross-field checks (a delay that is a whole number of control
periods, a rate that divides the control rate) are made by :mod:`ppfc_mj.runspec`.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from ppfc_mj.scenario.schema.types import Float, NonNegFloat, PosFloat, Strict

__all__ = ["CommunicationConfig"]


class CommunicationConfig(Strict):
    """``communication``: what the drones' messages go through (``docs/scenarios.md``)."""

    delay: NonNegFloat = 0.0  # s, a whole number of control periods
    loss: Annotated[Float, Field(ge=0, lt=1)] = 0.0  # probability that one message is lost
    rate: PosFloat | None = None  # Hz of the neighbour messages; None: the control rate
