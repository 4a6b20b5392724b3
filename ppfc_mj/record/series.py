"""The time series of the recording: distances, funnels, observers, networks, attitude, rotors."""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun as rr

from ppfc_mj.analysis.metrics import observer_target
from ppfc_mj.record.columns import ColumnSet
from ppfc_mj.record.layout import (
    NEAREST_PATH,
    TIMELINE,
    RecordingPlan,
    estimate_parts,
    extra_series,
    pair_name,
    pair_path,
    world_series,
)
from ppfc_mj.record.style import (
    AXES,
    AXIS_COLORS,
    EULER,
    FUNNEL_COLOR,
    OTHER_PAIR_COLOR,
    PAIR_COLORS,
    ROTOR_COLORS,
    SAFETY_LINE_COLOR,
    Sets,
    Style,
    add_scalars,
    add_style,
    dark,
    drone_color,
    light,
    line_style,
)
from ppfc_mj.sim.result import RunResult

# --- time series -------------------------------------------------------------------------------


def _series(sets: Sets, path: str, style: Style, values: np.ndarray) -> None:
    """A styled scalar entity: static ``style``, ``values`` ``(T, k)`` on the timeline."""
    add_style(sets.static, path, style)
    add_scalars(sets.series, path, values)


def log_distances(
    sets: Sets, result: RunResult, summary: dict[str, Any], plan: RecordingPlan
) -> None:
    """The logged pairs' distances, the nearest-neighbour series, the safety line, the minimum."""
    static, series = sets.static, sets.series
    n, dist = result.n_drones, plan.distances
    rank = {k: r for r, k in enumerate(plan.shown_pairs)}
    minimum = plan.pair_minimum
    for k, (i, j) in enumerate(plan.pairs.tolist()):
        path = pair_path(i, j)
        r = rank.get(k)
        color = PAIR_COLORS[r % len(PAIR_COLORS)] if r is not None else OTHER_PAIR_COLOR
        name = pair_name(i, j)
        if minimum is not None and np.isfinite(minimum[k]):
            name += f" (min {minimum[k]:.3f} m)"
        add_style(static, path, line_style(name, color, 2.0 if r is not None else 1.0))
        add_scalars(series, path, dist[:, k])
    if plan.large:
        names = [f"drone{i} nearest" for i in range(n)]
        add_style(static, NEAREST_PATH, line_style(names, [drone_color(i) for i in range(n)]))
        add_scalars(series, NEAREST_PATH, plan.nearest)
    if result.t.size == 0:
        return
    d = result.scenario.safety.distance
    add_style(static, "/distance/safety", line_style(f"safety {d:g} m", SAFETY_LINE_COLOR, 2.5))
    add_scalars(sets.ends, "/distance/safety", np.array([d, d]))
    _log_minimum(sets, result, summary)


def _log_minimum(sets: Sets, result: RunResult, summary: dict[str, Any]) -> None:
    """``/distance/minimum``: one marked point at the run's closest approach."""
    d_min, t_min = summary.get("min_distance_m"), summary.get("min_distance_time_s")
    if d_min is None or t_min is None:
        return
    d = result.scenario.safety.distance
    pair = summary.get("min_distance_pair") or ("?", "?")
    name = f"minimum {d_min:.3f} m ({pair_name(*pair)}, t = {t_min:.2f} s)"
    marker = rr.SeriesPoints(
        names=name,
        colors=SAFETY_LINE_COLOR if d_min < d else (0, 0, 0),
        markers="diamond",
        marker_sizes=6.0,
    )
    sets.static.add_archetype("/distance/minimum", marker)
    at = ColumnSet(TIMELINE, np.array([t_min], dtype=float))
    add_scalars(at, "/distance/minimum", np.array([d_min]))
    sets.extra += at.chunks()


