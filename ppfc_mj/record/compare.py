"""The recording of a comparison: several controllers' runs of one scenario in one ``.rrd``.

Every controller's part lives under its own subtree, one colour per controller, so that the
viewer overlays them and tells them apart::

    /controller/{c}/world/drones       the drones' positions (Points3D, one label: the kind)
    /controller/{c}/world/trail        the same points; the 3D view shows the last TRAIL_S seconds
    /controller/{c}/distance/minimum   min over drones of the nearest-neighbour distance, m
    /controller/{c}/distance/closest   the closest approach over every physics step (one point)
    /controller/{c}/funnel_ratio       max over drones and axes of |E| / rho
    /controller/{c}/position_error     max over drones of |X - X_d|, m
    /slots                             the formation slots X_Ld + h_i (the same for every run)
    /safety/distance, /safety/funnel   the safety distance d and |E|/rho = 1, as lines
    /compare/table                     the comparison table (markdown)

``{c}`` is the row's label (the controller kind, ``KIND+cbf`` for ``--filter both``'s filtered
run) with ``:`` written ``.`` and ``+`` written ``_`` (an entity path has neither):
``my_controller.FormationPD``. All on the ``sim_time`` timeline of the run recordings. The
default blueprint: the 3D view of every formation and the table on the left; the minimum
distance of every controller with the safety line, the funnel ratio with its edge and the
position error, each one time-series view overlaying every controller, on the right.
"""

from __future__ import annotations

import hashlib
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ppfc_mj.record.columns import ColumnSet, flat, rgba, strings, ui_radii, vectors
from ppfc_mj.record.layout import TIMELINE
from ppfc_mj.record.writer import save_rrd
from ppfc_mj.sim.result import RunResult

__all__ = [
    "ControllerTrace",
    "write_comparison",
    "controller_path",
    "CONTROLLER_COLORS",
    "comparison_blueprint",
]

CONTROLLER_COLORS = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
)
"""One colour per controller, in the order compared (red is the safety lines')."""
SAFETY_COLOR = (231, 30, 30)
SLOT_COLOR = (170, 170, 170)
TRAIL_S = 3.0  # seconds of trail in the 3D view
SCALARS = rr.Scalars.descriptor_scalars()


def controller_path(kind: str) -> str:
    """``/controller/{kind}`` with ``:`` as ``.`` and ``+`` as ``_`` (``my_controller:FormationPD``
    -> ``/controller/my_controller.FormationPD``, ``ppfc+cbf`` -> ``/controller/ppfc_cbf``)."""
    return "/controller/" + kind.replace(":", ".").replace("+", "_")


def _color(k: int) -> tuple[int, int, int]:
    return CONTROLLER_COLORS[k % len(CONTROLLER_COLORS)]


@dataclass(frozen=True)
class ControllerTrace:
    """What the comparison recording shows of one controller's run (a few arrays: the full
    result need not be kept).

    Attributes:
        kind: ``controller.kind``; summary: the run's summary.
        t: ``(T,)`` s; position, slots: ``(T, n, 3)`` m.
        nearest_min: ``(T,)`` m, min over drones of the nearest-neighbour distance (NaN: none
            within the cutoff); funnel_ratio: ``(T,)`` max ``|E| / rho``; position_error:
            ``(T,)`` m, max over drones of ``|X - X_d|``.
    """

    kind: str
    summary: dict[str, Any]
    t: np.ndarray
    position: np.ndarray
    slots: np.ndarray
    nearest_min: np.ndarray
    funnel_ratio: np.ndarray
    position_error: np.ndarray

    @classmethod
    def from_result(cls, result: RunResult, summary: dict[str, Any] | None = None):
        """The trace of ``result`` (its ``summary`` unless given)."""
        summary = result.summary if summary is None else summary
        t = np.asarray(result.t, dtype=float)
        nearest = np.where(np.isfinite(result.nearest), result.nearest, np.nan)
        iota = np.abs(np.asarray(result.iota, dtype=float)).reshape(len(t), -1)
        error = np.linalg.norm(result.position_error, axis=2)
        return cls(
            kind=result.spec.controller_kind,
            summary=summary,
            t=t,
            position=np.asarray(result.position, dtype=float),
            slots=np.asarray(result.desired_position, dtype=float),
            nearest_min=_nanreduce(np.nanmin, nearest),
            funnel_ratio=_nanreduce(np.nanmax, iota),
            position_error=_nanreduce(np.nanmax, error),
        )


def _nanreduce(fn, values: np.ndarray) -> np.ndarray:
    """``fn`` over axis 1, NaN (not a warning) for a row without a finite value."""
    out = np.full(values.shape[0], np.nan)
    ok = np.isfinite(values).any(axis=1) if values.size else np.zeros(values.shape[0], bool)
    if ok.any():
        out[ok] = fn(values[ok], axis=1)
    return out


def write_comparison(
    path: Path,
    traces: Sequence[ControllerTrace],
    *,
    title: str,
    table_markdown: str,
    safety_distance: float,
) -> Path:
    """Write the comparison recording (entity tree: module docstring) to ``path``.

    Written to ``path.name + ".tmp"`` and renamed over ``path`` once complete (an error or
    Ctrl-C part-way leaves no file under the final name).
    """
    key = hashlib.sha256(f"{title}/{[t.kind for t in traces]}".encode()).hexdigest()[:16]
    rid = uuid.uuid5(uuid.NAMESPACE_URL, f"ppfc-mj/compare/{key}")
    blueprint = comparison_blueprint(traces, safety_distance)
    return save_rrd(
        path, rid, blueprint, title,
        lambda rec: rec.send_chunks(_chunks(traces, table_markdown, safety_distance)),
    )  # fmt: skip


