"""A sweep's pictures: ``sweep.png`` (matplotlib, Agg) and ``sweep.html`` (the rows as a table).

``sweep.png``: first the minimum-distance histogram of each controller with the safety distance
as a line, then one panel per ``vary`` key with each controller's safe fraction (Wilson 95 %
bars; dashed, open markers: the fraction that kept the separation, ``safe`` or ``breach``) against
it: numbers in up to eight bins of equal width, a ``jitter`` key against the size
of the displacement ``|value - base|``, a ``choice`` or ``grid`` key per value.

``sweep.html``: one self-contained page (no network): the aggregates, the picture and every row
(sortable by clicking a column's heading, verdicts in colour).
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import Any

import numpy as np

from ppfc_mj.sweep.aggregate import wilson
from ppfc_mj.sweep.runner import DECIDED
from ppfc_mj.sweep.spec import Sweep

__all__ = ["write_png", "write_html", "COLOURS"]

COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")
_VERDICT_COLOURS = {"safe": "#d9f2d9", "unsafe": "#f8d0d0", "breach": "#fbe7c6",
                    "diverged": "#e6d0f0", "error": "#dddddd", "timeout": "#dddddd"}  # fmt: skip


def _x_of(sweep: Sweep, key: str) -> tuple[dict[int, Any], list[str] | None, str]:
    """Per sample the x of ``key``'s panel; the category labels (None: numeric); the x label."""
    dist = sweep.config.vary[key]
    values = {i.sample: dict(i.values)[key] for i in sweep.items()}
    if dist.jitter is not None:
        base = np.asarray(_base(sweep, key), dtype=float)
        return ({k: float(np.linalg.norm(np.asarray(v) - base)) for k, v in values.items()},
                None, f"|{key} - base|")  # fmt: skip
    if dist.choice is not None or dist.grid is not None:
        labels = [json.dumps(v) for v in (dist.choice or dist.grid)]
        return {k: labels.index(json.dumps(v)) for k, v in values.items()}, labels, key
    return values, None, key


def _base(sweep: Sweep, key: str) -> Any:
    from ppfc_mj.scenario.load import key_steps

    node: Any = sweep.plan.base_data
    for step in key_steps(key, None):
        node = node[step]
    return node


def _fraction(
    rows: list[dict[str, Any]], good: tuple[str, ...]
) -> tuple[float, float, float] | None:
    """The fraction of decided rows whose verdict is in ``good``, less and plus its Wilson 95 %."""
    decided = [r for r in rows if r["verdict"] in DECIDED]
    k = sum(r["verdict"] in good for r in decided)
    interval = wilson(k, len(decided))
    if interval is None:
        return None
    p = k / len(decided)
    return p, p - interval[0], interval[1] - p