def _beside_style(names: tuple[list[str], list[str]], colors=AXIS_COLORS) -> Style:
    """``under`` as wide light lines beneath ``over`` as thin lines, same colours."""
    k = len(names[0])
    under = [light(c, 0.6) for c in colors]
    return line_style([*names[0], *names[1]], [*under, *colors], [4.0] * k + [1.5] * k)


_FUNNEL_STYLES = [
    line_style(
        [f"E_{a}", f"+rho_{a}", f"-rho_{a}"],
        [AXIS_COLORS[k], FUNNEL_COLOR, FUNNEL_COLOR],
        [2.0, 1.5, 1.5],
    )
    for k, a in enumerate(AXES)
]
_EPS_STYLE = line_style([f"eps_{a}" for a in AXES], AXIS_COLORS)
_OBSERVER_STYLE = line_style(  # like with like: D_hat over what it estimates, wide and light;
    # the injected part alone (d_true_*, not what the observer estimates) thin and dark
    [
        *(f"D_{a} composite - nn (the observer's target)" for a in AXES),
        *(f"D_{a} injected only (truth effects)" for a in AXES),
        *(f"D_hat_{a}" for a in AXES),
    ],
    [*(light(c, 0.6) for c in AXIS_COLORS), *(dark(c) for c in AXIS_COLORS), *AXIS_COLORS],
    [4.0] * 3 + [0.75] * 3 + [1.5] * 3,
)
_NETWORK_STYLES = {
    part: line_style([f"W^T S_{a} ({part})" for a in AXES], AXIS_COLORS)
    for part in ("position", "attitude")
}
_ATTITUDE_STYLE = _beside_style(
    ([f"{e} desired (deg)" for e in EULER], [f"{e} (deg)" for e in EULER])
)
_ROTOR_STYLE = _beside_style(
    ([f"rotor{k} command" for k in range(4)], [f"rotor{k} thrust" for k in range(4)]),
    ROTOR_COLORS,
)


def _estimates(result: RunResult, sl: slice) -> dict[str, np.ndarray]:
    """Per part: ``(k, axis, T, [truth, estimate, +3 sigma, -3 sigma])`` of the drones ``sl``
    (the band is NaN where the estimator has no covariance: complementary)."""
    logged, out = result.series, {}
    var = {"position": "position", "velocity": "velocity", "attitude": "attitude"}
    for part, truth, scale in estimate_parts(result):
        est = logged[f"estimate_{truth}"][:, sl]
        true = logged[truth][:, sl]
        if part == "attitude":  # the estimate's angle unwrapped to the truth's
            est = true + (est - true + np.pi) % (2 * np.pi) - np.pi
        band = 3.0 * np.sqrt(logged[f"estimate_var_{var[part]}"][:, sl])
        values = np.stack([true, est, est + band, est - band], axis=-1) * scale  # (T, k, 3, 4)
        out[part] = _drone_major(values)
    return out


def _estimate_style(part: str, axis: str, unit: str, color: Any) -> Style:
    names = [f"{axis} truth", f"{axis} estimate", f"+3 sigma ({unit})", f"-3 sigma ({unit})"]
    band = light(color, 0.5)
    return line_style(names, [dark(color), color, band, band], [3.0, 1.5, 1.0, 1.0])


_ESTIMATE_STYLES = {
    part: [_estimate_style(part, a, unit, AXIS_COLORS[k])
           for k, a in enumerate(EULER if part == "attitude" else AXES)]
    for part, unit in (("position", "m"), ("velocity", "m/s"), ("attitude", "deg"))
}  # fmt: skip


def _extra_style(name: str, width: int) -> Style:
    """``name_x, name_y, name_z`` for three values per drone, else ``name[k]``."""
    if width == 3:
        return line_style([f"{name}_{a}" for a in AXES], AXIS_COLORS)
    colors = [AXIS_COLORS[k % 3] for k in range(width)]
    return line_style([f"{name}[{k}]" for k in range(width)], colors)


