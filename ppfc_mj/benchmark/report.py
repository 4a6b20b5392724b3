"""What a benchmark's rows say, and where they go: ``benchmark.json``, ``runs.parquet``,
``leaderboard.md``, ``leaderboard.html`` and ``leaderboard.png``.

Per task, filter mode and controller (docs/benchmark.md, "What the tables say"):

- safe fraction with its Wilson 95 % interval (:func:`ppfc_mj.sweep.aggregate.wilson`; a row is
  safe when no contact, no pair at or below the safety distance, no obstacle contact or
  clearance at or below its limit and no funnel breach; error and timeout rows are not decided);
- the minimum distance's smallest value, 5 % quantile and median over the rows;
- funnel breaches: the rows with one (``breach`` or ``unsafe`` rows that also breached);
- contacts: drone-drone plus drone-obstacle contacts summed over the rows;
- steady RMS error: the median over the rows of ``rms_position_steady_m``;
- effort: the median over the rows of the mean collective thrust per drone (N);
- the filter's intervention rate (the mean over the rows of the fraction of drone steps it
  acted) and its infeasible steps (logged drone steps without a solution within the thrust
  limits, summed).

Overall score of a controller and filter mode: the mean over *every* task of the suite of its
safe fraction, each task weighing the same (1 / number of tasks); a task the filter refuses, or
not flown, counts 0. Ties are listed in the order of ``--controllers``. No other weight.
"""

from __future__ import annotations

import base64
import html
import json
import os
import platform
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ppfc_mj.benchmark.run import Options, TaskRun
from ppfc_mj.benchmark.suite import Suite
from ppfc_mj.sweep.aggregate import wilson
from ppfc_mj.sweep.runner import DECIDED, HEAD, METRICS

__all__ = ["task_stats", "overall", "report", "write_outputs", "format_leaderboard", "cpu"]

_TYPES = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "string": pa.string()}
_VERDICT_COLOURS = {"safe": "#2ca02c", "unsafe": "#d62728", "breach": "#ff7f0e",
                    "diverged": "#9467bd", "error": "#7f7f7f", "timeout": "#7f7f7f"}  # fmt: skip


def cpu() -> dict[str, Any]:
    """The machine: CPU model, logical cores, platform."""
    model = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"model": model, "cores": os.cpu_count(), "platform": platform.platform()}


def _median(xs: list[Any]) -> float | None:
    vals = [float(x) for x in xs if x is not None and np.isfinite(x)]
    return float(np.median(vals)) if vals else None


def task_stats(run: TaskRun, controller: str) -> dict[str, Any]:
    """The row of one controller in one task run (see the module docstring)."""
    if run.status == "refused":
        return {"status": "refused", "reason": run.reason}
    rows = [r for r in run.rows if r["controller"] == controller]
    agg = run.aggregates.get("controllers", {}).get(controller, {})
    decided = [r for r in rows if r["verdict"] in DECIDED]
    safe = sum(r["verdict"] == "safe" for r in decided)
    ci = wilson(safe, len(decided))
    acted = [r["filter_acted_fraction"] for r in rows if r["filter_acted_fraction"] is not None]
    return {
        "status": run.status, "runs": len(rows), "decided": len(decided),
        "counts": agg.get("counts", {}),
        "safe_fraction": safe / len(decided) if decided else None,
        "wilson95": list(ci) if ci else None,
        "min_distance_m": agg.get("min_distance_m", {}),
        "funnel_breach_rows": sum(bool(r["funnel_breaches"]) for r in rows),
        "contacts": sum((r["collisions"] or 0) + (r["obstacle_contacts"] or 0) for r in rows),
        "rms_position_steady_m": _median([r["rms_position_steady_m"] for r in rows]),
        "effort_thrust_n": _median([r["mean_thrust_n"] for r in rows]),
        "filter_acted_fraction": float(np.mean(acted)) if acted else None,
        "filter_infeasible_steps": sum(r["filter_fallbacks"] or 0 for r in rows)
        if acted else None,
        "worst": agg.get("worst"),
    }  # fmt: skip


def overall(suite: Suite, runs: list[TaskRun], opts: Options) -> list[dict[str, Any]]:
    """The overall table, best score first (see the module docstring for the rule)."""
    n = len(suite.config.tasks)
    table = []
    for filt in dict.fromkeys(r.filter for r in runs):
        for c in opts.controllers:
            fractions, lows, refused = [], [], 0
            for run in (r for r in runs if r.filter == filt):
                s = task_stats(run, c)
                refused += s["status"] == "refused"
                fractions.append(s.get("safe_fraction") or 0.0)
                lows.append((s.get("wilson95") or [0.0])[0])
            table.append({"controller": c, "filter": filt, "tasks": n, "refused": refused,
                          "score": sum(fractions) / n,
                          "wilson_low_mean": sum(lows) / n})  # fmt: skip
    order = {c: k for k, c in enumerate(opts.controllers)}
    return sorted(table, key=lambda r: (-r["score"], r["filter"], order[r["controller"]]))


