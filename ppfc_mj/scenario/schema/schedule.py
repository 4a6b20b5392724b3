"""Schema of ``formation_schedule``: offset changes and drones that leave, each at a time.

The motion each entry gives the desired states: :mod:`ppfc_mj.reference.schedule`; indices,
counts and overlaps are checked against the run in :func:`ppfc_mj.runspec.build`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from ppfc_mj.scenario.schema.types import Float, Int, NonNegFloat, PosFloat, Strict, Vec3

__all__ = ["ScheduleEntry", "ScheduleFormation"]


class ScheduleFormation(Strict):
    """Offsets of a generated layout (:func:`ppfc_mj.scenario.formations.offsets`) for every
    drone of the run."""

    kind: Literal["grid", "v", "ring", "polygon"]
    spacing: PosFloat = 1.0
    v_angle_deg: Annotated[Float, Field(gt=0, lt=90)] = 45.0
    centre: bool = False
    sides: Int | None = None


class ScheduleEntry(Strict):
    """One entry of ``formation_schedule``: at ``time`` (s), over ``duration`` (s), the offsets
    go to ``offsets`` (one per drone) or to those of ``formation``; or the ``drones`` listed
    ``leave`` the formation (``hold`` or ``land``)."""

    time: NonNegFloat
    duration: PosFloat = 2.0
    offsets: tuple[Vec3, ...] | None = None
    formation: ScheduleFormation | None = None
    leave: Literal["hold", "land"] | None = None
    drones: tuple[Annotated[Int, Field(ge=0)], ...] | None = None

    @model_validator(mode="after")
    def _one_change(self) -> ScheduleEntry:
        given = [k for k in ("offsets", "formation", "leave") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(
                "give exactly one of offsets, formation or leave (got "
                f"{', '.join(given) if given else 'none'})"
            )
        if (self.leave is None) != (self.drones is None):
            raise ValueError("leave needs the drones that leave, and drones only go with leave")
        return self
