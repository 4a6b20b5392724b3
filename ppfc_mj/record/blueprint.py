"""The default blueprint of a run's recording (the first look), laid out by its plan.

Left: the 3D formation over the verdict. Right: the funnels (a tab per ``FUNNEL_GROUP``
drones), the distance view (the closest pairs, the safety line and the minimum) and the detail
tabs of the focus drones. The time panel selects the closest approach and loops over it
(:func:`time_panel` says why that and not a cursor). Which drones and pairs: :mod:`.layout`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ppfc_mj.analysis.metrics import observer_target
from ppfc_mj.record.layout import (
    NEAR_FACTOR,
    NEAREST_PATH,
    TIMELINE,
    RecordingPlan,
    estimate_parts,
    extra_series,
    pair_path,
    plan_recording,
    world_series,
)
from ppfc_mj.sim.result import RunResult

__all__ = ["default_blueprint", "closest_window", "time_panel", "CLOSEST_WINDOW_S"]

CLOSEST_WINDOW_S = 0.5  # the time selection runs this long either side of the closest approach
LEGEND_ROOM = 0.5  # the distance view's time axis runs this fraction of the run past its end
EYE_DIRECTION = np.array([0.5, -0.7, 0.85])  # from the target towards the camera
EYE_DISTANCE_M = 1.0  # camera distance: this plus EYE_DISTANCE_PER_M x formation radius
EYE_DISTANCE_PER_M = 1.6
EYE_MIN_RADIUS_M = 0.5  # frame at least this much around the formation
TRAIL_S = 3.0  # seconds of trail in the 3D view
LOOKAHEAD_S = 3.0  # seconds of reference points ahead of the cursor


def closest_window(result: RunResult, summary: dict[str, Any]) -> tuple[float, float] | None:
    """``(start, end)`` s: ``CLOSEST_WINDOW_S`` either side of the closest approach, within the
    run (None without one)."""
    t_min = summary.get("min_distance_time_s")
    t = np.asarray(result.t, dtype=float)
    if t_min is None or t.size == 0:
        return None
    start = max(float(t[0]), float(t_min) - CLOSEST_WINDOW_S)
    return start, max(start, min(float(t[-1]), float(t_min) + CLOSEST_WINDOW_S))


def time_panel(window: tuple[float, float] | None) -> rrb.TimePanel:
    """The time panel: collapsed, on ``sim_time``, looping over the closest approach.

    Rerun 0.41 cannot place the time cursor from a blueprint or a file: ``TimePanelBlueprint``
    has ``state, timeline, playback_speed, fps, play_state, loop_mode, time_selection`` and no
    time (``rerun/blueprint/archetypes/time_panel_blueprint.py``; "The time panel blueprint has
    no field for the position of the time cursor", https://rerun.io/docs/howto/visualization/
    control-the-viewer). The supported ways act on a running viewer: a ``#when=TIMELINE@TIME``
    URL fragment (for dataset segment URLs; on a recording streamed from ``--serve-web`` the
    viewer drops it, tried), ``rerun.experimental.ViewerClient.set_time`` or the web viewer's
    ``set_time``. Sending the minimum's sample first does not help either: a paused viewer
    opened the file at t = 0 (tried). What a file can say: select the closest approach and loop
    over it. The viewer then plays from the first sample into the selection and replays it
    (``re_viewer_context/src/time_control``: playing, the cursor goes back to the selection's
    start once past its end); the 0.41 web viewer showed the cursor inside the selection, and
    the viewer test checks that.
    """
    if window is None:
        return rrb.TimePanel(state="collapsed", timeline=TIMELINE)
    selection = rrb.components.AbsoluteTimeRange(
        int(round(window[0] * 1e9)), int(round(window[1] * 1e9))
    )
    return rrb.TimePanel(
        state="collapsed",
        timeline=TIMELINE,
        play_state="playing",
        loop_mode="selection",
        time_selection=selection,
    )


def _per_drone(drones: tuple[int, ...], name: str, make) -> rrb.Grid:
    cols = 2 if len(drones) > 1 else 1
    return rrb.Grid(*(make(i) for i in drones), grid_columns=cols, name=name)


_LEGENDS: dict[bool, rrb.PlotLegend] = {}


def _plot(origin: str, name: str, legend: bool = False, **kw: Any) -> rrb.TimeSeriesView:
    if legend not in _LEGENDS:  # built once: the same property object serves every view
        _LEGENDS[legend] = rrb.PlotLegend(visible=legend, corner=rrb.Corner2D.RightTop)
    return rrb.TimeSeriesView(origin=origin, name=name, plot_legend=_LEGENDS[legend], **kw)


def _eye(result: RunResult, at_s: float | None) -> rrb.EyeControls3D:
    """Orbit camera from the side and above on the formation at ``at_s`` (the closest
    approach; the last sample without one). The selection loops +-``CLOSEST_WINDOW_S`` around
    it, so the formation drifts across the view and is centred at the approach itself."""
    t = np.asarray(result.t, dtype=float)
    if t.size == 0:
        return rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital)
    k = len(t) - 1 if at_s is None else min(int(np.searchsorted(t, at_s)), len(t) - 1)
    points = np.asarray(result.position[k], dtype=float)
    points = points[np.all(np.isfinite(points), axis=1)]
    if len(points) == 0:
        return rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital)
    target = 0.5 * (points.min(axis=0) + points.max(axis=0))
    radius = max(float(np.linalg.norm(points - target, axis=1).max()), EYE_MIN_RADIUS_M)
    direction = EYE_DIRECTION / np.linalg.norm(EYE_DIRECTION)
    position = target + (EYE_DISTANCE_M + EYE_DISTANCE_PER_M * radius) * direction
    return rrb.EyeControls3D(
        kind=rrb.Eye3DKind.Orbital, look_target=target, position=position, eye_up=(0, 0, 1)
    )


def _ranges(values: np.ndarray, pad: float = 0.1) -> list[tuple[float, float] | None]:
    """Per row of ``values`` ``(k, m)``, a y range that ignores the first-sample spikes: the
    0.5-99.5 percentiles of its finite values, padded."""
    finite = np.isfinite(values)
    if finite.all() and values.shape[1]:
        bounds = np.percentile(values, [0.5, 99.5], axis=1).T
    else:
        bounds = [
            np.percentile(row[ok], [0.5, 99.5]) if ok.any() else None
            for row, ok in zip(values, finite, strict=True)
        ]
    out: list[tuple[float, float] | None] = []
    for b in bounds:
        if b is None:
            out.append(None)
            continue
        lo, hi = float(b[0]), float(b[1])
        span = max(hi - lo, 1e-9)
        out.append((lo - pad * span, hi + pad * span))
    return out


def distance_contents(plan: RecordingPlan) -> list[str]:
    """The entities of the distance view: the closest pairs (or, in a large formation, every
    drone's nearest neighbour), the safety line and the minimum."""
    if plan.large:
        shown = [NEAREST_PATH]
    else:
        shown = [pair_path(*map(int, plan.pairs[k])) for k in plan.shown_pairs]
    return [*shown, "/distance/safety", "/distance/minimum"]


def _distance_view(result: RunResult, summary: dict[str, Any], plan: RecordingPlan):
    d_min, d = summary.get("min_distance_m"), result.scenario.safety.distance
    if plan.large:
        title, values = "nearest-neighbour distance per drone", plan.nearest
    else:
        k = len(plan.shown_pairs)
        title = f"the {k} closest pairs" if k < len(plan.pairs) else "inter-drone distance"
        values = plan.distances[:, list(plan.shown_pairs)]
    if d_min is not None:
        title += f" (minimum {d_min:.3f} m, safety {d:g} m)"
    finite = values[np.isfinite(values)]
    top = max(float(finite.max()), d) if finite.size else np.nan
    axis = rrb.ScalarAxis(range=(0.0, 1.1 * top)) if np.isfinite(top) else None
    kw: dict[str, Any] = {"contents": distance_contents(plan), "axis_y": axis}
    t = np.asarray(result.t, dtype=float)
    if not plan.large and t.size > 1:  # an empty strip right of the data, under the legend
        end = t[-1] + LEGEND_ROOM * (t[-1] - t[0])
        kw["axis_x"] = rrb.TimeAxis(
            link="Independent",
            view_range=rrb.TimeRange(
                start=rr.TimeRangeBoundary.absolute(seconds=float(t[0])),
                end=rr.TimeRangeBoundary.absolute(seconds=float(end)),
            ),
        )
    return _plot("/distance", title, legend=not plan.large, **kw)


def _funnels(plan: RecordingPlan, summary: dict[str, Any]) -> rrb.Container:
    """A 2 x 2 grid per group of drones; several groups are tabs, the closest pair's open."""

    def make(i: int) -> rrb.TimeSeriesView:
        return _plot(f"/funnel/drone{i}", f"drone{i}: E in ±rho")

    groups = plan.funnel_groups()
    if len(groups) == 1:
        return _per_drone(groups[0], "funnels", make)
    pair = summary.get("min_distance_pair") or (0,)
    active = next((k for k, g in enumerate(groups) if pair[0] in g), 0)
    tabs = [_per_drone(g, f"funnels {_label(g)}", make) for g in groups]
    return rrb.Tabs(*tabs, active_tab=active)


def _label(drones: tuple[int, ...]) -> str:
    consecutive = list(drones) == list(range(drones[0], drones[-1] + 1))
    if consecutive and len(drones) > 1:
        return f"{drones[0]}-{drones[-1]}"
    return ", ".join(map(str, drones))


def _details(result: RunResult, plan: RecordingPlan) -> rrb.Tabs:
    drones = plan.focus or plan.plotted

    def observer(part: str):
        columns = list(drones)
        hat, target = getattr(result, f"d_hat_{part}"), observer_target(result, part)
        both = np.concatenate([hat[:, columns], target[:, columns]])  # (2T, k, 3)
        ranges = _ranges(np.moveaxis(both, 1, 0).reshape(len(drones), -1))

        def make(a: int) -> rrb.TimeSeriesView:
            i, rng = drones[a], ranges[a]
            axis = rrb.ScalarAxis(range=rng) if rng else None
            title = f"drone{i}: D_hat vs composite D ({part}; thin: injected only)"
            return _plot(f"/observer/drone{i}/{part}", title, axis_y=axis)

        return _per_drone(tuple(range(len(drones))), f"observer ({part})", make)

    def grid(kind: str, path: str, title: str) -> rrb.Grid:
        return _per_drone(drones, kind, lambda i: _plot(f"/{path}/drone{i}", f"drone{i}: {title}"))

    u1 = [f"/u1/drone{i}" for i in drones]
    logged = result.series
    tabs = [observer(p) for p in ("position", "attitude") if f"d_hat_{p}" in logged]
    if "network_position" in logged or "network_attitude" in logged:
        tabs.append(grid("networks", "network", "networks"))
    tabs += [
        grid("attitude", "attitude", "attitude"),
        grid("rotors", "rotors", "rotor thrusts"),
        _plot("/u1", "U1", legend=True, contents=u1),
    ]
    if "eps" in logged:
        tabs.append(grid("eps", "transformed_error", "eps"))
    tabs += [grid(name, f"telemetry/{name}", name) for name in extra_series(result)]
    tabs += [grid(name, f"truth/{name}", f"{name} (truth)") for name in world_series(result)]
    tabs += [grid(f"estimate ({part})", f"estimate/{part}", f"{part}: estimate, truth, 3 sigma")
             for part, _, _ in estimate_parts(result)]  # fmt: skip
    return rrb.Tabs(*tabs, active_tab=0)


def default_blueprint(
    result: RunResult,
    summary: dict[str, Any] | None = None,
    plan: RecordingPlan | None = None,
    *,
    video: bool = False,
) -> rrb.Blueprint:
    """The first look: 3D formation and verdict left; funnels, distances, details right.
    ``video``: the recording holds the run's video (``/video``): a tab beside the 3D view."""
    summary = result.summary if summary is None else summary
    plan = plan_recording(result, summary) if plan is None else plan
    window = closest_window(result, summary)
    trail = rrb.VisibleTimeRanges(
        timeline=TIMELINE,
        start=rr.TimeRangeBoundary.cursor_relative(seconds=-TRAIL_S),
        end=rr.TimeRangeBoundary.cursor_relative(seconds=0.0),
    )
    ahead = rrb.VisibleTimeRanges(
        timeline=TIMELINE,
        start=rr.TimeRangeBoundary.cursor_relative(seconds=-TRAIL_S),
        end=rr.TimeRangeBoundary.cursor_relative(seconds=LOOKAHEAD_S),
    )
    overrides: dict[str, Any] = {f"/world/trails/drone{i}": trail for i in range(plan.n_drones)}
    overrides["/world/reference"] = ahead
    world = rrb.Spatial3DView(
        origin="/world",
        name=f"formation (spheres of diameter d: red, a neighbour < d; orange < {NEAR_FACTOR:g} d)",
        overrides=overrides,
        line_grid=rrb.LineGrid3D(visible=True, spacing=1.0),
        eye_controls=_eye(result, summary.get("min_distance_time_s")),
    )
    text = rrb.Tabs(
        rrb.TextDocumentView(origin="/run/status", name="verdict"),
        rrb.TextLogView(origin="/run/events", name="events"),
        rrb.TextDocumentView(origin="/run/summary", name="summary"),
        rrb.TextDocumentView(origin="/run/scenario", name="scenario"),
        active_tab=0,
    )
    right = rrb.Vertical(
        _funnels(plan, summary),
        _distance_view(result, summary, plan),
        _details(result, plan),
        row_shares=[4, 3, 3],
    )
    if video:
        world = rrb.Tabs(world, rrb.Spatial2DView(origin="/video", name="video"), active_tab=0)
    layout = rrb.Horizontal(
        rrb.Vertical(world, text, row_shares=[2, 1]), right, column_shares=[5, 6]
    )
    return rrb.Blueprint(
        layout,
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        time_panel(window),
        auto_views=False,
    )
