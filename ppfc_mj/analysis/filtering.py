"""Summary keys of the safety filter and of the obstacles, from a run's logged series.

* ``filter_acted_fraction``: of the logged control steps and drones, the fraction where the
  filter changed the command (``filter_correction > 0``); ``filter_correction_max_ms2`` and
  ``filter_correction_mean_ms2`` the largest and the mean ``|a - a_nom|`` (m/s^2, the mean over
  every logged drone and step); ``barrier_min`` the smallest barrier value ``h`` (m/s);
  ``filter_fallbacks`` the logged drone steps where the QP with the thrust limits had no
  solution (``filter_status > 0``). ``None`` for a run without the filter.
  ``filter_parameters``: the parameters the filter flew with (its rules' values where the file
  set none): ``distance_m``, ``obstacle_distance_m``, ``brake_ms2`` (per drone), ``gamma``.
* ``obstacle_clearance_m``: per obstacle, the smallest distance of any drone's centre to its
  surface over the logged samples (m), with ``obstacle_clearance_drone`` who and
  ``obstacle_clearance_time_s`` when; ``obstacle_clearance_min_m`` the smallest of them;
  ``obstacle_contacts`` the contacts of drones with obstacles (MuJoCo's, every physics step).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ppfc_mj.sim.result import RunResult
from ppfc_mj.world.obstacles import clearance

__all__ = ["filter_summary", "obstacle_summary"]


def _f(x: Any) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


def filter_summary(result: RunResult) -> dict[str, Any]:
    """The filter's keys (see the module docstring)."""
    keys = ("filter_acted_fraction", "filter_correction_max_ms2", "filter_correction_mean_ms2",
            "barrier_min", "filter_fallbacks")  # fmt: skip
    series, p = result.series, result.spec.controller_context.safety
    used = None if p is None else {
        "distance_m": p.distance, "obstacle_distance_m": p.obstacle_distance,
        "brake_ms2": [float(b) for b in p.brake], "gamma": p.gamma,
    }  # fmt: skip
    if "filter_correction" not in series or series["filter_correction"].size == 0:
        return {"safety_filter": "cbf" if result.spec.filtered else "none",
                **dict.fromkeys(keys), "filter_parameters": used}  # fmt: skip
    c = series["filter_correction"][..., 0]
    h = series["barrier_min"][..., 0]
    return {
        "safety_filter": "cbf",
        "filter_acted_fraction": _f(np.mean(c > 0.0)),
        "filter_correction_max_ms2": _f(np.nanmax(c)),
        "filter_correction_mean_ms2": _f(np.nanmean(c)),
        "barrier_min": _f(np.nanmin(h)) if np.isfinite(h).any() else None,
        "filter_fallbacks": int(np.sum(series["filter_status"][..., 0] > 0)),
        "filter_parameters": used,
    }


def obstacle_summary(result: RunResult) -> dict[str, Any]:
    """The obstacles' keys (see the module docstring)."""
    obstacles = result.spec.obstacles
    contacts = sum(e.kind == "obstacle_contact" for e in result.events)
    out: dict[str, Any] = {
        "obstacle_clearance_m": [], "obstacle_clearance_drone": [],
        "obstacle_clearance_time_s": [], "obstacle_clearance_min_m": None,
        "obstacle_clearance_limit_m": result.scenario.safety.obstacle_clearance,
        "obstacle_contacts": contacts,
    }  # fmt: skip
    pos = result.series["position"]
    if not obstacles or pos.shape[0] == 0:
        return out
    for ob in obstacles:
        c = clearance(pos, ob)  # (T, n)
        row, drone = np.unravel_index(int(np.nanargmin(c)), c.shape)
        out["obstacle_clearance_m"].append(float(c[row, drone]))
        out["obstacle_clearance_drone"].append(int(drone))
        out["obstacle_clearance_time_s"].append(float(result.t[row]))
    out["obstacle_clearance_min_m"] = min(out["obstacle_clearance_m"])
    return out
