"""What a run's recording holds for its formation size, and its default blueprint (the first look).

Small formations (``n <= FULL_PAIRS_MAX_DRONES``) are recorded and laid out in full: every pair
``/distance/drone{i}-drone{j}`` and per-drone plots for every drone. Larger ones would drown the
file and the viewer in ``n (n - 1) / 2`` distance series (32,640 at 256 drones), so there
(:func:`plan_recording`):

- the pairs logged are the run's watched pairs (each drone's ``WATCHED_PER_DRONE`` nearest
  drones at ``t = 0``, :mod:`ppfc_mj.sim.neighbours`) and each drone's closest approach over the
  run (found every physics step), so the run's closest pair is always in and at most
  ``(WATCHED_PER_DRONE + 1) x n`` pairs are. Their distances come from the logged positions.
- ``/distance/nearest`` has each drone's distance to its nearest neighbour (over all pairs, at the
  logging rate, from the simulator's search): the distance view shows it with the safety line
  and the run's minimum.
- the per-drone plots show ``PLOTTED_DRONES_LARGE`` drones: the leader (drone 0), the two drones
  of the closest approach, then the largest max ``|E| / rho``. Every drone's series are in the
  file all the same.

:func:`RecordingPlan.describe` puts the rule, with its numbers, in ``/run/status``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ppfc_mj.sim.neighbours import ALL_PAIRS_MAX_DRONES, WATCHED_PER_DRONE
from ppfc_mj.sim.result import RunResult

__all__ = [
    "TIMELINE",
    "NEAR_FACTOR",
    "FULL_PAIRS_MAX_DRONES",
    "PLOTTED_DRONES_LARGE",
    "NEAREST_PATH",
    "RecordingPlan",
    "plan_recording",
    "default_blueprint",
    "drone_path",
    "pair_path",
]

TIMELINE = "sim_time"
NEAR_FACTOR = 1.5  # a safety sphere turns orange below NEAR_FACTOR * safety distance
FULL_PAIRS_MAX_DRONES = ALL_PAIRS_MAX_DRONES  # up to this many: every pair, every drone plotted
PLOTTED_DRONES_LARGE = 8  # larger formations: drones with per-drone plots in the blueprint
NEAREST_PATH = "/distance/nearest"
EYE_DIRECTION = np.array([0.5, -0.7, 0.85])  # from the target towards the camera
EYE_TARGET_OFFSET = np.array([0.2, 0.2, 0.1])  # m, from the formation centre
EYE_DISTANCE_M = 1.3  # camera distance: this plus EYE_DISTANCE_PER_M x formation radius
EYE_DISTANCE_PER_M = 2.2
TRAIL_S = 3.0  # seconds of trail in the 3D view
LOOKAHEAD_S = 3.0  # seconds of reference path ahead of the cursor


def drone_path(i: int) -> str:
    return f"/world/drone{i}"


def pair_path(i: int, j: int) -> str:
    return f"/distance/drone{i}-drone{j}"


@dataclass(frozen=True)
class RecordingPlan:
    """Which pairs and drones the recording and its blueprint show (see the module docstring)."""

    n_drones: int
    n_pairs: int  # every pair of the formation
    pairs: np.ndarray  # (P, 2) the logged drone pairs i < j, ascending
    distances: np.ndarray  # (T, P) their distances at the log rate
    nearest: np.ndarray  # (T, n) nearest-neighbour distance (NaN: none within the cutoff)
    plotted: tuple[int, ...]  # drones with per-drone plots in the default blueprint

    @property
    def large(self) -> bool:
        return self.n_drones > FULL_PAIRS_MAX_DRONES

    def describe(self) -> list[str]:
        """Markdown lines for ``/run/status``: what the recording holds of a large formation."""
        if not self.large:
            return []
        shown = ", ".join(f"drone{i}" for i in self.plotted)
        return [
            f"- recording: {len(self.pairs)} of {self.n_pairs} drone pairs under "
            f"`/distance/drone{{i}}-drone{{j}}` (a large formation, more than "
            f"{FULL_PAIRS_MAX_DRONES} drones): each drone's {WATCHED_PER_DRONE} nearest drones "
            f"at t = 0 and each drone's closest approach over the run; `{NEAREST_PATH}` has "
            f"every drone's nearest-neighbour distance",
            f"- per-drone plots show {shown} (the leader, the closest pair, then the largest "
            f"max |E|/rho); every drone's series are recorded",
        ]


def plan_recording(result: RunResult, summary: dict[str, Any]) -> RecordingPlan:
    """The pairs to log and the drones to plot for ``result`` (the rule: module docstring)."""
    n = result.n_drones
    n_pairs, watched = n * (n - 1) // 2, np.asarray(result.pairs, dtype=np.int64).reshape(-1, 2)
    nearest = np.where(np.isfinite(result.nearest), result.nearest, np.nan)
    if n <= FULL_PAIRS_MAX_DRONES:  # the watched pairs are every pair
        return RecordingPlan(n, n_pairs, watched, result.pair_distance, nearest, tuple(range(n)))
    partner = np.asarray(result.drone_min_partner, dtype=np.int64)
    own = np.flatnonzero(partner >= 0)
    closest = np.stack([np.minimum(own, partner[own]), np.maximum(own, partner[own])], axis=1)
    pairs = np.unique(np.concatenate([watched, closest]), axis=0)
    plotted = _plotted(result, summary)
    return RecordingPlan(n, n_pairs, pairs, result.distances(pairs), nearest, plotted)


def _plotted(result: RunResult, summary: dict[str, Any]) -> tuple[int, ...]:
    """The leader, the closest pair's drones, then the largest max |E|/rho: the first few."""
    order = [0, *(summary.get("min_distance_pair") or ())]
    iota = np.abs(np.asarray(result.iota, dtype=float))
    worst = np.nan_to_num(iota.max(axis=(0, 2)), nan=np.inf) if iota.size else np.zeros(0)
    order += np.argsort(-worst, kind="stable").tolist()
    chosen: list[int] = []
    for i in order:
        if 0 <= int(i) < result.n_drones and int(i) not in chosen:
            chosen.append(int(i))
    return tuple(sorted(chosen[:PLOTTED_DRONES_LARGE]))


