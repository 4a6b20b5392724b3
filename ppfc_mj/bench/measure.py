"""The measurements of ``ppfc-mj bench``: bare ``mj_step``, the closed loop, the recording,
paper.yaml end to end and the kernel's compile time (see :mod:`ppfc_mj.bench`)."""

from __future__ import annotations

import copy
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from ppfc_mj.bench.report import _targets

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_STEPS = {4: 10000, 16: 5000, 64: 2000, 256: 500, 1024: 500}
WORLD = {"truth": {"wind": {"mean": [2, 0, 0], "turbulence": {"intensity": "moderate"},
                            "gusts": [{"time": 0.5, "duration": 1, "amplitude": [0, 3, 0]}]},
                   "downwash": True},
         "faults": [{"drone": 1, "rotor": 0, "time": 0.5, "thrust_factor": 1.0}],
         "communication": {"delay": 0.05, "loss": 0.2, "rate": 50}}  # fmt: skip
"""``--world``: wind, turbulence, a gust, downwash, a rotor fault (factor 1: a weaker rotor makes
the paper's drones diverge in a second) and a 50 ms, 20 %, 50 Hz channel (docs/scenarios.md)."""
EXIT_MEASURED, EXIT_MISSED = 0, 1


def formation_scenario(n: int, route: str, steps: int, backend: str = "numba",
                       controller: str = "ppfc", world: bool = False,
                       coupling: str | None = None, engine: str = "auto",
                       overrides: Sequence[str] = (), estimator: str | None = None):  # fmt: skip
    """``n`` paper drones in a grid on the paper's helix, flown by ``controller`` on ``backend``
    with ``coupling`` (None: the build's) on ``engine`` (``controller.engine``), never stopped by
    a breach; ``world``: :data:`WORLD`; ``overrides``: ``KEY=VALUE`` as ``--set`` spells them;
    ``estimator``: ``estimator.kind`` (None: the truth)."""
    from ppfc_mj.api import parse_scenario
    from ppfc_mj.scenario.load import apply_assignments

    ctrl = {"kind": controller, "backend": backend, "on_breach": "continue", "engine": engine}
    data = copy.deepcopy({
        "name": f"bench_grid_{n}",
        "duration": steps * 0.001,
        "physics": {"timestep": 0.001, "rotor_route": route},
        "formation": {"kind": "grid", "count": n, "spacing": 1.0, "topology": "nearest"},
        "controller": ctrl if coupling is None else {**ctrl, "coupling": coupling},
        **(WORLD if world else {}),
        **({"estimator": {"kind": estimator}} if estimator else {}),
    })  # fmt: skip
    apply_assignments(data, overrides, "the benchmark's generated grid")
    return parse_scenario(data)


def _estimator_cost(n: int, route: str, k: int, controller: str, world: bool, kind: str,
                    repeat: int, overrides: Sequence[str] = ()) -> dict:  # fmt: skip
    """The closed loop with the estimator ``kind`` and without it on the numpy loop (the one that
    flies estimators), alternately, the fastest of ``repeat`` each: us per step and ratio. The
    estimator is its compiled twin (what ``controller.backend: numba`` flies) and, in the
    ``estimator_numpy_*`` entries, the numpy filter (``controller.backend: numpy``); the
    controller is the numpy loop's in all three."""
    with_it = formation_scenario(n, route, k, "numba", controller, world,
                                 overrides=overrides, estimator=kind)  # fmt: skip
    with_numpy = formation_scenario(n, route, k, "numpy", controller, world,
                                    overrides=overrides, estimator=kind)  # fmt: skip
    without = formation_scenario(n, route, k, "numpy", controller, world, overrides=overrides)
    a, b, c = [], [], []
    for _ in range(repeat):
        a.append(closed_step_us(with_it)[0])
        b.append(closed_step_us(without)[0])
        c.append(closed_step_us(with_numpy)[0])
    fast_a, fast_b, fast_c = min(a), min(b), min(c)
    return {
        "estimator": kind,
        "estimator_us": round(fast_a, 2),
        "estimator_base_us": round(fast_b, 2),
        "estimator_ratio": round(fast_a / fast_b, 3),
        "estimator_numpy_us": round(fast_c, 2),
        "estimator_numpy_ratio": round(fast_c / fast_b, 3),
    }


def controller_overrides(controller: str = "ppfc", backend: str = "numba") -> list[str]:
    """The ``--set`` overrides that make a scenario file a benchmark run of ``controller``."""
    return [f"controller.kind={controller}", f"controller.backend={backend}",
            "controller.on_breach=continue"]  # fmt: skip


