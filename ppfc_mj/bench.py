"""Speed benchmark: bare ``mj_step`` against the closed loop, with and without the recording.

For each drone count and rotor route, in one process, on the same compiled scene:

- ``bare``: ``mujoco.mj_step`` alone with constant rotor commands (hover thrust in ``ctrl`` on
  the actuator route, the same hover wrench in ``xfrc_applied`` on the wrench route);
- ``closed``: the whole closed loop per physics step (:func:`ppfc_mj.simulate`, controller
  every step, plant, result arrays; its ``wall_time_s``, so scene building and the kernel's
  compilation are not counted);
- ``recorded``: ``closed`` plus :func:`ppfc_mj.record.write_recording` of that run (which
  computes the run's summary first), per step.

``bare`` and ``closed`` are measured alternately ``--repeat`` times and the fastest of each is
kept: on a shared 2-core machine the minimum is the cost of the work, the rest is other load.

The scenario for ``N`` drones is a generated grid (``ppfc_mj.formations``, nearest-neighbour
graph, 1 m spacing) of the paper's drones on the paper's helix. Also measured: the paper
scenario's closed loop over its full 40 s and ``ppfc-mj run scenarios/paper.yaml`` end to end in
a fresh process (process start and recording included), and the kernel's compile time (cold,
into an empty numba cache) and load time (warm). Run it as ``ppfc-mj bench`` or
``python benchmarks/bench_speed.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

__all__ = ["main", "formation_scenario", "bare_step_us", "closed_step_us", "DEFAULT_STEPS"]

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_STEPS = {4: 10000, 16: 5000, 64: 2000, 256: 500, 1024: 500}
DEFAULT_JSON = Path("benchmarks") / "results" / "speed.json"
TARGETS = {"ratio_n4": 2.5, "ratio_n64": 1.5, "recording_overhead": 0.20, "paper_end_to_end_s": 3.0}


def formation_scenario(n: int, route: str, steps: int, backend: str = "numba"):
    """The benchmark scenario: ``n`` paper drones in a grid on the paper's helix."""
    from ppfc_mj.api import parse_scenario

    return parse_scenario(
        {
            "name": f"bench_grid_{n}",
            "duration": steps * 0.001,
            "physics": {"timestep": 0.001, "rotor_route": route},
            "formation": {"kind": "grid", "count": n, "spacing": 1.0, "topology": "nearest"},
            "controller": {"backend": backend},
        }
    )


def bare_step_us(scenario, steps: int) -> float:
    """``mj_step`` alone on the scenario's compiled scene, constant hover thrust, us per step."""
    import mujoco
    import numpy as np

    from ppfc_mj.build import build
    from ppfc_mj.sim.parts import make_scene

    scene = make_scene(build(scenario))
    scene.reset()
    hover = np.broadcast_to(scene.hover_thrust[:, None], (scene.n_drones, 4))
    if scene.rotor_route == "actuators":
        scene.data.ctrl[:] = hover.ravel()
    else:  # the same rotor forces as an external wrench, fixed in the world frame
        w = np.einsum("nk,nkj->nj", hover, scene.rotor_wrench)
        scene.data.xfrc_applied[scene.body_ids] = w
    m, d = scene.model, scene.data
    for _ in range(min(100, steps)):
        mujoco.mj_step(m, d)
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    return (time.perf_counter() - t0) / steps * 1e6


def closed_step_us(scenario) -> tuple[float, object]:
    """The closed loop's wall time per physics step (``RunResult.wall_time_s``), us."""
    from ppfc_mj.api import simulate

    result = simulate(scenario, progress=False)
    return result.wall_time_s / max(1, result.steps) * 1e6, result


def _measure(scenario, steps: int, repeat: int) -> tuple[float, float, float | None, object]:
    """Fastest bare and closed step of ``repeat`` alternate runs, and the recorded step."""
    bare, closed = [], []
    for _ in range(repeat):
        bare.append(bare_step_us(scenario, steps))
        c, result = closed_step_us(scenario)
        closed.append(c)
    return min(bare), min(closed), _recorded_us(result, min(closed)), result


def _recorded_us(result, closed: float) -> float | None:
    try:
        from ppfc_mj.record import write_recording
    except ImportError:  # the recording module is optional for this benchmark
        return None
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        write_recording(result, Path(tmp) / "recording.rrd")
        record_s = time.perf_counter() - t0
    return closed + record_s / max(1, result.steps) * 1e6