# --- blueprint ---------------------------------------------------------------------------------


def _per_drone(drones: tuple[int, ...], name: str, make) -> rrb.Grid:
    cols = 2 if len(drones) > 1 else 1
    return rrb.Grid(*(make(i) for i in drones), grid_columns=cols, name=name)


_LEGENDS: dict[bool, rrb.PlotLegend] = {}


def _plot(origin: str, name: str, legend: bool = False, **kw: Any) -> rrb.TimeSeriesView:
    if legend not in _LEGENDS:  # built once: the same property object serves every view
        _LEGENDS[legend] = rrb.PlotLegend(visible=legend, corner=rrb.Corner2D.RightTop)
    return rrb.TimeSeriesView(origin=origin, name=name, plot_legend=_LEGENDS[legend], **kw)


def _eye(result: RunResult) -> rrb.EyeControls3D:
    """Orbit camera on the formation at the end of the run, from the side and above."""
    kw: dict[str, Any] = {}
    last = np.asarray(result.position[-1], dtype=float) if len(result.t) else None
    if last is not None and np.all(np.isfinite(last)):
        centre = last.mean(axis=0)
        radius = float(np.linalg.norm(last - centre, axis=1).max())
        direction = EYE_DIRECTION / np.linalg.norm(EYE_DIRECTION)
        target = centre + EYE_TARGET_OFFSET
        position = target + (EYE_DISTANCE_M + EYE_DISTANCE_PER_M * radius) * direction
        kw = {"look_target": target, "position": position, "eye_up": (0.0, 0.0, 1.0)}
    return rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, tracking_entity=drone_path(0), **kw)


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