def _drone_major(values: np.ndarray) -> np.ndarray:
    """``(T, k, ..., m)`` -> contiguous ``(k, ..., T, m)``: each drone's series one block."""
    return np.ascontiguousarray(np.moveaxis(np.asarray(values, dtype=np.float64), 0, -2))


def log_drone_series(sets: Sets, result: RunResult, drones: range) -> None:
    """Funnels, attitude, rotors and U1 of ``drones`` (consecutive), and where the controller
    logs them eps, observers, networks and its own telemetry."""
    static, ends = sets.static, sets.ends
    sl = slice(drones.start, drones.stop)
    logged = result.series
    err, rho = result.formation_error[:, sl], result.funnel[:, sl]
    funnel = _drone_major(np.stack([err, rho, -rho], axis=-1))  # (k, axis, T, [E, +rho, -rho])
    eps = _drone_major(result.eps[:, sl]) if "eps" in logged else None
    observer = {  # [target, injected only, D_hat] (see _OBSERVER_STYLE)
        p: _drone_major(
            np.concatenate(
                [target[:, sl], logged[f"d_true_{p}"][:, sl], logged[f"d_hat_{p}"][:, sl]], -1
            )
        )
        for p in ("position", "attitude")
        if (target := observer_target(result, p)) is not None
    }
    network = {
        p: _drone_major(logged[f"network_{p}"][:, sl])
        for p in ("position", "attitude")
        if f"network_{p}" in logged
    }
    extra = {name: _drone_major(logged[name][:, sl]) for name in extra_series(result)}
    truth = {name: _drone_major(logged[name][:, sl]) for name in world_series(result)}
    euler = np.concatenate([result.euler_desired[:, sl], result.euler[:, sl]], axis=-1)
    attitude = _drone_major(np.degrees(euler))
    rotors = _drone_major(
        np.concatenate([result.rotor_command[:, sl], result.rotor_thrust[:, sl]], axis=-1)
    )
    estimate = _estimates(result, sl)
    u1 = _drone_major(result.wrench[:, sl, :1])
    limits = result.thrust_limits if result.thrust_limits is not None and result.t.size else None
    for a, i in enumerate(drones):
        for k, axis in enumerate(AXES):
            _series(sets, f"/funnel/drone{i}/{axis}", _FUNNEL_STYLES[k], funnel[a, k])
        if eps is not None:
            _series(sets, f"/transformed_error/drone{i}", _EPS_STYLE, eps[a])
        for p, values in observer.items():
            _series(sets, f"/observer/drone{i}/{p}", _OBSERVER_STYLE, values[a])
        for p, values in network.items():
            _series(sets, f"/network/drone{i}/{p}", _NETWORK_STYLES[p], values[a])
        for name, values in extra.items():
            _series(sets, f"/telemetry/{name}/drone{i}", _extra_style(name, values.shape[-1]),
                    values[a])  # fmt: skip
        for name, values in truth.items():
            _series(sets, f"/truth/{name}/drone{i}", _extra_style(name, values.shape[-1]),
                    values[a])  # fmt: skip
        for part, values in estimate.items():
            for k, axis in enumerate(EULER if part == "attitude" else AXES):
                _series(sets, f"/estimate/{part}/drone{i}/{axis}", _ESTIMATE_STYLES[part][k],
                        values[a, k])  # fmt: skip
        _series(sets, f"/attitude/drone{i}", _ATTITUDE_STYLE, attitude[a])
        base = f"/rotors/drone{i}"
        _series(sets, base, _ROTOR_STYLE, rotors[a])
        for name, lim in zip(("min", "max"), limits if limits is not None else (), strict=True):
            value = float(lim[i])
            if np.isfinite(value):
                path = f"{base}/limits/{name}"
                add_style(
                    static, path, line_style(f"thrust {name} {value:g} N", SAFETY_LINE_COLOR, 2.0)
                )
                add_scalars(ends, path, np.array([value, value]))
        _series(sets, f"/u1/drone{i}", line_style(f"U1 drone{i} (N)", drone_color(i)), u1[a])
