"""Colours, line styles and the column groups the recording's parts add to."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr

from ppfc_mj.record.columns import ColumnSet, flat, per_row, rgba, strings

AXES = ("x", "y", "z")
EULER = ("roll", "pitch", "yaw")
AXIS_COLORS = ((214, 39, 40), (44, 160, 44), (31, 119, 180))
ROTOR_COLORS = (*AXIS_COLORS, (255, 127, 14))
DRONE_COLORS = (
    (31, 119, 180),
    (148, 103, 189),
    (23, 190, 207),
    (227, 119, 194),
    (140, 86, 75),
    (188, 189, 34),
    (127, 127, 127),
    (57, 59, 121),
)
PAIR_COLORS = (  # the distance view's closest pairs, closest first (no red: the safety line)
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (148, 103, 189),
    (23, 190, 207),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
)
OTHER_PAIR_COLOR = (170, 170, 170)  # pairs the distance view does not show
SAFE_COLOR = (46, 204, 113, 110)  # faint: nothing to see
NEAR_COLOR = (243, 156, 18, 255)
UNSAFE_COLOR = (231, 30, 30, 255)
MARGIN_COLORS = (SAFE_COLOR, NEAR_COLOR, UNSAFE_COLOR)
MARGIN_LINE_UI = (0.6, 1.5, 2.5)  # sphere line radii, UI points
FILL = rr.components.FillMode
MARGIN_FILLS = (FILL.MajorWireframe, *[FILL.TransparentFillMajorWireframe] * 2)
FUNNEL_COLOR = (90, 90, 90)
SAFETY_LINE_COLOR = (231, 30, 30)
REFERENCE_COLOR = (150, 150, 150)
LABEL_COLOR = (30, 30, 30)  # drone numbers in the 3D view: dark text reads on any sphere colour
ROTOR_ANGLES_DEG = (45.0, 135.0, 225.0, 315.0)  # the platform's X layout
CIRCLE = np.linspace(0.0, 2.0 * np.pi, 25)
SCALARS = rr.Scalars.descriptor_scalars()
LINES = rr.SeriesLines
Style = list[tuple[Any, pa.Array]]  # (descriptor, one-row column): a static style, shareable


def drone_color(i: int) -> tuple[int, int, int]:
    return DRONE_COLORS[i % len(DRONE_COLORS)]


def light(color: Sequence[int], f: float = 0.55) -> tuple[int, int, int]:
    """``color`` blended towards white by ``f``."""
    return tuple(int(round(c + (255 - c) * f)) for c in color)  # type: ignore[return-value]


def dark(color: Sequence[int], f: float = 0.45) -> tuple[int, int, int]:
    """``color`` blended towards black by ``f``."""
    return tuple(int(round(c * (1.0 - f))) for c in color)  # type: ignore[return-value]


@dataclass
class Sets:
    """The columns of one send: static styling, the series on ``sim_time``, two-point lines."""

    static: ColumnSet
    series: ColumnSet
    ends: ColumnSet
    extra: list = field(default_factory=list)  # chunks on other indexes (events, minimum)

    def chunks(self) -> list:
        return [*self.static.chunks(), *self.series.chunks(), *self.ends.chunks(), *self.extra]


def line_style(names, colors, widths=None) -> Style:
    """A static ``SeriesLines`` style, built once and added to as many entities as share it."""
    names = [names] if isinstance(names, str) else list(names)
    colors = [colors] if isinstance(colors[0], int) else list(colors)
    style = [
        (LINES.descriptor_names(), per_row(strings(names), 1)),
        (LINES.descriptor_colors(), per_row(rgba(colors), 1)),
    ]
    if widths is not None:
        widths = [widths] if np.isscalar(widths) else list(widths)
        style.append((LINES.descriptor_widths(), per_row(flat(widths, np.float32), 1)))
    return style


def add_style(static: ColumnSet, path: str, style: Style) -> None:
    for descriptor, row in style:
        static.add(path, descriptor, row)


def add_scalars(cols: ColumnSet, path: str, values: np.ndarray) -> None:
    """``(rows,)`` or ``(rows, k)`` values: k series under one entity."""
    cols.add_instances(path, SCALARS, flat(values, np.float64))