def write_png(sweep: Sweep, rows: list[dict[str, Any]], path: Path) -> Path:
    """``sweep.png`` (see the module docstring); written under a temporary name, then renamed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = list(sweep.config.vary)
    n = 1 + len(keys)
    cols = min(3, n)
    nrows = -(-n // cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(5.2 * cols, 3.6 * nrows), squeeze=False)
    flat = axes.ravel()
    _histogram(flat[0], sweep, rows)
    for ax, key in zip(flat[1:], keys, strict=False):
        _fraction_panel(ax, sweep, rows, key)
    for ax in flat[n:]:
        ax.set_visible(False)
    fig.suptitle(f"sweep {sweep.name}: {sweep.config.samples} samples, seed {sweep.config.seed}")
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
    return path


def _histogram(ax, sweep: Sweep, rows: list[dict[str, Any]]) -> None:
    d = [r["min_distance_m"] for r in rows if r["min_distance_m"] is not None]
    limit = sweep.plan.base_data.get("safety", {}).get("distance", 0.25)
    if d:
        bins = np.linspace(min(min(d), limit), max(d), 31)
        for c, colour in zip(sweep.controllers, COLOURS * 4, strict=False):
            mine = [r["min_distance_m"] for r in rows
                    if r["controller"] == c and r["min_distance_m"] is not None]  # fmt: skip
            ax.hist(mine, bins=bins, histtype="step", lw=1.6, color=colour, label=c)
    ax.axvline(limit, color="k", ls="--", lw=1, label=f"safety distance {limit:g} m")
    ax.set_xlabel("minimum inter-drone distance (m)")
    ax.set_ylabel("runs")
    ax.legend(fontsize=8)


def _fraction_panel(ax, sweep: Sweep, rows: list[dict[str, Any]], key: str) -> None:
    x_of, labels, xlabel = _x_of(sweep, key)
    width = 0.8 / max(1, len(sweep.controllers))
    for j, (c, colour) in enumerate(zip(sweep.controllers, COLOURS * 4, strict=False)):
        mine = [r for r in rows if r["controller"] == c]
        xs = np.array([x_of[r["sample"]] for r in mine], dtype=float)
        if labels is not None:
            groups = [(i, [r for r, x in zip(mine, xs, strict=True) if x == i])
                      for i in range(len(labels))]  # fmt: skip
            shift = (j - (len(sweep.controllers) - 1) / 2) * width
        else:
            if xs.size == 0:
                continue
            edges = np.linspace(xs.min(), xs.max(), min(8, max(1, len(set(xs)))) + 1)
            idx = np.clip(np.searchsorted(edges, xs, side="right") - 1, 0, len(edges) - 2)
            groups = [((edges[i] + edges[i + 1]) / 2,
                       [r for r, k in zip(mine, idx, strict=True) if k == i])
                      for i in range(len(edges) - 1)]  # fmt: skip
            shift = (j - (len(sweep.controllers) - 1) / 2) * (edges[1] - edges[0]) * 0.08
        for good, style, label in (("safe",), "o-", c), (("safe", "breach"), "s--", None):
            pts = [(x + shift, f) for x, g in groups if (f := _fraction(g, good)) is not None]
            if pts:
                ax.errorbar([p[0] for p in pts], [p[1][0] for p in pts],
                            yerr=[[p[1][1] for p in pts], [p[1][2] for p in pts]], fmt=style,
                            color=colour, ms=4, capsize=2, lw=1, label=label,
                            alpha=1.0 if label else 0.45,
                            mfc=colour if label else "none")  # fmt: skip
    if labels is None:
        ax.locator_params(axis="x", nbins=5)
    else:
        ax.set_xticks(range(len(labels)), [t if len(t) < 18 else t[:16] + ".." for t in labels],
                      fontsize=7, rotation=20)  # fmt: skip
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("safe fraction (dashed: separation kept)")
    ax.legend(fontsize=8)


_SORT_JS = """
document.querySelectorAll('th').forEach((th, col) => th.addEventListener('click', () => {
  const body = th.closest('table').tBodies[0];
  const rows = Array.from(body.rows);
  const dir = th.dataset.dir = th.dataset.dir === 'asc' ? 'desc' : 'asc';
  const val = r => { const t = r.cells[col].textContent; const n = parseFloat(t);
                     return isNaN(n) ? t : n; };
  rows.sort((a, b) => (val(a) > val(b) ? 1 : val(a) < val(b) ? -1 : 0) * (dir === 'asc' ? 1 : -1));
  rows.forEach(r => body.appendChild(r));
}));
"""


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def write_html(sweep: Sweep, rows: list[dict[str, Any]], report: dict[str, Any],
               path: Path) -> Path:  # fmt: skip
    """``sweep.html`` (see the module docstring), beside ``sweep.png`` (embedded)."""
    png = path.with_name("sweep.png")
    img = (f'<img alt="sweep.png" src="data:image/png;base64,'
           f'{base64.b64encode(png.read_bytes()).decode()}">' if png.exists() else "")  # fmt: skip
    columns = list(rows[0]) if rows else []
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "\n".join(
        f'<tr style="background:{_VERDICT_COLOURS.get(r["verdict"], "#fff")}">'
        + "".join(f"<td>{html.escape(_fmt(r[c]))}</td>" for c in columns) + "</tr>"
        for r in rows
    )  # fmt: skip
    stats = html.escape(json.dumps({k: report[k] for k in ("controllers", "paired")}, indent=1))
    page = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>sweep {html.escape(sweep.name)}</title>
<style>body{{font-family:sans-serif;margin:1em}} table{{border-collapse:collapse;font-size:12px}}
td,th{{border:1px solid #ccc;padding:2px 5px;white-space:nowrap}} th{{cursor:pointer;
background:#eee;position:sticky;top:0}} img{{max-width:100%}}</style></head><body>
<h1>sweep {html.escape(sweep.name)}</h1>
<p>{html.escape(str(sweep.file))}: {report["rows"]} of {report["expected_rows"]} rows,
status {html.escape(report["status"])}. {html.escape(report["note"])}</p>
{img}
<details><summary>aggregates (sweep.json)</summary><pre>{stats}</pre></details>
<table><thead><tr>{head}</tr></thead><tbody>
{body}
</tbody></table><script>{_SORT_JS}</script></body></html>
"""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(page, encoding="utf-8")
    tmp.replace(path)
    return path
