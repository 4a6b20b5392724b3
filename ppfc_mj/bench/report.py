"""The report of ``ppfc-mj bench``: its targets, its table and its text."""

from __future__ import annotations

import textwrap

TARGETS = {"ratio_n4": 2.5, "ratio_n64": 1.5, "recording_overhead": 0.20, "paper_end_to_end_s": 3.0,
           "ratio_world_n4": 3.0, "callback_ratio_n4": 1.3, "callback_ratio_n64": 1.2,
           "estimator_ratio_n4": 1.3, "batch_fraction_w64": 0.9}  # fmt: skip
"""Speed targets (upper limits): closed-loop over bare ``mj_step`` time per physics step at 4 and
64 drones; ``write_recording()`` time over ``simulate()`` time of paper.yaml's 40 s run; seconds
for ``ppfc-mj run scenarios/paper.yaml`` in a fresh process; with ``--world`` (every world
effect on), closed loop over bare ``mj_step`` at 4 drones; the callback engine
(``controller.engine: callback``) over bare ``mj_step`` at 4 and 64 drones; with
``--estimator``, the closed loop with the estimator over the same loop without it at 4 drones;
with ``--batch 64``, a lower limit: 64 paper_safe worlds' world-steps/s over the cores' bare
limit (threads x bare compiled ``mj_step``)."""


def _target(what: str, value: float, target: float, unit: str, at_least: bool = False) -> dict:
    return {"measures": what, "value": value, "target": target, "unit": unit,
            "met": value >= target if at_least else value <= target,
            **({"at_least": True} if at_least else {})}  # fmt: skip


def _targets(report: dict) -> dict:
    """Each target that this report measured: what, value, limit, unit and whether it is met.

    The recording target is paper.yaml's (its 40 s run); the rows' recording overheads are not
    compared with it (their runs are 0.5-10 s long, where the recording's fixed cost weighs more),
    so ``--quick`` leaves it unmeasured.
    """
    rows, callback = {}, {}
    for r in report["rows"]:
        (callback if r.get("engine") == "callback" else rows)[(r["drones"], r["route"])] = r
    name = report.get("controller", "ppfc")
    out = {}
    world = report.get("world", False)
    for n, key in ((4, "ratio_world_n4"),) if world else ((4, "ratio_n4"), (64, "ratio_n64")):
        for route in ("actuators", "wrench"):
            if (n, route) in rows:
                what = (
                    f"closed-loop ({name}{', every world effect' if world else ''}) / bare "
                    f"mj_step time per step, {n} drones, {route} route"
                )
                out[f"{key}_{route}"] = _target(what, rows[(n, route)]["ratio"], TARGETS[key], "x")
    for n in () if world else (4, 64):
        for route in ("actuators", "wrench"):
            if (n, route) in callback:
                what = f"callback engine ({name}) / bare mj_step time per step, {n} drones, {route}"
                key, v = f"callback_ratio_n{n}", callback[(n, route)]["ratio"]
                out[f"{key}_{route}"] = _target(what, v, TARGETS[key], "x")
    for route in ("actuators", "wrench"):
        r = rows.get((4, route))
        if r is not None and "estimator_ratio" in r:
            what = (f"closed loop with estimator.kind {r['estimator']} (compiled) / without it "
                    f"(numpy loop), 4 drones, {route} route")  # fmt: skip
            out[f"estimator_ratio_n4_{route}"] = _target(
                what, r["estimator_ratio"], TARGETS["estimator_ratio_n4"], "x"
            )
    if "paper" in report and report["paper"]["recording_overhead"] is not None:
        steps = report["paper"]["steps"]
        what = (
            f"recording overhead on paper.yaml ({steps} steps): write_recording() time / "
            "simulate() time"
        )
        v = report["paper"]["recording_overhead"]
        out["recording_overhead_paper"] = _target(what, v, TARGETS["recording_overhead"], "%")
    for b in report.get("batch", []):
        if b["worlds"] == 64:
            what = (f"run_batch of 64 paper_safe worlds on {b['threads']} threads / the bare limit "
                    f"({b['threads']} x bare compiled mj_step)")  # fmt: skip
            out["batch_fraction_w64"] = _target(what, b["fraction_of_limit"],
                                                TARGETS["batch_fraction_w64"], "",
                                                at_least=True)  # fmt: skip
    if "paper_end_to_end" in report:
        v = round(report["paper_end_to_end"]["wall_s"], 2)
        what = f"`ppfc-mj run scenarios/paper.yaml` ({name}) in a fresh process, wall time"
        out["paper_end_to_end_s"] = _target(what, v, TARGETS["paper_end_to_end_s"], "s")
    return out