def report(suite: Suite, runs: list[TaskRun], opts: Options, status: str,
           wall_s: float) -> dict[str, Any]:  # fmt: skip
    """``benchmark.json``'s content."""
    from ppfc_mj.provenance import VERSION, machine, versions

    tasks: dict[str, Any] = {}
    for tid, task in suite.config.tasks.items():
        entry = {"title": task.title, "tests": task.tests, "why": task.why, "base": task.base,
                 "seed": task.seed, "filters": {}}  # fmt: skip
        for run in (r for r in runs if r.task == tid):
            samples = run.sweep.config.samples if run.sweep else 0
            entry["filters"][run.filter] = {
                "status": run.status, "reason": run.reason, "samples": samples,
                "folder": str(run.folder), "wall_s": round(run.wall_s, 3),
                "resumed_rows": run.skipped,
                "controllers": {c: task_stats(run, c) for c in opts.controllers},
            }  # fmt: skip
        tasks[tid] = entry
    return {
        "suite": suite.name, "version": suite.version, "digest": suite.digest,
        "suite_file": str(suite.file), "status": status, "quick": opts.quick,
        "modified": opts.modified, "controllers": list(opts.controllers),
        "filters": sorted({r.filter for r in runs}), "tuned": str(opts.tuned or ""),
        "executor": opts.executor, "wall_s": round(wall_s, 3),
        "ppfc_mj_version": VERSION, "versions": versions(), "cpu": cpu(), "machine": machine(),
        "score_rule": "mean over every task of the safe fraction, each task 1/N; a refused or "
                      "unflown task counts 0",
        "overall": overall(suite, runs, opts), "tasks": tasks,
    }  # fmt: skip


def _runs_table(runs: list[TaskRun]) -> pa.Table:
    fields = [pa.field("task", pa.string()), pa.field("filter", pa.string()),
              pa.field("sample", pa.int64()), pa.field("controller", pa.string()),
              pa.field("seed", pa.int64()), pa.field("values", pa.string())]  # fmt: skip
    fields += [pa.field(name, _TYPES[kind]) for name, kind in (*HEAD, *METRICS)]
    schema = pa.schema(fields)
    records = []
    for run in runs:
        for r in run.rows:
            values = {k[5:]: v for k, v in r.items() if k.startswith("vary.")}
            records.append({**{f.name: r.get(f.name) for f in fields[2:]}, "task": run.task,
                            "filter": run.filter, "values": json.dumps(values)})  # fmt: skip
    return pa.Table.from_pylist(records, schema=schema)


def _fmt(x: float | None, spec: str = ".3f") -> str:
    return "n/a" if x is None else format(x, spec)


def _task_lines(suite: Suite, data: dict[str, Any]) -> list[str]:
    lines = []
    head = ("| controller | filter | runs | safe fraction [95 % Wilson] | min d (m) | 5 % d | "
            "median d | breach rows | contacts | steady RMS (m) | effort (N) | filter acted | "
            "infeasible |")  # fmt: skip
    for tid, t in data["tasks"].items():
        lines += [f"### {t['title']} (`{tid}`)", "", t["tests"], "", f"*Why:* {t['why']}", "",
                  head, "|" + "---|" * 13]  # fmt: skip
        for filt, f in t["filters"].items():
            for c, s in f["controllers"].items():
                if s["status"] == "refused":
                    lines.append(f"| {c} | {filt} | refused: {s['reason']} |" + " |" * 10)
                    continue
                ci = s["wilson95"]
                frac = "n/a" if ci is None else f"{s['safe_fraction']:.2f} [{ci[0]:.2f}, " \
                    f"{ci[1]:.2f}]"  # fmt: skip
                q = s["min_distance_m"] or {}
                acted = s["filter_acted_fraction"]
                lines.append(
                    f"| {c} | {filt} | {s['runs']} | {frac} | {_fmt(q.get('min'), '.4f')} | "
                    f"{_fmt(q.get('q05'), '.4f')} | {_fmt(q.get('median'), '.4f')} | "
                    f"{s['funnel_breach_rows']} | {s['contacts']} | "
                    f"{_fmt(s['rms_position_steady_m'], '.4f')} | "
                    f"{_fmt(s['effort_thrust_n'], '.2f')} | "
                    f"{'n/a' if acted is None else f'{100 * acted:.2f} %'} | "
                    f"{_fmt(s['filter_infeasible_steps'], 'd')} |"
                )  # fmt: skip
        lines.append("")
    return lines


