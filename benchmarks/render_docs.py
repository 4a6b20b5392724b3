"""Render the result tables and the embedded examples of README.md and docs/ from their sources.

A number in the README or the docs comes from one place: the result file that the command which
measured it wrote (``benchmarks/results/*.json``: ``ppfc-mj bench``, ``ppfc-mj claims``,
``ppfc-mj sweep``, the ``benchmarks/*.py`` scripts). A table in a Markdown file is a block::

    <!-- table: NAME -->
    ...rendered Markdown, never edited by hand...
    <!-- /table -->

and an example file shown verbatim (a scenario, a controller) is a block::

    <!-- example: examples/minimal.yaml -->
    ...the file in a fenced code block...
    <!-- /example -->

``python benchmarks/render_docs.py`` rewrites every block from its source;
``python benchmarks/render_docs.py --check`` changes nothing and exits 1 naming every block
that differs (``tests/test_docs.py`` runs the check). After measuring again, write the new
result file, run this script, and commit both.

Every table ends with a line naming its source file and the machine it was measured on (CPU
model, cores, load, the versions of the packages the numbers depend on), as far as the result
file records them.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"

__all__ = ["TABLES", "render_table", "render_file", "documents", "main"]

BLOCK = re.compile(
    r"(?P<open><!-- (?P<kind>table|example): (?P<name>[^ ]+?)(?: [^>]*)? -->\n)"
    r"(?P<body>.*?)(?P<close><!-- /(?P=kind) -->)",
    re.S,
)


def _load(name: str) -> dict[str, Any]:
    return json.loads((RESULTS / name).read_text(encoding="utf-8"))


def _machine(report: dict[str, Any]) -> str:
    """``an AMD EPYC, 2 cores (load 1.5), mujoco 4.0.1, numba 0.68.1``: as far as recorded."""
    m = report.get("machine")
    versions = dict(report.get("versions") or {})
    if isinstance(m, str):
        return m
    m = dict(m or {})
    parts = []
    cpu = m.get("cpu_model")
    cores = m.get("cpus")
    where = cpu if cpu else "CPU model not recorded"
    if cores:
        where += f", {cores} cores"
    load = m.get("load_1min", m.get("load_average_1min"))
    if isinstance(load, list):
        load = max(load)
    if load is not None:
        where += f" (load {load:g})"
    parts.append(where)
    for key in ("mujoco", "numba", "numpy"):
        v = m.get(key) or versions.get(key)
        if v:
            parts.append(f"{key} {v}")
    return ", ".join(parts)


def _source(files: list[str], report: dict[str, Any]) -> str:
    names = ", ".join(f"`benchmarks/results/{f}`" for f in files)
    return f"*Rendered from {names}; measured on {_machine(report)}.*"


def _fmt(x: float, digits: int = 3) -> str:
    """``digits`` significant digits, but never an exponent for a value >= 1."""
    return f"{x:.0f}" if abs(x) >= 10 ** (digits - 1) else f"{x:.{digits}g}"


def _table(head: list[str], rows: list[list[Any]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


_ENGINES = {"python": "loop", "callback": "callback"}


def _speed_rows(rows: list[dict[str, Any]]) -> list[list[Any]]:
    return [
        [r["drones"], r["route"], _ENGINES.get(r.get("engine", "python"), r.get("engine")),
         _fmt(r["bare_us"]), _fmt(r["closed_us"]), f"{r['ratio']:.2f}",
         f"{r['closed_us_per_drone']:.1f}", _fmt(r["real_time_factor"], 2)]
        for r in rows
    ]  # fmt: skip


_SPEED_HEAD = ["drones", "route", "engine", "bare us/step", "closed loop us/step", "ratio",
               "us per drone-step", "real-time factor"]  # fmt: skip


def speed() -> str:
    """Every row of ``ppfc-mj bench --drones 4 16 64 256`` and the 1024-drone row."""
    a, b = _load("speed.json"), _load("speed_1024.json")
    body = _table(_SPEED_HEAD, _speed_rows(a["rows"] + b["rows"]))
    return body + "\n\n" + _source(["speed.json", "speed_1024.json"], a)


def speed_paper() -> str:
    """The paper scenario's closed loop, end to end, and the kernel's compile time."""
    a = _load("speed.json")
    p, e, k = a["paper"], a["paper_end_to_end"], a["kernel_compile"]
    rows = [
        ["`paper.yaml` closed loop, 40 s", f"{p['closed_loop_s']:.2f} s",
         f"{p['ratio']:.2f}x bare `mj_step` ({_fmt(p['closed_us'])} against "
         f"{_fmt(p['bare_us'])} us/step)"],
        ["`ppfc-mj run scenarios/paper.yaml`, end to end", f"{e['wall_s']:.1f} s",
         "process start, model, run and recording"],
        ["recording, on top of the closed loop", f"+{100 * p['recording_overhead']:.0f} %",
         f"{_fmt(p['recorded_us'])} us/step with the recording written"],
        ["the kernel's first compile", f"{k['cold_s']:.0f} s",
         f"once per change of the laws; later runs load it in {k['warm_s']:.1f} s"],
    ]  # fmt: skip
    return _table(["what", "measured", "note"], rows) + "\n\n" + _source(["speed.json"], a)


def speed_controllers() -> str:
    """``ppfc-mj bench --controller K`` for every controller."""
    d = _load("speed_controllers.json")
    rows = []
    for kind, rep in d["controllers"].items():
        for r in rep["rows"]:
            engine = _ENGINES.get(r.get("engine", "python"))
            rows.append([kind, r["route"], engine, _fmt(r["bare_us"]), _fmt(r["closed_us"]),
                         f"{r['ratio']:.2f}"])  # fmt: skip
    inner = next(iter(d["controllers"].values()))
    body = _table(["controller", "route (4 drones)", "engine", "bare us/step",
                   "closed loop us/step", "ratio"], rows)  # fmt: skip
    return body + "\n\n" + _source(["speed_controllers.json"], inner) + f" `{d['command']}`."


def env() -> str:
    """The environments' steps per second against the numpy closed loop (N = 4)."""
    d = _load("env.json")
    names = {
        "closed_numpy": "closed loop, numpy backend (`ppfc_mj.sim.loop.run`)",
        "closed_numba": "closed loop, compiled kernel (`ppfc-mj run`'s default)",
        "dm_env": "`make` (dm_env), 1 agent",
        "gym": "`make_gym`, 1 agent",
        "parallel": "`make_parallel`, 4 agents",
    }
    base = d["steps_per_s"]["closed_numpy"]
    rows = [[names[k], f"{v:.0f}", f"{v / base:.2f}"] for k, v in d["steps_per_s"].items()]
    body = _table(["what", "steps/s", "vs the numpy closed loop"], rows)
    return body + "\n\n" + _source(["env.json"], d)