def _end_to_end(scenario_path: Path, repeat: int) -> dict:
    """``python -m ppfc_mj.cli run SCENARIO`` in a fresh process, ``1 + repeat`` times: the first
    may compile the kernel; the fastest of the others counts."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(1 + repeat):
            t0 = time.perf_counter()
            proc = subprocess.run(
                [sys.executable, "-m", "ppfc_mj.cli", "run", str(scenario_path), "--out",
                 str(Path(tmp) / "out"), "--force", "--quiet"],
                env=env, capture_output=True, text=True,
            )  # fmt: skip
            times.append(time.perf_counter() - t0)
    return {"scenario": str(scenario_path), "wall_s": min(times[1:]), "first_wall_s": times[0],
            "exit_code": proc.returncode}  # fmt: skip


_COMPILE_PROBE = """
import time
import numpy as np
from ppfc_mj.api import build_checked
from ppfc_mj.scenario import read_scenario
from ppfc_mj.sim.parts import make_parts
from ppfc_mj.sim.compiled import CompiledBackend
parts = make_parts(build_checked(read_scenario({path!r})))
parts.scene.reset()
t1 = time.perf_counter()
CompiledBackend(parts, np.random.default_rng(0))  # compiles or loads the kernel
print(time.perf_counter() - t1)
"""


def _kernel_compile_s(scenario_path: Path) -> dict:
    """Seconds to get the kernel ready: into an empty numba cache (cold), then from it (warm)."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
        for label in ("cold_s", "warm_s"):
            proc = subprocess.run(
                [sys.executable, "-c", _COMPILE_PROBE.format(path=str(scenario_path))],
                env=env, capture_output=True, text=True,
            )  # fmt: skip
            out[label] = (
                float(proc.stdout.strip().splitlines()[-1]) if proc.returncode == 0 else None
            )
    return out