def _distance_view(result: RunResult, summary: dict[str, Any], plan: RecordingPlan):
    d_min = summary.get("min_distance_m")
    title = "inter-drone distance"
    if plan.large:
        title = "nearest-neighbour distance per drone"
    if d_min is not None:
        title += f" (minimum {d_min:.3f} m, safety {result.scenario.safety.distance:g} m)"
    if plan.large:
        values = plan.nearest
        kw: dict[str, Any] = {
            "contents": [NEAREST_PATH, "/distance/safety", "/distance/minimum"],
            "legend": False,
        }
    else:
        values = plan.distances
        kw = {"legend": True}
    top = np.nanmax(values[np.isfinite(values)]) if np.isfinite(values).any() else np.nan
    axis = rrb.ScalarAxis(range=(0.0, 1.1 * float(top))) if np.isfinite(top) else None
    return _plot("/distance", title, axis_y=axis, **kw)


def default_blueprint(
    result: RunResult, summary: dict[str, Any] | None = None, plan: RecordingPlan | None = None
) -> rrb.Blueprint:
    """The first look: 3D formation and verdict left; funnels, distances, estimates right."""
    summary = result.summary if summary is None else summary
    plan = plan_recording(result, summary) if plan is None else plan
    n, drones = result.n_drones, plan.plotted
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
    overrides: dict[str, Any] = {f"/world/trails/drone{i}": trail for i in range(n)}
    overrides["/world/reference"] = ahead
    world = rrb.Spatial3DView(
        origin="/world",
        name=f"formation (spheres of diameter d: red, a neighbour < d; orange < {NEAR_FACTOR:g} d)",
        overrides=overrides,
        line_grid=rrb.LineGrid3D(visible=True, spacing=1.0),
        eye_controls=_eye(result),
    )
    text = rrb.Tabs(
        rrb.TextDocumentView(origin="/run/status", name="verdict"),
        rrb.TextLogView(origin="/run/events", name="events"),
        rrb.TextDocumentView(origin="/run/summary", name="summary"),
        rrb.TextDocumentView(origin="/run/scenario", name="scenario"),
        active_tab=0,
    )
    funnels = _per_drone(
        drones, "funnels", lambda i: _plot(f"/funnel/drone{i}", f"drone{i}: E in ±rho")
    )

    def observer(part: str):
        columns = list(drones)
        hat, true = getattr(result, f"d_hat_{part}"), getattr(result, f"d_true_{part}")
        both = np.concatenate([hat[:, columns], true[:, columns]])  # (2T, k, 3)
        ranges = _ranges(np.moveaxis(both, 1, 0).reshape(len(drones), -1))

        def make(a: int) -> rrb.TimeSeriesView:
            i, rng = drones[a], ranges[a]
            axis = rrb.ScalarAxis(range=rng) if rng else None
            return _plot(
                f"/observer/drone{i}/{part}", f"drone{i}: D_hat vs D ({part})", axis_y=axis
            )

        return _per_drone(tuple(range(len(drones))), f"observer ({part})", make)

    details = rrb.Tabs(
        observer("position"),
        observer("attitude"),
        _per_drone(
            drones, "networks", lambda i: _plot(f"/network/drone{i}", f"drone{i}: networks")
        ),
        _per_drone(
            drones, "attitude", lambda i: _plot(f"/attitude/drone{i}", f"drone{i}: attitude")
        ),
        _per_drone(
            drones, "rotors", lambda i: _plot(f"/rotors/drone{i}", f"drone{i}: rotor thrusts")
        ),
        _plot("/u1", "U1", legend=not plan.large),
        _per_drone(
            drones, "eps", lambda i: _plot(f"/transformed_error/drone{i}", f"drone{i}: eps")
        ),
        active_tab=0,
    )
    layout = rrb.Horizontal(
        rrb.Vertical(world, text, row_shares=[3, 1]),
        rrb.Vertical(funnels, _distance_view(result, summary, plan), details, row_shares=[4, 3, 3]),
        column_shares=[5, 6],
    )
    return rrb.Blueprint(
        layout,
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline=TIMELINE),
        auto_views=False,
    )