def _chunks(traces: Sequence[ControllerTrace], table: str, d: float) -> list:
    static = ColumnSet(TIMELINE)
    static.add_archetype("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP)
    static.add_archetype("/compare/table", rr.TextDocument(table, media_type="text/markdown"))
    chunks: list = []
    for k, trace in enumerate(traces):
        chunks += _log_controller(static, trace, _color(k))
    if traces:
        longest = max(traces, key=lambda trace: trace.t.size)  # the slots are every run's
        slots = ColumnSet(TIMELINE, longest.t)
        static.add_instances("/slots", rr.Points3D.descriptor_radii(), ui_radii([3.0]))
        static.add_instances("/slots", rr.Points3D.descriptor_colors(), rgba([SLOT_COLOR]))
        slots.add_instances("/slots", rr.Points3D.descriptor_positions(), vectors(longest.slots))
        chunks += slots.chunks()
        end = float(longest.t[-1]) if longest.t.size else 0.0
        ends = ColumnSet(TIMELINE, np.array([0.0, end]))
        for entity, value, name in (
            ("/safety/distance", d, f"safety distance {d:g} m"),
            ("/safety/funnel", 1.0, "funnel edge |E|/rho = 1"),
        ):
            static.add_archetype(
                entity, rr.SeriesLines(names=name, colors=SAFETY_COLOR, widths=2.5)
            )
            ends.add_instances(entity, SCALARS, flat([value, value], np.float64))
        chunks += ends.chunks()
    return [*static.chunks(), *chunks]


def _log_controller(static: ColumnSet, trace: ControllerTrace, color: tuple[int, int, int]):
    """One controller's subtree; the static styling goes into ``static``, the rest is returned."""
    base, kind = controller_path(trace.kind), trace.kind
    series = ColumnSet(TIMELINE, trace.t)
    points = rr.Points3D
    drones, trail = f"{base}/world/drones", f"{base}/world/trail"
    static.add_instances(drones, points.descriptor_radii(), ui_radii([6.0]))
    static.add_instances(drones, points.descriptor_colors(), rgba([color]))
    static.add_instances(drones, points.descriptor_labels(), strings([kind]))  # one: at the centre
    static.add_instances(drones, points.descriptor_show_labels(), flat([True], np.bool_))
    static.add_instances(trail, points.descriptor_radii(), ui_radii([1.5]))
    static.add_instances(trail, points.descriptor_colors(), rgba([(*color, 150)]))
    position = vectors(trace.position)
    series.add_instances(drones, points.descriptor_positions(), position)
    series.add_instances(trail, points.descriptor_positions(), position)
    for entity, values, width in (
        (f"{base}/distance/minimum", trace.nearest_min, 2.0),
        (f"{base}/funnel_ratio", trace.funnel_ratio, 2.0),
        (f"{base}/position_error", trace.position_error, 2.0),
    ):
        static.add_archetype(entity, rr.SeriesLines(names=kind, colors=color, widths=width))
        series.add_instances(entity, SCALARS, flat(values, np.float64))
    chunks = series.chunks()
    d_min, t_min = trace.summary.get("min_distance_m"), trace.summary.get("min_distance_time_s")
    if d_min is not None and t_min is not None:
        closest = f"{base}/distance/closest"
        name = f"{kind}: minimum {d_min:.3f} m at t = {t_min:.2f} s"
        marker = rr.SeriesPoints(names=name, colors=color, markers="diamond", marker_sizes=6.0)
        static.add_archetype(closest, marker)
        at = ColumnSet(TIMELINE, np.array([t_min], dtype=float))
        at.add_instances(closest, SCALARS, flat([d_min], np.float64))
        chunks += at.chunks()
    return chunks


def comparison_blueprint(traces: Sequence[ControllerTrace], safety_distance: float):
    """The default layout (module docstring)."""
    bases = [controller_path(t.kind) for t in traces]
    trail = rrb.VisibleTimeRanges(
        timeline=TIMELINE,
        start=rr.TimeRangeBoundary.cursor_relative(seconds=-TRAIL_S),
        end=rr.TimeRangeBoundary.cursor_relative(seconds=0.0),
    )
    world = rrb.Spatial3DView(
        origin="/",
        contents=[*(f"{b}/world/**" for b in bases), "/slots"],
        name="formations, one colour per controller (grey: the slots)",
        overrides={f"{b}/world/trail": trail for b in bases},
        line_grid=rrb.LineGrid3D(visible=True, spacing=1.0),
    )
    legend = rrb.PlotLegend(visible=True, corner=rrb.Corner2D.RightTop)

    def plot(name: str, leaf: str, line: str | None = None) -> rrb.TimeSeriesView:
        contents = [f"{b}/{leaf}" for b in bases] + ([line] if line else [])
        return rrb.TimeSeriesView(origin="/", contents=contents, name=name, plot_legend=legend)

    distance = plot(
        f"minimum distance per controller (nearest neighbour, min over drones; safety "
        f"{safety_distance:g} m)",
        "distance/**",
        "/safety/distance",
    )
    layout = rrb.Horizontal(
        rrb.Vertical(
            world, rrb.TextDocumentView(origin="/compare/table", name="table"), row_shares=[3, 2]
        ),
        rrb.Vertical(
            distance,
            plot(
                "max |E|/rho per controller (1: the funnel edge)", "funnel_ratio", "/safety/funnel"
            ),
            plot("max position error |X - X_d| per controller, m", "position_error"),
        ),
        column_shares=[1, 1],
    )
    return rrb.Blueprint(
        layout,
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline=TIMELINE),
        auto_views=False,
    )