def _mib(b: float) -> str:
    return f"{b / 2**30:.2f} GiB" if b >= 2**30 else f"{b / 2**20:.0f} MiB"


def scale() -> str:
    """``benchmarks/bench_scale.py``: peak memory and wall time against the estimate."""
    d = _load("scale.json")
    rows = []
    for r in d["rows"]:
        rec = r["recording"]
        rows.append([r["drones"], f"{r['duration_s']:g} s", "yes" if rec else "no",
                     _mib(r["peak_bytes"]), _mib(r["estimated_peak_bytes"]),
                     f"{r['wall_s']:.1f} s", f"{r['estimated_s']:.1f} s",
                     _mib(r["recording_bytes"]) if rec else "",
                     _mib(r["estimated_recording_bytes"]) if rec else ""])  # fmt: skip
    head = ["drones", "duration", "recording", "peak memory", "estimate", "wall", "estimated",
            "recording.rrd", "estimated"]  # fmt: skip
    return _table(head, rows) + "\n\n" + _source(["scale.json"], d)


def _sweep_rows(d: dict[str, Any]) -> list[list[Any]]:
    rows = []
    for kind, c in d["controllers"].items():
        n, lo, hi = c["counts"], *c["wilson95"]
        s_lo, s_hi = c["separation_wilson95"]
        m = c["min_distance_m"]
        rows.append([kind, n["safe"], n["unsafe"], n["breach"],
                     f"{c['safe_fraction']:.3f} [{lo:.3f}, {hi:.3f}]",
                     f"{c['separation_fraction']:.3f} [{s_lo:.3f}, {s_hi:.3f}]",
                     f"{m['min']:.3f} / {m['q05']:.3f} / {m['median']:.3f}",
                     f"{c['worst']['sample']}: {c['worst']['min_distance_m']:.3f} m"])  # fmt: skip
    return rows


def sweep() -> str:
    """``ppfc-mj sweep sweeps/paper_robustness.yaml``: the verdicts per controller."""
    d = _load("sweep_paper_robustness.json")
    head = ["controller", "safe", "unsafe", "breach", "safe fraction [Wilson 95 %]",
            "separation kept [95 %]", "min distance m: min / 5 % / median",
            "worst sample"]  # fmt: skip
    body = _table(head, _sweep_rows(d))
    note = f"{d['samples']} samples x {len(d['controllers'])} controllers, paired"
    return body + "\n\n" + _source(["sweep_paper_robustness.json"], d) + f" {note}."


def _claims() -> dict[str, Any]:
    return _load("claims.json")


def claims() -> str:
    """Every row of ``ppfc-mj claims``: the table ``claims.md`` holds."""
    sys.path.insert(0, str(ROOT))
    from ppfc_mj.claims.command import table_markdown

    d = _claims()
    return table_markdown(d).rstrip("\n") + "\n\n" + _source(["claims.json"], d)