def bare_step_us(scenario, steps: int, compiled: bool = False) -> float:
    """``mj_step`` alone on the scenario's compiled scene, constant hover thrust, us per step:
    from a Python loop, or (``compiled``) from compiled code without the GIL, as the callback
    engine calls it (:func:`ppfc_mj.sim.callback.fly_bare`)."""
    import mujoco
    import numpy as np

    from ppfc_mj.runspec import build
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
    if compiled:
        from ppfc_mj.sim.callback import fly_bare

        fly_bare(m, d, min(100, steps))
        t0 = time.perf_counter()
        fly_bare(m, d, steps)
        return (time.perf_counter() - t0) / steps * 1e6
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


def _measure(scenario, steps: int, repeat: int, also=None) -> tuple:
    """Fastest bare and closed step of ``repeat`` alternate runs, and the recorded step; with
    ``also`` (the same run on the callback engine), its fastest closed step too, alternating."""
    bare, closed, other = [], [], []
    for _ in range(repeat):
        bare.append(bare_step_us(scenario, steps))
        c, result = closed_step_us(scenario)
        closed.append(c)
        if also is not None:
            other.append(closed_step_us(also)[0])
    measured = min(bare), min(closed), _recorded_us(result, min(closed)), result
    return (*measured, min(other)) if also is not None else measured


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


def row_steps(n: int, steps: int | None, duration: float | None) -> int:
    """Physics steps of a row of ``n`` drones: ``steps``, else ``duration`` s at 1 kHz, else
    :data:`DEFAULT_STEPS`."""
    if steps:
        return steps
    if duration is not None:
        return max(1, round(duration / 0.001))
    return DEFAULT_STEPS.get(n, max(200, 100000 // max(n, 1)))


def flight_overrides(seed: int | None, overrides: Sequence[str]) -> list[str]:
    """``--seed`` and ``--set`` as the ``KEY=VALUE`` overrides of every run measured."""
    return [*([f"seed={seed}"] if seed is not None else []), *overrides]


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
    *,
    seed: int | None = None,
    duration: float | None = None,
    overrides: Sequence[str] = (),
    estimator: str | None = None,
) -> dict:
    """Measure; ``on_row`` sees each row as soon as it is measured (the rows take longest);
    ``world``: the rows with every world effect on (:data:`WORLD`); ``seed`` and
    ``overrides`` (``KEY=VALUE``) change every run; ``duration`` (s) sets the physics steps of
    every row unless ``steps`` does, and the paper run's duration; ``estimator``: each row also
    measures the closed loop with that ``estimator.kind`` against the loop without it."""
    from ppfc_mj.api import load_scenario

    sets = flight_overrides(seed, overrides)
    rows = []
    for n in drones:
        k = row_steps(n, steps, duration)
        for route in routes:
            s = formation_scenario(n, route, k, backend, controller, world, engine="loop",
                                   overrides=sets)  # fmt: skip
            cb = None
            if backend == "numba":  # the same run on the callback engine, in the same repeats
                also = formation_scenario(n, route, k, backend, controller, world, None, "callback",
                                          overrides=sets)  # fmt: skip
                bare, closed, recorded, result, cb = _measure(s, k, repeat, also)
            else:
                bare, closed, recorded, result = _measure(s, k, repeat)
            row = {
                "drones": n,
                "route": route,
                "controller": controller,
                "backend": backend,
                "engine": "python",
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
            if estimator:
                row.update(_estimator_cost(n, route, k, controller, world, estimator, repeat, sets))
            rows.append(row)
            if cb is not None:  # the callback engine's row: no recording measured
                rtf = round(s.physics.timestep / (cb * 1e-6), 1)
                rows.append({**row, "engine": "callback", "closed_us": round(cb, 2),
                             "ratio": round(cb / bare, 3), "closed_us_per_drone": round(cb / n, 3),
                             "recorded_us": None, "recording_overhead": None,
                             "real_time_factor": rtf})  # fmt: skip
            if on_row is not None:
                for r in rows[-2 if cb is not None else -1 :]:
                    on_row(r)
    report: dict = {"controller": controller, "backend": backend, "world": world, "rows": rows,
                    "estimator": estimator}  # fmt: skip
    paper = ROOT / "scenarios" / "paper.yaml"
    overrides = [*controller_overrides(controller, backend), *sets]
    if duration is not None:
        overrides.append(f"duration={duration}")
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
    from ppfc_mj.provenance import machine

    report["machine"] = machine()
    return report
