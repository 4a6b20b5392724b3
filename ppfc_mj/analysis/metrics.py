"""Summary metrics of a run, computed from the result arrays (never inside the loop).

Definitions (also in ``docs/scenarios.md``):

* ``mse_position_m2``: mean over drones, axes and logged samples of ``(X - X_d)^2``, whole run.
* ``mse_attitude_rad2``: the same for ``Xi - Xi_d`` (desired = the command-filtered attitude,
  what the attitude law tracks); ``mse_attitude_command_rad2`` against the roll and pitch the
  position law asks for, before the command filter (it adds the filter's lag).
* ``*_steady``: the same from ``metrics.steady_after`` seconds on (default: 10 s, or the last
  half of a run shorter than 20 s; the start-up transient dominates whole-run averages).
* ``rms_position_steady_m``: root mean square over drones and logged samples of the position
  error *norm* ``|X - X_d|`` in the steady window: the number "steady error" means in comparisons
  and tuning objectives. ``peak_position_error_transient_m``: the largest error norm of any drone
  before the steady window (the transient's peak), so that the two are never mixed.
* ``mean_thrust_n``: mean over drones and samples of the collective thrust actually produced
  (sum of the four rotor forces), leaving out the ``t = 0`` row: no rotor has acted yet then
  (ideal rotors report 0 N).
* ``rms_thrust_deviation_n``: root mean square over drones and the same samples of the collective
  thrust's deviation from hover, ``T_i - m_i g`` (``m_i`` the drone's true mass): the control
  effort beyond holding the drone up (the effort term of ``ppfc-mj tune``'s objective).
* ``convergence_time_s``: first time after which every drone's position error norm stays inside
  ``metrics.settling_band``; ``null`` if it never does.
* ``min_distance_m``: smallest centre-to-centre distance over all pairs and *every physics step*
  (each drone's nearest neighbour, found every step: ``ppfc_mj.sim.neighbours``).
* ``observer_error_position``, ``observer_error_attitude``: max over the steady window of
  ``|D_hat - D|`` / max ``|D|``, ``D`` the composite disturbance the observer estimates
  (:func:`observer_target`).
* the safety filter's and the obstacles' keys: :mod:`ppfc_mj.analysis.filtering`.
* ``safe``: completed, minimum distance *above* the safety distance (the paper's ``d_ij > d``:
  a minimum exactly at ``d`` is unsafe), no contact, no funnel breach; every obstacle's
  clearance above ``safety.obstacle_clearance`` and no drone touching one.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ppfc_mj.analysis.certificate import certify, model_mismatch
from ppfc_mj.analysis.filtering import filter_summary, obstacle_summary
from ppfc_mj.provenance import VERSION, versions
from ppfc_mj.sim.result import RunResult

__all__ = ["summarize", "observer_target", "PAPER_TABLE3", "table3_rows"]

PAPER_TABLE3: dict[str, tuple[str, float, str]] = {
    "mse_position_m2": ("MSE position", 0.005, "m^2"),
    "mse_attitude_rad2": ("MSE attitude", 0.003, "rad^2"),
    "min_distance_m": ("Minimum inter-drone distance", 0.42, "m"),
    "mean_thrust_n": ("Average thrust", 12.5, "N"),
    "convergence_time_s": ("Convergence time", 2.0, "s"),
}


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.mod(a + np.pi, 2.0 * np.pi) - np.pi


def _f(x: Any) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if np.isfinite(x) else None


def summarize(result: RunResult) -> dict[str, Any]:
    """All summary metrics of a run as a JSON-ready dict (see the module docstring)."""
    s = result.scenario
    t = result.t
    pos_err = result.position_error
    att_err = _wrap(result.euler - result.euler_desired)
    steady_after = s.metrics.steady_start(s.duration)
    steady = t >= steady_after
    err_norm = np.linalg.norm(pos_err, axis=2).max(axis=1) if t.size else np.zeros(0)
    outside = np.flatnonzero(err_norm > s.metrics.settling_band)
    if t.size == 0 or (outside.size and outside[-1] == t.size - 1):
        convergence = None
    else:
        convergence = float(t[outside[-1] + 1]) if outside.size else float(t[0])
    thrust = np.nansum(result.rotor_thrust[1:], axis=2)  # row 0: before the first step
    breaches = [e for e in result.events if e.kind == "funnel_breach"]
    contacts = [e for e in result.events if e.kind == "contact"]
    closest = result.closest_approach()
    min_d, min_pair, min_t = closest if closest is not None else (None, None, None)
    iota = np.abs(result.iota)
    cert = certify(result.spec)
    obstacles = obstacle_summary(result)
    clear = obstacles["obstacle_clearance_min_m"]
    nothing_unsafe = (
        not breaches and not contacts and (min_d is None or min_d > s.safety.distance)
        and not obstacles["obstacle_contacts"]
        and (clear is None or clear > s.safety.obstacle_clearance)
    )  # fmt: skip
    safe: bool | None
    if result.status == "completed":
        safe = nothing_unsafe
    elif result.status in ("interrupted", "error") and nothing_unsafe:
        safe = None  # unknown: the run did not finish, and nothing unsafe happened before
    else:
        safe = False
    summary: dict[str, Any] = {
        "scenario": s.name,
        "controller": result.spec.controller_kind,
        "controller_model": model_mismatch(result.spec) or None,
        "seed": s.seed,
        "source_file": s.source_file,
        "overrides": list(s.overrides),
        "ppfc_mj_version": VERSION,
        "versions": versions(),
        "status": result.status,
        "reason": result.reason,
        "partial": result.partial,
        "duration_s": s.duration,
        "simulated_s": _f(t[-1]) if t.size else 0.0,
        "steps": int(result.steps),
        "wall_time_s": round(result.wall_time_s, 3),
        "n_drones": s.n_drones,
        "min_distance_m": _f(min_d),
        "min_distance_pair": list(min_pair) if min_pair is not None else None,
        "min_distance_time_s": _f(min_t),
        "safety_distance_m": s.safety.distance,
        "neighbour_cutoff_m": _f(result.neighbour_cutoff_m),
        "collisions": len(contacts),
        "funnel_breaches": len(breaches),
        "max_funnel_ratio": _f(np.nanmax(iota)) if iota.size else None,
        "mse_position_m2": _f(np.nanmean(pos_err**2)),
        "mse_attitude_rad2": _f(np.nanmean(att_err**2)),
        "mse_position_steady_m2": _f(np.nanmean(pos_err[steady] ** 2)) if steady.any() else None,
        "mse_attitude_steady_rad2": _f(np.nanmean(att_err[steady] ** 2)) if steady.any() else None,
        "rms_position_steady_m": _f(np.sqrt(np.nanmean(np.sum(pos_err[steady] ** 2, axis=2))))
        if steady.any()
        else None,
        "peak_position_error_transient_m": _f(err_norm[~steady].max()) if (~steady).any() else None,
        **_command_mse(result, steady),
        "final_position_error_m": _f(err_norm[steady].max()) if steady.any() else None,
        "mean_thrust_n": _f(np.nanmean(thrust)) if thrust.size else None,
        "rms_thrust_deviation_n": _f(
            np.sqrt(np.nanmean((thrust - result.spec.mass * s.physics.gravity) ** 2))
        )
        if thrust.size
        else None,
        "convergence_time_s": convergence,
        "settling_band_m": s.metrics.settling_band,
        "steady_after_s": steady_after,
        "observer_error_position": _observer_error(result, steady, "position"),
        "observer_error_attitude": _observer_error(result, steady, "attitude"),
        "network_output_max": {
            "position_ms2": _largest(result, "network_position"),
            "attitude_rads2": _largest(result, "network_attitude"),
        },
        **filter_summary(result),
        **obstacles,
        "safe": safe,
        "a_priori_certificate": cert.to_dict(),
        "events": [e.to_dict() for e in result.events],
    }
    return summary


def observer_target(result: RunResult, part: str) -> np.ndarray | None:
    """``(T, n, 3)``: what the ``part`` observer (``position`` | ``attitude``) estimates in its
    own model, the composite disturbance less the network's output where the controller logs one
    (the observer's model holds the network: :mod:`ppfc_mj.control.laws.composite`); ``None``
    for a controller without that observer."""
    if f"d_hat_{part}" not in result.series:
        return None
    target = result.series[f"d_composite_{part}"]
    network = result.series.get(f"network_{part}")
    return target if network is None else target - network


def _observer_error(result: RunResult, steady: np.ndarray, part: str) -> float | None:
    """max ``|D_hat - D|`` / max ``|D|`` over the steady window, ``D`` the observer's target
    (:func:`observer_target`); ``None`` for a controller without that observer, or ``D = 0``."""
    target = observer_target(result, part)
    if target is None or not steady.any():
        return None
    d = target[steady]
    scale = np.nanmax(np.abs(d))
    err = np.nanmax(np.abs(result.series[f"d_hat_{part}"][steady] - d))
    return _f(err / scale) if scale > 0 else None


def _largest(result: RunResult, name: str) -> float | None:
    """The largest ``|value|`` of a controller's series (``None``: it does not log it)."""
    values = result.series.get(name)
    return _f(np.abs(values).max()) if values is not None and values.size else None


def _command_mse(result: RunResult, steady: np.ndarray) -> dict[str, float | None]:
    """Attitude MSE against the commanded angles (before the command filter), where logged."""
    if "euler_command" not in result.series:
        return {}
    err = _wrap(result.euler - result.euler_command)
    return {
        "mse_attitude_command_rad2": _f(np.nanmean(err**2)) if err.size else None,
        "mse_attitude_command_steady_rad2": _f(np.nanmean(err[steady] ** 2))
        if steady.any()
        else None,
    }


def table3_rows(summary: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """``(metric, measured, paper, unit)`` rows for the paper's Table 3."""
    rows = []
    for key, (label, paper, unit) in PAPER_TABLE3.items():
        value = summary.get(key)
        rows.append((label, "n/a" if value is None else f"{value:.4g}", f"{paper:g}", unit))
    return rows