SHORT_CLAIMS = {
    "setting_as_given": "the paper's rho0 = 2 with its start",
    "observer_position": "position observer within 3 s",
    "observer_attitude": "attitude observer within 3 s",
    "networks": "networks converge within 4 s",
    "attitude_2s": "attitude errors to zero within 2 s",
    "funnel_enforced": "funnel bounds enforced",
    "followers_above_025": "followers always > 0.25 m apart",
    "follower12_above_04": "followers 1-2 never < 0.4 m",
    "table3_mse_position": "Table 3 MSE position",
    "table3_mse_attitude": "Table 3 MSE attitude",
    "table3_min_distance": "Table 3 minimum distance",
    "table3_thrust": "Table 3 thrust",
    "table3_convergence": "Table 3 convergence time",
    "safety_condition": "the paper's safety condition holds",
    "vs_pid_smc_bounds": "bounds better than PID / SMC",
    "vs_pid_smc_adaptation": "adaptation better than PID / SMC",
    "decentralized_scale": "decentralized cheaper at scale",
}
"""A few words for each claim of ``ppfc-mj claims`` (its id; the README's grouped table)."""


def claims_short() -> str:
    """The README's claims, grouped by verdict: a few words each, with the row's number."""
    d = _claims()
    groups: dict[str, list[str]] = {}
    for k, r in enumerate(d["rows"], 1):
        groups.setdefault(r["verdict"], []).append(f"{SHORT_CLAIMS.get(r['id'], r['id'])} ({k})")
    rows = [[f"**{v}**", len(c), "; ".join(c)] for v, c in groups.items()]
    return (
        _table(["verdict", "claims", "which (row of claims.md)"], rows)
        + "\n\n"
        + _source(["claims.json"], d)
    )


def _cm(x: float | None) -> str:
    """A length in m as cm (``n/a`` where none was measured, e.g. a run that diverged)."""
    return "n/a" if x is None else (f"{100 * x:.2f}" if x < 1 else f"{100 * x:.0f}")


def _compare_rows(d: dict[str, Any]) -> list[list[Any]]:
    rows = []
    for r in d["rows"]:
        rows.append([r["controller"], r["funnel_breaches"], f"{r['max_funnel_ratio']:.2f}",
                     _cm(r["rms_position_steady_m"]),
                     f"{r['min_distance_m']:.3f}", r["collisions"], r["verdict"]])  # fmt: skip
    return rows


_COMPARE_HEAD = ["controller", "funnel breaches", "max abs(E)/rho", "steady RMS error cm",
                 "min distance m", "contacts", "verdict"]  # fmt: skip


def baselines() -> str:
    """``ppfc-mj compare scenarios/paper_safe.yaml --ablations``: every controller with and
    without the disturbance observer, the steady RMS error from 10 s on."""
    d = _load("compare_paper_safe.json")
    body = _table(_COMPARE_HEAD, _compare_rows(d))
    note = (f" `ppfc-mj compare scenarios/paper_safe.yaml --ablations`, {d['duration_s']:g} s, "
            "`on_breach: continue`.")  # fmt: skip
    return body + "\n\n" + _source(["compare_paper_safe.json"], d) + note


def baselines_short() -> str:
    """The README's comparison: one row per controller, its steady error without and with
    the disturbance observer (ppfc: without and with its observers and networks)."""
    d = _load("compare_paper_safe.json")
    by = {r["controller"]: r for r in d["rows"]}
    rows = []
    for kind in ("ppfc", "pid", "smc", "geometric"):
        r = by[kind]
        bare = by.get("ppfc-no-estimators" if kind == "ppfc" else kind)
        obs = by.get(kind if kind == "ppfc" else f"{kind}+observer")
        rows.append([kind, r["funnel_breaches"], f"{r['max_funnel_ratio']:.2f}",
                     _cm(bare["rms_position_steady_m"]), _cm(obs["rms_position_steady_m"]),
                     f"{r['min_distance_m']:.3f}", r["verdict"]])  # fmt: skip
    head = ["controller", "funnel breaches", "max abs(E)/rho", "steady RMS cm, no observer",
            "with the observer", "min distance m", "verdict"]  # fmt: skip
    return (
        _table(head, rows)
        + "\n\n"
        + _source(["compare_paper_safe.json"], d)
        + (' ppfc\'s own observers and networks are its "observer"; 40 s, steady from 10 s.')
    )


def estimation() -> str:
    """``ppfc-mj compare`` of ``mocap_lab.yaml`` and ``outdoor_gnss.yaml``: every controller on
    estimated states (an EKF between the sensors and the controllers)."""
    rows, first = [], None
    for name, file in (("mocap_lab", "compare_mocap_lab.json"),
                       ("outdoor_gnss", "compare_outdoor_gnss.json")):  # fmt: skip
        d = _load(file)
        first = first or d
        rows += [[f"`{name}`", *r] for r in _compare_rows(d)]
    body = _table(["scenario", *_COMPARE_HEAD], rows)
    return body + "\n\n" + _source(["compare_mocap_lab.json", "compare_outdoor_gnss.json"], first)


