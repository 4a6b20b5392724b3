"""The comparison's table (text and markdown) and its files: JSON, CSV, the recording."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from ppfc_mj.compare.columns import COLUMNS, SUMMARY_KEYS, Column

if TYPE_CHECKING:
    from ppfc_mj.compare.runs import Comparison

__all__ = [
    "format_table",
    "table_markdown",
    "write_outputs",
]


def _cell(row: dict[str, Any], column: Column) -> str:
    if column.key == "closest_pair":
        pair, when = row.get("min_distance_pair"), row.get("min_distance_time_s")
        return f"d{pair[0]}-d{pair[1]} at {when:.3f} s" if pair and when is not None else "n/a"
    value = row.get(column.key)
    if value is None:
        return "n/a"
    return format(value, column.fmt) if column.fmt else str(value)


def _cells(comparison: Comparison) -> tuple[list[str], list[str], list[list[str]]]:
    labels = ["controller", *(c.label for c in COLUMNS)]
    units = ["", *(c.unit for c in COLUMNS)]
    body = [[r.label, *(_cell(r.row or {}, c) for c in COLUMNS)] for r in comparison.finished]
    return labels, units, body


def _heading(comparison: Comparison) -> str:
    s, chosen = comparison.scenario, comparison.filter
    filtered = {None: "", "both": "; each controller without and with the safety filter (KIND+cbf)"}
    return (
        f"compare {s.name} (seed {s.seed}, {s.duration:g} s, {s.n_drones} drones, safety "
        f"distance {s.safety.distance:g} m; every controller with on_breach: continue"
        f"{filtered.get(chosen, f'; safety_filter.kind={chosen} for every controller')})"
    )


def _not_completed(comparison: Comparison) -> list[str]:
    """A line for each run that did not complete: why, and how much of the scenario its row
    covers."""
    lines = []
    for run in comparison.runs:
        if run.status == "completed":
            continue
        line = f"{run.label}: {run.status}" + (f": {run.reason}" if run.reason else "")
        if run.row is not None and run.summary is not None:
            flown, of = run.summary.get("simulated_s") or 0.0, run.summary.get("duration_s")
            line += f" (its row covers the {flown:.2f} s of {of:g} s it flew)"
        lines.append(line)
    return lines


def format_table(comparison: Comparison) -> str:
    """The table as text: a heading, column names, units, one row per finished controller,
    then a line for each run that did not complete."""
    labels, units, body = _cells(comparison)
    rows = [labels, units, *body]
    widths = [max(len(r[c]) for r in rows) for c in range(len(labels))]

    def line(cells: list[str]) -> str:
        return "  ".join(
            v.ljust(w) if c == 0 or c == len(cells) - 1 else v.rjust(w)
            for c, (v, w) in enumerate(zip(cells, widths, strict=True))
        ).rstrip()

    out = [_heading(comparison), line(labels), line(units), "  ".join("-" * w for w in widths)]
    out += [line(r) for r in body]
    out += [f"  {line}" for line in _not_completed(comparison)]
    out += [f"  note: {n}" for n in comparison.notes]
    return "\n".join(out)


def _transposed(comparison: Comparison) -> str:
    """The table turned: one line per column, one value per controller (narrow enough for the
    viewer's text panel)."""
    labels, units, body = _cells(comparison)
    rows = [["", *(r[0] for r in body)]]
    rows += [
        [f"{label} ({unit})" if unit else label, *(r[c] for r in body)]
        for c, (label, unit) in enumerate(zip(labels, units, strict=True))
        if c > 0
    ]
    widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
    return "\n".join(
        "  ".join(v.ljust(w) if c == 0 else v.rjust(w) for c, (v, w) in
                  enumerate(zip(r, widths, strict=True))).rstrip()
        for r in rows
    )  # fmt: skip


def table_markdown(comparison: Comparison) -> str:
    """The recording's ``/compare/table``: the table turned (one line per metric) in a code
    block (the viewer's markdown has no tables), and how to read the views."""
    extra = [*_not_completed(comparison), *(f"note: {n}" for n in comparison.notes)]
    return "\n".join([
        f"**{_heading(comparison)}**", "", "```", _transposed(comparison), *extra, "```", "",
        "- one colour per controller in every view; the red lines are the safety distance and "
        "the funnel edge |E|/rho = 1",
        "- minimum distance: each drone's nearest neighbour, the smallest over the drones, at "
        "the logging rate; the diamond is the closest approach over every physics step (the "
        "table's min dist)",
        "- max |E|/rho is a diagnostic for a controller that does not use the funnel; a breach "
        "(>= 1) is counted, not a stop (on_breach: continue)",
    ])  # fmt: skip


def write_outputs(
    comparison: Comparison, out: Path, *, record: bool = True, keep_runs: bool = False
) -> list[Path]:
    """Write ``compare.json``, ``compare.csv``, ``compare.rrd`` (unless ``record`` is false)
    and, with ``keep_runs``, each controller's ``<kind>/summary.json`` into ``out``. Each file
    is written under a temporary name and renamed once complete. Returns what was written."""
    import csv
    import io

    from ppfc_mj.outputs import write_json_atomic, write_text_atomic
    from ppfc_mj.record.compare import controller_path, write_comparison

    out = Path(out)
    written = []
    data = comparison.to_json()
    write_json_atomic(out / "compare.json", data)
    written.append(out / "compare.json")
    buffer = io.StringIO()
    fields = ["controller", *SUMMARY_KEYS, "peak_rotor_command_n", "verdict", "backend"]
    writer = csv.DictWriter(buffer, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    for row in data["rows"]:
        pair = row.get("min_distance_pair")
        writer.writerow({**row, "min_distance_pair": f"{pair[0]}-{pair[1]}" if pair else None})
    write_text_atomic(out / "compare.csv", buffer.getvalue())
    written.append(out / "compare.csv")
    if keep_runs:
        for run in comparison.runs:
            if run.summary is not None:
                folder = out / controller_path(run.label).rpartition("/")[2]
                folder.mkdir(exist_ok=True)
                write_json_atomic(folder / "summary.json", run.summary)
                written.append(folder / "summary.json")
    if record:
        traces = [r.trace for r in comparison.finished if r.trace is not None]
        s = comparison.scenario
        title = f"compare {s.name} (seed {s.seed}): {', '.join(t.kind for t in traces)}"
        write_comparison(out / "compare.rrd", traces, title=title,
                         table_markdown=table_markdown(comparison),
                         safety_distance=s.safety.distance)  # fmt: skip
        written.append(out / "compare.rrd")
    return written
