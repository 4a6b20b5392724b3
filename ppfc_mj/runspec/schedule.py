"""``formation_schedule`` -> the :class:`~ppfc_mj.reference.schedule.FormationSchedule` of a run,
checked against its drones and its reference."""

from __future__ import annotations

import numpy as np

from ppfc_mj.errors import ScenarioError
from ppfc_mj.reference.schedule import Departure, FormationSchedule, OffsetChange
from ppfc_mj.scenario import Scenario
from ppfc_mj.scenario.formations import offsets as layout_offsets

__all__ = ["schedule_of"]


def schedule_of(s: Scenario, offsets: np.ndarray) -> FormationSchedule | None:
    """The run's schedule (``None`` without one). Offset changes may not overlap in time; a
    drone leaves once; the formation heading must be fixed."""
    if not s.formation_schedule:
        return None

    def err(key: str, reason: str) -> ScenarioError:
        return ScenarioError(s.source_file, key, reason)

    if s.reference.formation_heading != "fixed":
        raise err("formation_schedule", "needs reference.formation_heading: fixed")
    n = len(offsets)
    changes, departures, busy_until, left = [], [], -np.inf, set()
    order = sorted(range(len(s.formation_schedule)), key=lambda k: s.formation_schedule[k].time)
    for k in order:
        e, key = s.formation_schedule[k], f"formation_schedule[{k}]"
        if e.leave is not None:
            for i in e.drones:
                if i >= n:
                    raise err(f"{key}.drones", f"drone {i} does not exist (drones are 0..{n - 1})")
                if i in left:
                    raise err(f"{key}.drones", f"drone {i} has already left")
                left.add(i)
                departures.append(Departure(e.time, e.duration, i, e.leave))
            continue
        if e.time < busy_until:
            raise err(f"{key}.time", f"{e.time:g} s: the previous change of the offsets lasts "
                      f"until {busy_until:g} s")  # fmt: skip
        busy_until = e.time + e.duration
        if e.offsets is not None:
            if len(e.offsets) != n:
                raise err(f"{key}.offsets", f"has {len(e.offsets)} offsets for {n} drones")
            new = np.array(e.offsets, dtype=float)
        else:
            f = e.formation
            try:
                new = layout_offsets(f.kind, n, f.spacing, f.v_angle_deg, centre=f.centre,
                                     sides=f.sides)  # fmt: skip
            except ValueError as exc:
                raise err(f"{key}.formation", str(exc)) from None
        changes.append(OffsetChange(e.time, e.duration, new))
    return FormationSchedule(np.array(offsets, dtype=float), tuple(changes), tuple(departures))