def noise_envelope() -> str:
    """``benchmarks/noise_envelope.py``: the largest noise scale safe in >= 95 % of samples."""
    d = _load("noise_envelope.json")
    levels = [lv["noise_scale"] for lv in next(iter(d["controllers"].values()))["levels"]]
    rows = []
    for kind, e in d["controllers"].items():
        env = e["envelope"]
        rows.append([kind, "none (unsafe at 1x)" if env is None else f"{env:g}x",
                     *(f"{lv['safe']}/{lv['samples']}" for lv in e["levels"])])  # fmt: skip
    head = ["controller", "envelope (>= 95 % safe)", *(f"{x:g}x" for x in levels)]
    return (
        _table(head, rows)
        + "\n\n"
        + _source(["noise_envelope.json"], d)
        + (f" `{d['command']}`; safe samples of each noise scale.")
    )


def _wilson(frac: dict[str, Any] | None) -> str:
    if not frac or frac.get("fraction") is None:
        return "-"
    lo, hi = frac["wilson95"]
    return f"{frac['fraction']:.2f} [{lo:.2f}, {hi:.2f}]"


def tune() -> str:
    """``ppfc-mj tune tunes/paper_robust.yaml``: tuning and held-out safe fractions."""
    sys.path.insert(0, str(ROOT))
    from ppfc_mj.sweep.aggregate import wilson

    d = _load("tune.json")
    n = d["tuning_samples"][1] + 1
    rows = []
    for kind, c in d["controllers"].items():
        values = c["chosen"].get("values") or [None, None]
        v = values[0]
        rms = "-" if len(values) < 2 or values[1] is None else f"{100 * values[1]:.2f}"
        tuned = None if v is None else {"fraction": v, "wilson95": list(wilson(round(v * n), n))}
        chosen = c["chosen"]
        rows.append([kind, c["trials_complete"], _wilson(c.get("untuned_tuning")),
                     _wilson(tuned), _wilson(c["test"].get("untuned")),
                     _wilson(c["test"].get("tuned")),
                     f"trial {chosen['trial']}" if chosen["trial"] is not None else
                     chosen["source"], rms])  # fmt: skip
    head = ["controller", "trials", "untuned, tuning samples", "tuned, tuning samples",
            "untuned, held out", "tuned, held out", "chosen",
            "its steady RMS error cm"]  # fmt: skip
    wall = d.get("wall_s")
    note = f" The whole tune took {wall / 60:.1f} min." if wall else ""
    return _table(head, rows) + "\n\n" + _source(["tune.json"], d) + note


def benchmark_overall() -> str:
    """``ppfc-mj benchmark``: the overall score (the mean of the tasks' safe fractions) of
    every controller, filter off and on."""
    d = _load("benchmark.json")
    score: dict[str, dict[str, Any]] = {}
    for r in d["overall"]:
        score.setdefault(r["controller"], {})[r["filter"]] = r
    filters = sorted({f for v in score.values() for f in v}, key=["none", "cbf"].index)
    names = {"none": "no filter", "cbf": "CBF filter"}

    def cell(r: dict[str, Any] | None) -> str:
        if r is None or r.get("score") is None:
            return "-"
        refused = f", {r['refused']} of {r['tasks']} tasks refused (0)" if r.get("refused") else ""
        return f"{r['score']:.3f}{refused}"

    rows = [[kind, *(cell(v.get(f)) for f in filters)] for kind, v in score.items()]
    body = _table(["controller", *(f"score, {names[f]}" for f in filters)], rows)
    wall = d.get("wall_s")
    note = f" Suite {d['suite']} {d['version']}" + (f", {wall / 60:.0f} min." if wall else ".")
    return body + "\n\n" + _source(["benchmark.json"], d) + note


def _benchmark_tasks(file: str) -> str:
    d = _load(file)
    filters = sorted(d["filters"], key=["none", "cbf"].index)
    kinds = list(d["controllers"])
    head = ["task", *(f"{k}{'' if f == 'none' else ' + ' + f}" for f in filters for k in kinds)]
    rows = []
    for tid, t in d["tasks"].items():
        cells = []
        for f in filters:
            e = t["filters"].get(f, {})
            for k in kinds:
                c = (e.get("controllers") or {}).get(k) or {}
                if e.get("status") == "refused":
                    cells.append("refused")
                elif c.get("safe_fraction") is None:
                    cells.append("-")
                else:
                    lo, hi = c["wilson95"]
                    cells.append(f"{c['safe_fraction']:.2f} [{lo:.2f}, {hi:.2f}]")
        rows.append([f"`{tid}`", *cells])
    wall = d.get("wall_s")
    tuned = ", the gains `--tuned` read" if d.get("tuned") else ", untuned gains"
    note = f" Safe fraction [Wilson 95 %] per task{tuned}; {wall / 60:.1f} min in all."
    return _table(head, rows) + "\n\n" + _source([file], d) + note


def benchmark_tasks() -> str:
    """``ppfc-mj benchmark``: every task's safe fraction per controller and filter mode."""
    return _benchmark_tasks("benchmark.json")