def format_leaderboard(suite: Suite, data: dict[str, Any]) -> str:
    """``leaderboard.md``: the overall table, then one table per task."""
    tag = " (--quick: a smoke test, not a result)" if data["quick"] else ""
    mod = f"; modified: {', '.join(data['modified'])}" if data["modified"] else ""
    lines = [f"# {suite.name} {suite.version}: leaderboard{tag}", "",
             f"ppfc-mj {data['ppfc_mj_version']}, {data['cpu']['model']} "
             f"({data['cpu']['cores']} cores), {data['wall_s']:.0f} s, status "
             f"{data['status']}{mod}. Score: {data['score_rule']}.", "",
             "| rank | controller | filter | score | mean Wilson low | refused tasks |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for k, r in enumerate(data["overall"], 1):
        lines.append(f"| {k} | {r['controller']} | {r['filter']} | {r['score']:.3f} | "
                     f"{r['wilson_low_mean']:.3f} | {r['refused']} of {r['tasks']} |")  # fmt: skip
    lines += ["", "![where each controller breaks](leaderboard.png)", ""]
    return "\n".join(lines + _task_lines(suite, data))


def write_png(runs: list[TaskRun], opts: Options, path: Path) -> Path:
    """One panel per task: each row's minimum distance per controller and filter, coloured by
    its verdict, the safety distance as a line: where each controller breaks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(dict.fromkeys(r.task for r in runs))
    cols = min(4, len(tasks))
    nrows = -(-len(tasks) // cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 3.2 * nrows), squeeze=False)
    labels = [f"{c}{'+cbf' if f == 'cbf' else ''}" for f in dict.fromkeys(r.filter for r in runs)
              for c in opts.controllers]  # fmt: skip
    for ax, tid in zip(axes.flat, tasks, strict=False):
        line = None
        for run in (r for r in runs if r.task == tid):
            for r in run.rows:
                if r["min_distance_m"] is None:
                    continue
                x = labels.index(f"{r['controller']}{'+cbf' if run.filter == 'cbf' else ''}")
                jitter = 0.25 * ((r["sample"] * 0.618) % 1.0 - 0.5)
                ax.scatter(x + jitter, r["min_distance_m"], s=14,
                           color=_VERDICT_COLOURS[r["verdict"]])  # fmt: skip
                line = r["safety_distance_m"]
        if line is not None:
            ax.axhline(line, color="k", lw=0.8, ls="--")
        ax.set_title(tid, fontsize=9)
        ax.set_xticks(range(len(labels)), labels, rotation=45, fontsize=7, ha="right")
        ax.set_ylabel("min distance (m)", fontsize=8)
    for ax in list(axes.flat)[len(tasks) :]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _html(suite: Suite, data: dict[str, Any], png: Path | None) -> str:
    md = format_leaderboard(suite, data)
    out, in_table = [], False
    for line in md.splitlines():
        if line.startswith("|"):
            cells = [html.escape(c.strip()) for c in line.strip("|").split("|")]
            if set("".join(cells)) <= set("-"):
                continue
            tag = "th" if not in_table else "td"
            if not in_table:
                out.append("<table>")
                in_table = True
            out.append("<tr>" + "".join(f"<{tag}>{c}</{tag}>" for c in cells) + "</tr>")
            continue
        if in_table:
            out.append("</table>")
            in_table = False
        if line.startswith("!["):
            if png is not None:
                b64 = base64.b64encode(png.read_bytes()).decode()
                out.append(f'<img alt="where each controller breaks" '
                           f'src="data:image/png;base64,{b64}">')  # fmt: skip
        elif line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            out.append(f"<h{level}>{html.escape(line.lstrip('# '))}</h{level}>")
        elif line:
            out.append(f"<p>{html.escape(line)}</p>")
    if in_table:
        out.append("</table>")
    style = (
        "body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
        "td,th{border:1px solid #ccc;padding:2px 6px;font-size:12px}img{max-width:100%}"
    )
    return (
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(suite.name)}"
        f"</title><style>{style}</style></head><body>{''.join(out)}</body></html>"
    )


def write_outputs(suite: Suite, runs: list[TaskRun], opts: Options, out: Path, status: str,
                  wall_s: float, plots: bool = True) -> list[Path]:  # fmt: skip
    """Write every output file; returns their paths."""
    from ppfc_mj.outputs import json_safe, write_json_atomic, write_text_atomic

    data = report(suite, runs, opts, status, wall_s)
    files = []
    table = _runs_table(runs)
    tmp = out / ".runs.parquet.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, out / "runs.parquet")
    files.append(out / "runs.parquet")
    write_json_atomic(out / "benchmark.json", json_safe(data))
    files.append(out / "benchmark.json")
    png = write_png(runs, opts, out / "leaderboard.png") if plots else None
    if png is not None:
        files.append(png)
    write_text_atomic(out / "leaderboard.md", format_leaderboard(suite, data) + "\n")
    write_text_atomic(out / "leaderboard.html", _html(suite, data, png))
    files += [out / "leaderboard.md", out / "leaderboard.html"]
    return files