_HEADER = (
    f"{'N':>4} {'route':<9} {'engine':<8} {'bare us':>9} {'closed us':>10} {'ratio':>6} "
    f"{'us/drone':>8} {'+record us':>11} {'rec +%':>7} {'RTF':>7}"
)
_LEGEND = (
    "Per physics step: bare = mj_step alone; closed = the closed loop (engine python: the loop "
    "calls the compiled step and mj_step from Python; callback: inside mj_step's control "
    "callback); ratio = closed / bare; "
    "+record = closed plus write_recording() time per step; rec +% = write_recording() time / "
    "closed-loop time of that row's run (its steps). The recording has a fixed cost per run "
    "(the summary, the blueprint, the file), so these short runs show far more than paper.yaml's "
    "40 s run, which the recording target uses. RTF = simulated time / wall time."
)
_RUN_EXIT = {0: "safe", 1: "unsafe", 2: "bad input", 3: "diverged", 4: "internal error"}


def _format_row(r: dict) -> str:
    rec = "-" if r["recorded_us"] is None else f"{r['recorded_us']:.1f}"
    over = "-" if r["recording_overhead"] is None else f"{100 * r['recording_overhead']:.1f}"
    est = ""
    if "estimator_ratio" in r:
        est = (f"  {r['estimator']}: {r['estimator_us']:.1f} us vs {r['estimator_base_us']:.1f} "
               f"us without (numpy loop), {r['estimator_ratio']:.2f}x; its numpy twin "
               f"{r['estimator_numpy_us']:.1f} us, {r['estimator_numpy_ratio']:.2f}x")  # fmt: skip
    return (
        f"{r['drones']:>4} {r['route']:<9} {r.get('engine', 'python'):<8} {r['bare_us']:>9.1f} "
        f"{r['closed_us']:>10.1f} "
        f"{r['ratio']:>6.2f} {r['closed_us'] / r['drones']:>8.2f} {rec:>11} {over:>7} "
        f"{r['real_time_factor']:>7.1f}{est}"
    )


def _format_target(t: dict) -> str:
    if t["unit"] == "%":
        value, limit = f"+{100 * t['value']:.1f} %", f"+{100 * t['target']:g} %"
    elif t["unit"] == "x":
        value, limit = f"{t['value']:.2f}x", f"{t['target']:g}x"
    else:
        value, limit = f"{t['value']:.2f} {t['unit']}".rstrip(), f"{t['target']:g} {t['unit']}"
    sign = ">=" if t.get("at_least") else "<="
    return (f"  {t['measures']}: {value} (target {sign} {limit.rstrip()}): "
            f"{'met' if t['met'] else 'MISSED'}")  # fmt: skip


def print_report(report: dict, rows: bool = True) -> None:
    """The report as text: the rows (unless ``rows=False``: printed as measured), the paper
    lines, and the targets."""
    if rows:
        print(_HEADER)
        for r in report["rows"]:
            print(_format_row(r))
    print(textwrap.fill(_LEGEND, width=100, initial_indent="  ", subsequent_indent="  "))
    if "paper" in report:
        p = report["paper"]
        rec = p["recording_overhead"]
        print(
            f"paper.yaml (4 drones, {p['steps']} steps): bare {p['bare_us']:.1f} us, closed "
            f"{p['closed_us']:.1f} us ({p['ratio']:.2f}x), closed loop {p['closed_loop_s']:.2f} s"
            + ("" if rec is None else f", recording +{100 * rec:.1f} %")
        )
    for b in report.get("batch", []):
        one = b["one_world"]
        print(f"run_batch: {b['worlds']} paper_safe worlds x {b['duration_s']:g} s on "
              f"{b['threads']} threads: {b['world_steps_per_s']:,} world-steps/s = "
              f"{100 * b['fraction_of_limit']:.0f} % of the bare limit "
              f"{b['bare_limit_world_steps_per_s']:,} ({b['bare_compiled_us']:.2f} us a bare "
              f"step); one world alone spends {100 * one['python_share']:.0f} % in Python "
              f"(buffers {1e3 * one['build_s']:.1f} ms, input blocks {1e3 * one['refill_s']:.1f} "
              f"ms, result {1e3 * one['result_s']:.1f} ms; flight "
              f"{1e3 * one['fly_s']:.1f} ms)")  # fmt: skip
    if "paper_end_to_end" in report:
        e = report["paper_end_to_end"]
        verdict = _RUN_EXIT.get(e["exit_code"], "?")
        print(
            f"ppfc-mj run scenarios/paper.yaml end to end: {e['wall_s']:.2f} s "
            f"(first run {e['first_wall_s']:.2f} s, exit {e['exit_code']}: {verdict})"
        )
    if "kernel_compile" in report:
        c = report["kernel_compile"]
        print(f"kernel: compile (cold cache) {c['cold_s']} s, load (warm cache) {c['warm_s']} s")
    print("targets:")
    for t in report["targets"].values():
        print(_format_target(t))
    if "paper" not in report:
        print("  recording overhead and paper.yaml end to end: not measured (--quick)")
