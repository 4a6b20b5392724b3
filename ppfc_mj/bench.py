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

``--controller K`` (default ``ppfc``; a shipped kind or ``module:Class``) flies every one of
these runs with ``controller.kind: K`` on ``--backend`` (default ``numba``, the compiled step),
and each with ``controller.on_breach: continue``, so that every controller is timed over the
same steps (a controller that leaves the funnel would otherwise stop early).

The rows are printed as they are measured, then the paper lines and the targets (:data:`TARGETS`),
each line naming what is measured against what limit. ``ppfc-mj bench`` is a measurement, not a
gate: it exits 0 whatever the targets, unless ``--check`` asks it to exit 1 when one is missed.
It writes a JSON report only where ``--json FILE`` says (``ppfc-mj bench`` writes nothing by
default; ``python benchmarks/bench_speed.py`` writes ``benchmarks/results/speed.json`` of its
checkout, the file the README's numbers come from).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable, Sequence
from pathlib import Path

__all__ = [
    "main",
    "formation_scenario",
    "bare_step_us",
    "closed_step_us",
    "DEFAULT_STEPS",
    "TARGETS",
    "COMMAND",
    "HELP",
    "DESCRIPTION",
    "EPILOG",
]

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_STEPS = {4: 10000, 16: 5000, 64: 2000, 256: 500, 1024: 500}
TARGETS = {"ratio_n4": 2.5, "ratio_n64": 1.5, "recording_overhead": 0.20, "paper_end_to_end_s": 3.0,
           "ratio_world_n4": 3.0}  # fmt: skip
"""Speed targets (upper limits): closed-loop over bare ``mj_step`` time per physics step at 4 and
64 drones; ``write_recording()`` time over ``simulate()`` time of paper.yaml's 40 s run; seconds
for ``ppfc-mj run scenarios/paper.yaml`` in a fresh process; with ``--world`` (every world
effect on), closed loop over bare ``mj_step`` at 4 drones."""
WORLD = {"truth": {"wind": {"mean": [2, 0, 0], "turbulence": {"intensity": "moderate"},
                            "gusts": [{"time": 0.5, "duration": 1, "amplitude": [0, 3, 0]}]},
                   "downwash": True},
         "faults": [{"drone": 1, "rotor": 0, "time": 0.5, "thrust_factor": 1.0}],
         "communication": {"delay": 0.05, "loss": 0.2, "rate": 50}}  # fmt: skip
"""``--world``: wind, turbulence, a gust, downwash, a rotor fault (factor 1: a weaker rotor makes
the paper's drones diverge in a second) and a 50 ms, 20 %, 50 Hz channel (docs/scenarios.md)."""
EXIT_MEASURED, EXIT_MISSED = 0, 1

COMMAND = "bench"
HELP = "measure the closed loop against bare mj_step (N = 4, 16, 64 drones)"
DESCRIPTION = (
    "Speed benchmark (ppfc_mj.bench): bare mj_step, the closed loop and the closed loop with "
    "the recording, per physics step, for both rotor routes on generated grids of paper drones; "
    "then paper.yaml's 40 s run, `ppfc-mj run scenarios/paper.yaml` end to end and the kernel's "
    "compile time (skipped by --quick). Prints a table and the speed targets, each naming what "
    "is measured against what limit; writes the report as JSON where --json says."
)
EPILOG = (
    "Exit status: 0 after measuring, whatever the targets (a measurement, not a gate); with "
    "--check, 1 when a measured target is missed; 2 a bad --controller. --controller K times "
    "the closed loop of controller K (ppfc, another shipped kind, or module:Class) on the same "
    "runs. Targets: closed/bare <= 2.5x at 4 drones and "
    "<= 1.5x at 64 (--world: <= 3x at 4); recording <= +20 % of the closed loop on paper.yaml "
    "(40 s); paper.yaml end to end <= 3 s."
)


def formation_scenario(n: int, route: str, steps: int, backend: str = "numba",
                       controller: str = "ppfc", world: bool = False,
                       coupling: str | None = None):  # fmt: skip
    """``n`` paper drones in a grid on the paper's helix, flown by ``controller`` on ``backend``
    with ``coupling`` (None: the build's), never stopped by a breach; ``world``: :data:`WORLD`."""
    from ppfc_mj.api import parse_scenario

    ctrl = {"kind": controller, "backend": backend, "on_breach": "continue"}
    return parse_scenario(
        {
            "name": f"bench_grid_{n}",
            "duration": steps * 0.001,
            "physics": {"timestep": 0.001, "rotor_route": route},
            "formation": {"kind": "grid", "count": n, "spacing": 1.0, "topology": "nearest"},
            "controller": ctrl if coupling is None else {**ctrl, "coupling": coupling},
            **(WORLD if world else {}),
        }
    )


def controller_overrides(controller: str = "ppfc", backend: str = "numba") -> list[str]:
    """The ``--set`` overrides that make a scenario file a benchmark run of ``controller``."""
    return [f"controller.kind={controller}", f"controller.backend={backend}",
            "controller.on_breach=continue"]  # fmt: skip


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


def _end_to_end(scenario_path: Path, repeat: int, overrides: Sequence[str] = ()) -> dict:
    """``python -m ppfc_mj.cli run SCENARIO`` in a fresh process, ``1 + repeat`` times: the first
    may compile the kernel; the fastest of the others counts."""
    sets = [arg for o in overrides for arg in ("--set", o)]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(1 + repeat):
            t0 = time.perf_counter()
            proc = subprocess.run(
                [sys.executable, "-m", "ppfc_mj.cli", "run", str(scenario_path), "--out",
                 str(Path(tmp) / "out"), "--force", "--quiet", *sets],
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
parts = make_parts(build_checked(read_scenario({path!r}, {overrides!r})))
parts.scene.reset()
t1 = time.perf_counter()
CompiledBackend(parts, np.random.default_rng(0))  # compiles or loads the kernel
print(time.perf_counter() - t1)
"""


def _kernel_compile_s(scenario_path: Path, overrides: Sequence[str] = ()) -> dict:
    """Seconds to get the kernel ready: into an empty numba cache (cold), then from it (warm)."""
    probe = _COMPILE_PROBE.format(path=str(scenario_path), overrides=list(overrides))
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
        for label in ("cold_s", "warm_s"):
            proc = subprocess.run(
                [sys.executable, "-c", probe],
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
    on_row: Callable[[dict], None] | None = None,
    controller: str = "ppfc",
    backend: str = "numba",
    world: bool = False,
) -> dict:
    """Measure; ``on_row`` sees each row as soon as it is measured (the rows take longest);
    ``world``: the rows with every world effect on (:data:`WORLD`)."""
    from ppfc_mj.api import load_scenario

    rows = []
    for n in drones:
        k = steps or DEFAULT_STEPS.get(n, max(200, 100000 // max(n, 1)))
        for route in routes:
            s = formation_scenario(n, route, k, backend, controller, world)
            bare, closed, recorded, result = _measure(s, k, repeat)
            row = {
                "drones": n,
                "route": route,
                "controller": controller,
                "backend": backend,
                "world": world,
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
            if on_row is not None:
                on_row(row)
    report: dict = {"controller": controller, "backend": backend, "world": world, "rows": rows}
    paper = ROOT / "scenarios" / "paper.yaml"
    overrides = controller_overrides(controller, backend)
    if paper.exists() and not quick:
        s = load_scenario(paper, overrides)
        bare, closed, recorded, result = _measure(s, 5000, repeat)
        report["paper"] = {
            "steps": result.steps, "bare_us": round(bare, 2), "closed_us": round(closed, 2),
            "ratio": round(closed / bare, 3),
            "recorded_us": None if recorded is None else round(recorded, 2),
            "recording_overhead": None if recorded is None else round(recorded / closed - 1, 3),
            "closed_loop_s": round(closed * result.steps * 1e-6, 3),
        }  # fmt: skip
        report["paper_end_to_end"] = _end_to_end(paper, max(1, repeat), overrides)
        if backend == "numba":
            report["kernel_compile"] = _kernel_compile_s(paper, overrides)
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


def _target(what: str, value: float, target: float, unit: str) -> dict:
    return {"measures": what, "value": value, "target": target, "unit": unit,
            "met": value <= target}  # fmt: skip


def _targets(report: dict) -> dict:
    """Each target that this report measured: what, value, limit, unit and whether it is met.

    The recording target is paper.yaml's (its 40 s run); the rows' recording overheads are not
    compared with it (their runs are 0.5-10 s long, where the recording's fixed cost weighs more),
    so ``--quick`` leaves it unmeasured.
    """
    rows = {(r["drones"], r["route"]): r for r in report["rows"]}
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
    if "paper" in report and report["paper"]["recording_overhead"] is not None:
        steps = report["paper"]["steps"]
        what = (
            f"recording overhead on paper.yaml ({steps} steps): write_recording() time / "
            "simulate() time"
        )
        v = report["paper"]["recording_overhead"]
        out["recording_overhead_paper"] = _target(what, v, TARGETS["recording_overhead"], "%")
    if "paper_end_to_end" in report:
        v = round(report["paper_end_to_end"]["wall_s"], 2)
        what = f"`ppfc-mj run scenarios/paper.yaml` ({name}) in a fresh process, wall time"
        out["paper_end_to_end_s"] = _target(what, v, TARGETS["paper_end_to_end_s"], "s")
    return out


_HEADER = (
    f"{'N':>4} {'route':<9} {'bare us':>9} {'closed us':>10} {'ratio':>6} {'us/drone':>8} "
    f"{'+record us':>11} {'rec +%':>7} {'RTF':>7}"
)
_LEGEND = (
    "Per physics step: bare = mj_step alone; closed = the closed loop; ratio = closed / bare; "
    "+record = closed plus write_recording() time per step; rec +% = write_recording() time / "
    "closed-loop time of that row's run (its steps). The recording has a fixed cost per run "
    "(the summary, the blueprint, the file), so these short runs show far more than paper.yaml's "
    "40 s run, which the recording target uses. RTF = simulated time / wall time."
)
_RUN_EXIT = {0: "safe", 1: "unsafe", 2: "bad input", 3: "diverged", 4: "internal error"}


def _format_row(r: dict) -> str:
    rec = "-" if r["recorded_us"] is None else f"{r['recorded_us']:.1f}"
    over = "-" if r["recording_overhead"] is None else f"{100 * r['recording_overhead']:.1f}"
    return (
        f"{r['drones']:>4} {r['route']:<9} {r['bare_us']:>9.1f} {r['closed_us']:>10.1f} "
        f"{r['ratio']:>6.2f} {r['closed_us'] / r['drones']:>8.2f} {rec:>11} {over:>7} "
        f"{r['real_time_factor']:>7.1f}"
    )


def _format_target(t: dict) -> str:
    if t["unit"] == "%":
        value, limit = f"+{100 * t['value']:.1f} %", f"+{100 * t['target']:g} %"
    elif t["unit"] == "x":
        value, limit = f"{t['value']:.2f}x", f"{t['target']:g}x"
    else:
        value, limit = f"{t['value']:.2f} {t['unit']}", f"{t['target']:g} {t['unit']}"
    return f"  {t['measures']}: {value} (target <= {limit}): {'met' if t['met'] else 'MISSED'}"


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


def add_arguments(p: argparse.ArgumentParser, default_json: Path | None = None) -> None:
    where = "none, nothing is written" if default_json is None else str(default_json)
    p.add_argument(
        "--json", type=Path, default=default_json, metavar="FILE",
        help=f"also write the report as JSON to FILE (default: {where})",
    )  # fmt: skip
    p.add_argument(
        "--drones", type=int, nargs="+", default=[4, 16, 64],
        help="drone counts (default 4 16 64; 256 and 1024 take minutes on the actuator route)",
    )  # fmt: skip
    p.add_argument("--routes", nargs="+", default=["actuators", "wrench"],
                   choices=["actuators", "wrench"], help="rotor routes (default both)")  # fmt: skip
    p.add_argument(
        "--steps", type=int, default=None,
        help="physics steps per row (default by drone count: "
        + ", ".join(f"{n}: {k}" for n, k in DEFAULT_STEPS.items()) + ")",
    )  # fmt: skip
    p.add_argument("--repeat", type=int, default=3, help="alternate runs; the fastest counts")
    p.add_argument(
        "--controller", default="ppfc", metavar="KIND",
        help="the controller of every closed loop: a shipped kind or module:Class (default ppfc)",
    )  # fmt: skip
    p.add_argument(
        "--backend", default="numba", choices=["numba", "numpy"],
        help="controller.backend of every run (default numba, the compiled step)",
    )  # fmt: skip
    p.add_argument(
        "--world", action="store_true",
        help="every row with every world effect on (wind, downwash, a fault, a lossy channel)",
    )  # fmt: skip
    p.add_argument(
        "--quick",
        action="store_true",
        help="skip the paper scenario, the end-to-end run and the compile time",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="exit 1 when a measured target is missed (default: exit 0, a measurement)",
    )


def run_from_args(args: argparse.Namespace) -> int:
    """Measure, print each row as it comes, then the rest; exit status per ``--check``."""
    printed = []

    def show(row: dict) -> None:
        if not printed:
            world = ", every world effect (--world)" if args.world else ""
            print(f"closed loop: controller {args.controller}, backend {args.backend}{world}",
                  flush=True)  # fmt: skip
            print(_HEADER, flush=True)
        printed.append(row)
        print(_format_row(row), flush=True)

    report = run_benchmark(
        args.drones, args.routes, args.steps, quick=args.quick, repeat=args.repeat, on_row=show,
        controller=args.controller, backend=args.backend, world=args.world,
    )  # fmt: skip
    print_report(report, rows=False)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {args.json}")
    missed = [name for name, t in report["targets"].items() if not t["met"]]
    if args.check:
        if missed:
            print(f"--check: {len(missed)} target(s) missed: {', '.join(missed)}; exit 1")
            return EXIT_MISSED
        print("--check: every measured target met; exit 0")
        return EXIT_MEASURED
    print(
        f"exit 0: a measurement, not a gate ({len(missed)} target(s) missed; --check exits 1 "
        "on a missed target)"
    )
    return EXIT_MEASURED


def main(argv: Sequence[str] | None = None, default_json: Path | None = None) -> int:
    p = argparse.ArgumentParser(description=DESCRIPTION, epilog=EPILOG)
    add_arguments(p, default_json)
    return run_from_args(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