def run_benchmark(
    drones: Sequence[int],
    routes: Sequence[str],
    steps: int | None,
    quick: bool = False,
    repeat: int = 3,
) -> dict:
    from ppfc_mj.api import load_scenario

    rows = []
    for n in drones:
        k = steps or DEFAULT_STEPS.get(n, max(200, 100000 // max(n, 1)))
        for route in routes:
            s = formation_scenario(n, route, k)
            bare, closed, recorded, result = _measure(s, k, repeat)
            row = {
                "drones": n,
                "route": route,
                "steps": k,
                "bare_us": round(bare, 2),
                "closed_us": round(closed, 2),
                "ratio": round(closed / bare, 3),
                "closed_us_per_drone": round(closed / n, 3),
                "recorded_us": None if recorded is None else round(recorded, 2),
                "recording_overhead": None if recorded is None else round(recorded / closed - 1, 3),
                "real_time_factor": round(s.physics.timestep / (closed * 1e-6), 1),
                "status": result.status,
            }
            rows.append(row)
            print(_format_row(row), flush=True)
    report: dict = {"rows": rows}
    paper = ROOT / "scenarios" / "paper.yaml"
    if paper.exists() and not quick:
        s = load_scenario(paper)
        bare, closed, recorded, result = _measure(s, 5000, repeat)
        report["paper"] = {
            "steps": result.steps, "bare_us": round(bare, 2), "closed_us": round(closed, 2),
            "ratio": round(closed / bare, 3),
            "recorded_us": None if recorded is None else round(recorded, 2),
            "recording_overhead": None if recorded is None else round(recorded / closed - 1, 3),
            "closed_loop_s": round(closed * result.steps * 1e-6, 3),
        }  # fmt: skip
        report["paper_end_to_end"] = _end_to_end(paper, max(1, repeat))
        report["kernel_compile"] = _kernel_compile_s(paper)
    report["targets"] = _targets(report)
    report["machine"] = {
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "mujoco": _version("mujoco"),
        "numba": _version("numba"),
        "numpy": _version("numpy"),
    }
    return report


def _version(module: str) -> str:
    try:
        return __import__(module).__version__
    except ImportError:
        return "missing"


def _targets(report: dict) -> dict:
    rows = {(r["drones"], r["route"]): r for r in report["rows"]}
    out = {}
    for n, key in ((4, "ratio_n4"), (64, "ratio_n64")):
        for route in ("actuators", "wrench"):
            if (n, route) in rows:
                ratio = rows[(n, route)]["ratio"]
                out[f"{key}_{route}"] = {"value": ratio, "target": TARGETS[key],
                                         "met": ratio <= TARGETS[key]}  # fmt: skip
    over = [r["recording_overhead"] for r in report["rows"] if r["recording_overhead"] is not None]
    if "paper" in report and report["paper"]["recording_overhead"] is not None:
        v = report["paper"]["recording_overhead"]
        out["recording_overhead_paper"] = {"value": v, "target": TARGETS["recording_overhead"],
                                           "met": v <= TARGETS["recording_overhead"]}  # fmt: skip
    elif over:
        v = max(over)
        out["recording_overhead_max"] = {"value": v, "target": TARGETS["recording_overhead"],
                                         "met": v <= TARGETS["recording_overhead"]}  # fmt: skip
    if "paper_end_to_end" in report:
        v = report["paper_end_to_end"]["wall_s"]
        out["paper_end_to_end_s"] = {"value": round(v, 2), "target": TARGETS["paper_end_to_end_s"],
                                     "met": v <= TARGETS["paper_end_to_end_s"]}  # fmt: skip
    return out


_HEADER = (
    f"{'N':>4} {'route':<9} {'bare us':>9} {'closed us':>10} {'ratio':>6} {'us/drone':>8} "
    f"{'+record us':>11} {'rec +%':>7} {'RTF':>7}"
)


def _format_row(r: dict) -> str:
    rec = "-" if r["recorded_us"] is None else f"{r['recorded_us']:.1f}"
    over = "-" if r["recording_overhead"] is None else f"{100 * r['recording_overhead']:.1f}"
    return (
        f"{r['drones']:>4} {r['route']:<9} {r['bare_us']:>9.1f} {r['closed_us']:>10.1f} "
        f"{r['ratio']:>6.2f} {r['closed_us'] / r['drones']:>8.2f} {rec:>11} {over:>7} "
        f"{r['real_time_factor']:>7.1f}"
    )


def print_report(report: dict) -> None:
    print(_HEADER)
    for r in report["rows"]:
        print(_format_row(r))
    if "paper" in report:
        p = report["paper"]
        rec = p["recording_overhead"]
        print(
            f"paper.yaml (4 drones, {p['steps']} steps): bare {p['bare_us']:.1f} us, closed "
            f"{p['closed_us']:.1f} us ({p['ratio']:.2f}x), closed loop {p['closed_loop_s']:.2f} s"
            + ("" if rec is None else f", recording +{100 * rec:.1f} %")
        )
    if "paper_end_to_end" in report:
        e = report["paper_end_to_end"]
        print(
            f"ppfc-mj run scenarios/paper.yaml end to end: {e['wall_s']:.2f} s "
            f"(first run {e['first_wall_s']:.2f} s, exit {e['exit_code']})"
        )
    if "kernel_compile" in report:
        c = report["kernel_compile"]
        print(f"kernel: compile (cold cache) {c['cold_s']} s, load (warm cache) {c['warm_s']} s")
    for name, t in report["targets"].items():
        print(f"target {name}: {t['value']} (<= {t['target']}) {'met' if t['met'] else 'MISSED'}")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", type=Path, default=DEFAULT_JSON, help=f"default {DEFAULT_JSON}")
    p.add_argument(
        "--drones", type=int, nargs="+", default=[4, 16, 64],
        help="drone counts (default 4 16 64; 256 and 1024 take minutes on the actuator route)",
    )  # fmt: skip
    p.add_argument("--routes", nargs="+", default=["actuators", "wrench"],
                   choices=["actuators", "wrench"])  # fmt: skip
    p.add_argument("--steps", type=int, default=None, help="physics steps per measurement")
    p.add_argument("--repeat", type=int, default=3, help="alternate runs; the fastest counts")
    p.add_argument(
        "--quick",
        action="store_true",
        help="skip the paper scenario, the end-to-end run and the compile time",
    )


def run_from_args(args: argparse.Namespace) -> int:
    report = run_benchmark(
        args.drones, args.routes, args.steps, quick=args.quick, repeat=args.repeat
    )
    print()
    print_report(report)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.json}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(p)
    return run_from_args(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