def benchmark_tuned() -> str:
    """``ppfc-mj benchmark --tuned DIR``: the same with the gains ``ppfc-mj tune`` chose."""
    return _benchmark_tasks("benchmark_tuned.json")


def soak() -> str:
    """``benchmarks/soak.py``: an hour-long flight's memory and time against the estimate."""
    d = _load("soak.json")
    e = d["estimate"]
    rec = d.get("recording_bytes")
    rows = [[f"`{d['scenario']}`, {d['duration_s']:g} s", _mib(d["peak_bytes"]),
             _mib(e["peak_bytes"]), f"{d['wall_s']:.0f} s", f"{e['total_s']:.0f} s",
             _mib(rec) if rec else "-", _mib(e["recording_bytes"]) if rec else "-",
             "yes" if d.get("recording_whole") else "no"]]  # fmt: skip
    head = ["flight", "peak memory", "estimate", "wall", "estimate", "recording.rrd",
            "estimate", "recording whole"]  # fmt: skip
    return _table(head, rows) + "\n\n" + _source(["soak.json"], d)


def video() -> str:
    """``benchmarks/bench_video.py``: the live stream's cost and the video's render time."""
    d = _load("video.json")
    v = d["video"]
    rows = [[f"`run --live` against the same run without it (`{d['scenario']}`, "
             f"{d['duration_s']:g} s)", f"{d['live_factor']:.2f}x the wall time"],
            [f"the run's video, {v['size']}, {v['fps']:g} fps, {v['frames']} frames",
             f"{v['render_s']:.1f} s ({v['frames_per_s']:.0f} frames/s)"]]  # fmt: skip
    return _table(["what", "measured"], rows) + "\n\n" + _source(["video.json"], d)


def env_vec() -> str:
    """``benchmarks/bench_env.py --vec``: batched worlds against today's single environment."""
    d = _load("env_vec.json")
    today = d["today_make_parallel"]
    rows = [["1 (`make_parallel`, one world)", f"{today['env_steps_per_s']:.0f}",
             f"{today['agent_steps_per_s']:.0f}", "1x"]]  # fmt: skip
    for w, r in d["make_vec"].items():
        rows.append([f"{w} (`make_vec`, {d['threads']} threads)", f"{r['env_steps_per_s']:.0f}",
                     f"{r['agent_steps_per_s']:.0f}", f"{r['over_today']:g}x"])  # fmt: skip
    head = ["worlds", "env-steps/s", "agent-steps/s", "vs one world today"]
    return _table(head, rows) + "\n\n" + _source(["env_vec.json"], d) + f" {d['scenario']}."


def estimator_cost() -> str:
    """``ppfc-mj bench --drones 4 --backend numpy --estimator ekf``: the numpy loop without an
    estimator, with the compiled EKF and with its numpy twin."""
    d = _load("bench_estimator.json")
    rows = []
    for r in d["rows"]:
        if "estimator_ratio" in r:
            rows.append([r["drones"], r["route"], _fmt(r["estimator_base_us"]),
                         _fmt(r["estimator_us"]), f"{r['estimator_ratio']:.2f}x",
                         _fmt(r["estimator_numpy_us"]),
                         f"{r['estimator_numpy_ratio']:.2f}x"])  # fmt: skip
    head = ["drones", "route", "without us/step", "compiled EKF us/step",
            "ratio (target 1.3x)", "numpy EKF us/step", "ratio"]  # fmt: skip
    return _table(head, rows) + "\n\n" + _source(["bench_estimator.json"], d)


def profile() -> str:
    """``ppfc-mj bench --profile --drones 4 64 --routes actuators``: a physics step of the
    callback engine, part by part."""
    sys.path.insert(0, str(ROOT))
    from ppfc_mj.bench.profile import nested_parts

    d = _load("profile.json")
    runs = [r for r in d["profile"] if r["route"] == "actuators"]
    head = ["part", *[h for r in runs for h in (f"{r['drones']} drones, us/step", "share")]]
    rows = []
    for name, sub in nested_parts(runs[0]):
        if sub is None:
            rows.append([name, *[c for r in runs for c in (
                _fmt(r["parts_us"][name]),
                f"{100 * r['parts_us'][name] / sum(r['parts_us'].values()):.1f} %")]])  # fmt: skip
        else:
            values = [c for r in runs for c in (_fmt(r["controller_parts_us"][sub]), "")]
            rows.append([f"&nbsp;&nbsp;{sub.split(': ', 1)[1]}", *values])
    rows.append(["**sum of the parts**", *[c for r in runs for c in (
        _fmt(sum(r["parts_us"].values())), "")]])  # fmt: skip
    rows.append(["wall time per step, unprofiled", *[c for r in runs for c in (
        _fmt(r["closed_us"]), "")]])  # fmt: skip
    rows.append(["bare `mj_step` (hover, Python loop)", *[c for r in runs for c in (
        _fmt(r["bare_us"]), "")]])  # fmt: skip
    rows.append(["bare `mj_step` from compiled code, hover", *[c for r in runs for c in (
        _fmt(r["bare_compiled_us"]), "")]])  # fmt: skip
    rows.append(["bare `mj_step` from compiled code, the flight's last state", *[
        c for r in runs for c in (_fmt(r["bare_flight_us"]), "")]])  # fmt: skip
    return _table(head, rows) + "\n\n" + _source(["profile.json"], d)


