"""The measurements behind the claims table, each a function of a :class:`RunResult`.

Every function returns plain numbers (JSON-ready) and says what it measured against what; the
verdicts are made in :mod:`ppfc_mj.claims.rows`, not here.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from ppfc_mj.analysis.metrics import observer_target

if TYPE_CHECKING:
    from ppfc_mj.sim.result import RunResult

__all__ = [
    "settle_time",
    "observer_estimate",
    "attitude_settling",
    "network_share",
    "pair_minimum",
    "group_minimum",
    "mse_from",
    "mse_window_start",
    "funnel_window",
]


def _f(x: Any) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if np.isfinite(x) else None


def settle_time(t: np.ndarray, err: np.ndarray, band: float) -> float | None:
    """The first time after which ``err`` (``(T,)``, already reduced over drones and axes) stays
    within ``band`` to the end of the run; ``None`` if the last sample is outside."""
    outside = np.flatnonzero(~(err <= band))  # NaN counts as outside
    if t.size == 0 or (outside.size and outside[-1] == t.size - 1):
        return None
    return float(t[outside[-1] + 1]) if outside.size else float(t[0])


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.mod(a + np.pi, 2.0 * np.pi) - np.pi


def observer_estimate(
    result: RunResult,
    subsystem: Literal["position", "attitude"],
    band_fraction: float = 0.05,
    after_s: float = 3.0,
) -> dict[str, Any]:
    """How well an observer's estimate ``d_hat_<subsystem>`` follows the disturbance it estimates.

    The one measurement of the observer claims. The truth is what the observer estimates in its
    own model (:func:`ppfc_mj.analysis.metrics.observer_target`: the composite disturbance
    ``d_composite_<subsystem>``, the plant's truth plus what the controller's model leaves out,
    less the network's output) where the run logs it, else ``d_true_<subsystem>`` (the injected
    truth effects alone); ``truth`` names which. ``scale`` is the truth's amplitude from
    ``after_s`` on (largest ``|truth|`` over drones and axes: the disturbance of the flight,
    not of the start-up transient, whose angular rates make the attitude composite hundreds of
    times larger); ``settle_s`` the first time after which every drone's and axis'
    ``|d_hat - truth|`` stays within ``band_fraction * scale``; ``error_after`` the largest error
    from ``after_s`` on, absolute and as a fraction of ``scale``. Empty values (``None``) for a
    run without that observer.
    """
    composite, external = f"d_composite_{subsystem}", f"d_true_{subsystem}"
    truth_name = composite if composite in result.series else external
    out: dict[str, Any] = {
        "truth": truth_name, "band_fraction": band_fraction, "after_s": after_s,
        "scale": None, "settle_s": None, "error_after": None, "error_after_fraction": None,
    }  # fmt: skip
    est = result.series.get(f"d_hat_{subsystem}")
    if composite in result.series:
        truth = observer_target(result, subsystem)
    else:
        truth = result.series.get(truth_name)
    t = result.t
    late = t >= after_s
    if est is None or truth is None or t.size < 2 or not late.any():
        return out
    err = np.abs(est - truth).reshape(t.size, -1).max(axis=1)
    scale = float(np.abs(truth[late]).max())
    out["scale"] = _f(scale)
    if scale <= 0:
        return out
    out["settle_s"] = settle_time(t, err, band_fraction * scale)
    out["error_after"] = _f(err[late].max())
    out["error_after_fraction"] = _f(err[late].max() / scale)
    return out


def attitude_settling(
    result: RunResult, bands: Sequence[float], drones: Sequence[int]
) -> dict[str, Any]:
    """When the attitude errors ``|Xi - Xi_d|`` (wrapped; ``Xi_d`` the command-filtered attitude
    the attitude law tracks, ``euler_desired``) of ``drones`` settle into each band (rad), and
    the largest error from 5 s on."""
    t = result.t
    err = np.abs(_wrap(result.euler - result.euler_desired))[:, list(drones)]
    worst = err.reshape(t.size, -1).max(axis=1)
    late = t >= 5.0
    return {
        "drones": list(drones),
        "settle_s": {f"{b:g}": settle_time(t, worst, b) for b in bands},
        "max_after_5s_rad": _f(worst[late].max()) if late.any() else None,
    }


def network_share(result: RunResult, after_s: float = 4.0) -> dict[str, Any]:
    """The position networks' output against the uncertainty they are meant to approximate.

    The uncertainty of the position subsystem is the scenario's linear drag, ``-c X_dot``
    (m/s^2 for the paper's 1 kg drone: Table 1's ``Delta f_1``), computed from the logged
    velocity (the plant's truth). ``share_after``: largest network output over largest
    uncertainty, from ``after_s`` on.
    """
    net = result.series.get("network_position")
    t = result.t
    if net is None or t.size == 0:
        return {"output_max": None, "output_max_after": None, "uncertainty_max_after": None,
                "share_after": None, "attitude_output_max": None}  # fmt: skip
    drag = float(result.scenario.truth.linear_drag)
    unc = np.abs(drag * result.velocity)  # linear_drag is per unit mass (m/s^2 per m/s)
    late = t >= after_s
    out_after = float(np.abs(net[late]).max()) if late.any() else None
    unc_after = float(unc[late].max()) if late.any() else None
    att = result.series.get("network_attitude")
    return {
        "output_max": _f(np.abs(net).max()),
        "output_max_after": _f(out_after),
        "uncertainty_max_after": _f(unc_after),
        "share_after": _f(out_after / unc_after) if out_after is not None and unc_after else None,
        "attitude_output_max": _f(np.abs(att).max()) if att is not None else None,
    }


def pair_minimum(result: RunResult, i: int, j: int) -> tuple[float | None, float | None]:
    """Pair ``(i, j)``'s minimum distance over every physics step, and when (m, s)."""
    a, b = min(i, j), max(i, j)
    hit = np.flatnonzero((result.pairs[:, 0] == a) & (result.pairs[:, 1] == b))
    if not hit.size:
        return None, None
    k = int(hit[0])
    return _f(result.min_distance[k]), _f(result.min_distance_time[k])


def group_minimum(result: RunResult, drones: Sequence[int]) -> dict[str, Any]:
    """The smallest distance between any two of ``drones`` over every physics step."""
    keep = set(drones)
    best: dict[str, Any] = {"distance_m": None, "pair": None, "time_s": None}
    for k, (a, b) in enumerate(result.pairs.tolist()):
        if a in keep and b in keep:
            d = float(result.min_distance[k])
            if best["distance_m"] is None or d < best["distance_m"]:
                best = {"distance_m": d, "pair": [a, b], "time_s": _f(result.min_distance_time[k])}
    return best


def _sample_mse(result: RunResult) -> np.ndarray:
    err = result.position_error
    return np.nanmean(err.reshape(err.shape[0], -1) ** 2, axis=1)


def mse_from(result: RunResult, t0: float) -> float | None:
    """Position MSE (mean over drones, axes and samples) from ``t0`` on."""
    keep = result.t >= t0
    return _f(_sample_mse(result)[keep].mean()) if keep.any() else None


def mse_window_start(result: RunResult, target: float) -> float | None:
    """The earliest ``t0`` for which the position MSE from ``t0`` to the end is at most
    ``target`` (``None``: no window that ends at the run's end reaches it)."""
    per = _sample_mse(result)
    suffix = np.cumsum(per[::-1])[::-1] / np.arange(per.size, 0, -1)
    ok = np.flatnonzero(suffix <= target)
    return float(result.t[ok[0]]) if ok.size else None


def funnel_window(result: RunResult, start: float, end: float) -> float | None:
    """Largest ``|E| / rho`` over drones and axes in ``[start, end]`` (``None``: not flown)."""
    keep = (result.t >= start) & (result.t <= end)
    return _f(np.abs(result.iota[keep]).max()) if keep.any() else None