def profile_floor() -> str:
    """The profile's floor: the laws' elementary functions per step and their least cost, and
    what the callback target leaves beyond ``mj_step``."""
    d = _load("profile.json")
    runs = [r for r in d["profile"] if r["route"] == "actuators"]
    first = runs[0]["floor"]["functions"]
    names = sorted({k for r in runs for k in r["floor"]["functions"]},
                   key=lambda k: -first[k]["us"] if k in first else 0.0)  # fmt: skip
    head = [""]
    for r in runs:
        head += [f"{r['drones']} drones: a step", "ns each", "us/step"]

    def row(label: str, cells) -> list[Any]:
        return [label, *[c for r in runs for c in cells(r)]]

    def function(name: str):
        def cells(r: dict[str, Any]) -> tuple[str, str, str]:
            f = r["floor"]["functions"].get(name)
            return (_fmt(f["per_step"]), _fmt(f["ns"], 2), _fmt(f["us"])) if f else ("", "", "")

        return cells

    def kernel(r: dict[str, Any]) -> float:
        return sum(v for k, v in r["parts_us"].items() if k != "between kernel calls")

    rows = [row(f"`{name}`", function(name)) for name in names]
    rows += [
        row("**elementary functions' floor**", lambda r: (
            _fmt(r["floor"]["evaluations"]), "", f"**{_fmt(r['floor']['floor_us'])}**")),
        row("the flight's `mj_step` beyond hover's", lambda r: (
            "", "", _fmt(r["bare_flight_us"] - r["bare_compiled_us"]))),
        row("the kernel, measured (every part but between kernel calls)", lambda r: (
            "", "", _fmt(kernel(r)))),
        row("what the target leaves beyond bare `mj_step`", lambda r: (
            f"{r['target']:g}x", "", f"**{_fmt((r['target'] - 1) * r['bare_us'])}**")),
    ]  # fmt: skip
    return _table(head, rows) + "\n\n" + _source(["profile.json"], d)


def batch_limit() -> str:
    """``ppfc-mj bench --batch 1 16 64``: many worlds at once against the cores' bare limit."""
    d = _load("batch_limit.json")
    rows = [[b["worlds"], b["threads"], f"{b['world_steps_per_s']:,}",
             f"{b['bare_limit_world_steps_per_s']:,}", f"{100 * b['fraction_of_limit']:.0f} %",
             f"{100 * b['one_world']['python_share']:.1f} %"] for b in d["batch"]]  # fmt: skip
    head = ["worlds", "threads", "world-steps/s", "bare limit", "of the limit (target 90 %)",
            "one world's time in Python"]  # fmt: skip
    return _table(head, rows) + "\n\n" + _source(["batch_limit.json"], d)


def _rate(x: float) -> str:
    """World-steps per second as ``1.21 M`` or ``167 k``."""
    return f"{x / 1e6:.2f} M" if x >= 1e6 else f"{x / 1e3:.0f} k"


def _span(values: list[float], unit: str = "s") -> str:
    lo, hi = min(values), max(values)
    return f"{lo:.2g} {unit}" if f"{lo:.2g}" == f"{hi:.2g}" else f"{lo:.2g}-{hi:.2g} {unit}"


def peers() -> str:
    """``benchmarks/bench_peers.py``: world-steps per second of ppfc-mj and its peers, 4 drones
    a world at 1 kHz, with what each simulates beside the rates."""
    d = _load("peers.json")
    sims, versions = d["simulators"], d.get("versions") or {}
    ours = sims["ppfc-mj"]
    worlds = [r["worlds"] for r in ours.get("rows", [])] or [
        r["worlds"] for r in sims["crazyflow"].get("rows", [])
    ]

    def yes(flag: bool) -> str:
        return "yes" if flag else "no"

    def described(s: dict[str, Any]) -> list[str]:
        return [s["dynamics"], yes(s["contacts_between_drones"]), yes(s["rotor_lag"]),
                s["controller"]]  # fmt: skip

    def rates(rows: list[dict[str, Any]], key: str = "world_steps_per_s") -> list[str]:
        by = {r["worlds"]: r[key] for r in rows}
        return [_rate(by[w]) if w in by else "-" for w in worlds]

    def missing(name: str, s: dict[str, Any]) -> list[str]:
        return [name, f"not measured: {s['not_measured']}", "", "", "", *("-" for _ in worlds)]

    rows: list[list[Any]] = []
    if "not_measured" in ours:
        rows.append(missing("ppfc-mj", ours))
    else:
        threads = max(r["threads"] for r in ours["rows"])
        rows.append([f"ppfc-mj `run_batch`, {threads} threads (one for W = 1): flying",
                     *described(ours["simulates"]), *rates(ours["rows"])])  # fmt: skip
        same = ["as above", *described(ours["simulates"])[1:3]]
        rows.append(["ppfc-mj, the whole `run_batch` (each world's model built, its result "
                     "read out)", *same, "as above",
                     *rates(ours["rows"], "run_batch_world_steps_per_s")])  # fmt: skip
        bare = ours["bare_mj_step"]
        rows.append(["bare `mj_step` of the same scene, one thread", *same,
                     "none: hover thrust held", _rate(bare["world_steps_per_s"]),
                     *("" for _ in worlds[1:])])  # fmt: skip
    cf = sims["crazyflow"]
    name = f"Crazyflow {versions.get('crazyflow') or ''}".strip() + ", JAX on CPU"
    if "not_measured" in cf:
        rows.append(missing("Crazyflow", cf))
    else:
        rows.append([name, *described(cf["simulates"]), *rates(cf["rows"])])
    rows.append(missing("gym-pybullet-drones", sims["gym-pybullet-drones"]))
    head = ["simulator", "dynamics", "contacts between drones", "rotor lag", "controller",
            *(f"W = {w}" for w in worlds)]  # fmt: skip
    notes = []
    if "rows" in ours:
        r = ours["rows"]
        notes.append(f"ppfc-mj's specs built in {_span([x['build_specs_s'] for x in r])}, the "
                     f"kernel's first call {ours['kernel_first_call_s']:.2g} s")  # fmt: skip
    if "rows" in cf:
        r = cf["rows"]
        jax, mjx = versions.get("jax"), versions.get("mujoco-mjx")
        notes.append(f"Crazyflow's `Sim` built in {_span([x['build_s'] for x in r])} and "
                     f"compiled in {_span([x['compile_s'] for x in r])} for each W (jax {jax}, "
                     f"mujoco-mjx {mjx})")  # fmt: skip
    best = f", each the fastest of {d['repeat']} runs" if d.get("repeat", 1) > 1 else ""
    note = f" World-steps/s{best}; set-up, not in them: " + "; ".join(notes) + "." if notes else ""
    return _table(head, rows) + "\n\n" + _source(["peers.json"], d) + note


def more_short() -> str:
    """The README's other figures, one row each: the long flight, the video, the batched
    worlds, the estimator's cost."""
    soak_d, video_d, env_d = _load("soak.json"), _load("video.json"), _load("env_vec.json")
    speed_d = _load("speed.json")
    ratio = {(r["drones"], r.get("engine", "python")): r["ratio"] for r in speed_d["rows"]
             if r["route"] == "actuators"}  # fmt: skip
    engines = sorted({e for _, e in ratio}, key=lambda e: e != "callback")
    rows = [["the closed loop against bare `mj_step` (per-rotor actuators)",
             "; ".join(f"{n} drones {ratio[(n, engines[0])]:.2f}x" for n in (4, 64)
                       if (n, engines[0]) in ratio) + f" ({engines[0]} engine)",
             "[speed.md](docs/speed.md)"]]  # fmt: skip
    rows += [[f"an hour-long flight (`{soak_d['scenario']}`, recorded)",
             f"peak memory {_mib(soak_d['peak_bytes'])} (estimate "
             f"{_mib(soak_d['estimate']['peak_bytes'])}), {soak_d['wall_s'] / 60:.1f} min",
             "[reliability.md](docs/reliability.md)"]]  # fmt: skip
    v = video_d["video"]
    rows.append([f"a {video_d['duration_s']:g} s run's video, {v['size']}, {v['fps']:g} fps",
                 f"{v['render_s']:.0f} s to render; `--live` costs "
                 f"{video_d['live_factor']:.2f}x", "[video.md](docs/video.md)"])  # fmt: skip
    w = max(env_d["make_vec"], key=int)
    best = max(env_d["make_vec"].values(), key=lambda r: r["agent_steps_per_s"])
    rows.append([f"batched worlds (`make_vec`, up to {w}, 4 drones each)",
                 f"{best['agent_steps_per_s'] / 1e3:.0f} k agent-steps/s, "
                 f"{best['over_today']:g}x one world today", "[env.md](docs/env.md)"])  # fmt: skip
    try:
        est = _load("bench_estimator.json")
        r = est["rows"][0]
        rows.append(["the EKF in the closed loop, 4 drones",
                     f"{r['estimator_ratio']:.2f}x the numpy loop without it (target 1.3x)",
                     "[estimation.md](docs/estimation.md)"])  # fmt: skip
    except FileNotFoundError:
        est = None
    files = ["speed.json", "soak.json", "video.json", "env_vec.json",
             *(["bench_estimator.json"] if est else [])]  # fmt: skip
    return _table(["what", "measured", "more"], rows) + "\n\n" + _source(files, soak_d)


def claims_compare() -> str:
    """The comparisons ``ppfc-mj claims`` flies for rows 15-16: four scenarios, ablations."""
    d = _claims()
    rows = []
    for key, runs in d["runs"].items():
        if not key.startswith("compare_"):
            continue
        name = key.removeprefix("compare_")
        rows += [[f"`{name}`" if k == 0 else "", *r]
                 for k, r in enumerate(_compare_rows({"rows": runs}))]  # fmt: skip
    body = _table(["scenario", *_COMPARE_HEAD], rows)
    return body + "\n\n" + _source(["claims.json"], d) + f" `{d['command']}`."


def exit_codes() -> str:
    """The exit-code table of every command (``ppfc_mj.arguments.EXIT_CODES``)."""
    sys.path.insert(0, str(ROOT))
    from ppfc_mj.arguments import EXIT_CODES

    rows = [[f"`{code}`", meaning] for code, meaning in EXIT_CODES]
    return _table(["exit", "meaning"], rows) + "\n\n*Rendered from `ppfc_mj.arguments.EXIT_CODES`.*"


def cli_grammar() -> str:
    """Which shared options every command has, read from the real parser."""
    import argparse

    sys.path.insert(0, str(ROOT))
    from ppfc_mj.cli import _parser

    sub = next(a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction))
    flags = ["-o/--out", "--force", "--seed", "--duration", "--set", "--quiet"]
    rows = []
    for name, p in sub.choices.items():
        opts = {s for a in p._actions for s in a.option_strings}
        have = ["-o" in opts and "--out" in opts, *(f in opts for f in flags[1:])]
        others = sorted({a.option_strings[-1] for a in p._actions if a.option_strings}
                        - {"-h", "--help", "--out", "-o", "--force", "--seed", "--duration",
                           "--set", "--quiet", "-q"} - {"--output", "--json"})  # fmt: skip
        rows.append([f"`{name}`", *("yes" if h else "-" for h in have),
                     " ".join(f"`{o}`" for o in others)])  # fmt: skip
    body = _table(["command", *(f"`{f}`" for f in flags), "its own options"], rows)
    return body + "\n\n*Rendered from the parser of `ppfc-mj` (`ppfc_mj/cli.py`).*"


TABLES: dict[str, Callable[[], str]] = {
    "exit_codes": exit_codes,
    "cli_grammar": cli_grammar,
    "speed": speed,
    "speed_paper": speed_paper,
    "speed_controllers": speed_controllers,
    "env": env,
    "scale": scale,
    "sweep": sweep,
    "claims": claims,
    "claims_short": claims_short,
    "baselines": baselines,
    "baselines_short": baselines_short,
    "claims_compare": claims_compare,
    "estimation": estimation,
    "noise_envelope": noise_envelope,
    "tune": tune,
    "benchmark_overall": benchmark_overall,
    "benchmark_tasks": benchmark_tasks,
    "benchmark_tuned": benchmark_tuned,
    "soak": soak,
    "video": video,
    "env_vec": env_vec,
    "more_short": more_short,
    "estimator_cost": estimator_cost,
    "profile": profile,
    "profile_floor": profile_floor,
    "batch_limit": batch_limit,
    "peers": peers,
}
"""Table name -> its renderer (each reads its result files under ``benchmarks/results/``)."""

_FENCE = {".yaml": "yaml", ".yml": "yaml", ".py": "python", ".sh": "bash"}


def render_table(name: str) -> str:
    """The Markdown of table ``name`` (``KeyError`` for a name not in :data:`TABLES`)."""
    return TABLES[name]().rstrip("\n") + "\n"


def _example(path: str) -> str:
    text = (ROOT / path).read_text(encoding="utf-8").rstrip("\n")
    return f"```{_FENCE.get(Path(path).suffix, '')}\n{text}\n```\n"


def render_file(text: str, where: str = "") -> tuple[str, list[str]]:
    """``text`` with every block rendered again, and the names of the blocks that changed."""
    changed: list[str] = []

    def one(m: re.Match[str]) -> str:
        kind, name = m["kind"], m["name"]
        if kind == "table":
            if name not in TABLES:
                raise SystemExit(f"{where}: unknown table {name!r} (known: {', '.join(TABLES)})")
            body = render_table(name)
        else:
            body = _example(name)
        if body != m["body"]:
            changed.append(f"{where}: {kind} {name}")
        return m["open"] + body + m["close"]

    return BLOCK.sub(one, text), changed


def documents() -> list[Path]:
    """README.md and every Markdown page under docs/."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true",
                   help="change nothing; exit 1 when a block differs from its source")  # fmt: skip
    args = p.parse_args(argv)
    stale: list[str] = []
    for doc in documents():
        text = doc.read_text(encoding="utf-8")
        new, changed = render_file(text, str(doc.relative_to(ROOT)))
        stale += changed
        if changed and not args.check:
            doc.write_text(new, encoding="utf-8")
    for line in stale:
        print(("differs: " if args.check else "rendered: ") + line)
    return 1 if (args.check and stale) else 0


if __name__ == "__main__":
    sys.exit(main())
