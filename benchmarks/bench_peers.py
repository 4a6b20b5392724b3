"""ppfc-mj beside its peers on one machine: 4 drones a world, 1 kHz physics, one world and many.

For each world count W (``--worlds``, default 1, 16, 64, 256), each row running a few
seconds (``--duration``), the fastest of ``--repeat`` (default 2) runs:

- ppfc-mj: ``ppfc_mj.sim.batch.run_batch`` of W copies of ``scenarios/paper_safe.yaml`` on
  ``--threads`` threads (default 2), the callback engine: the PPF controller with its observers
  and networks every physics step, MuJoCo rigid bodies with per-rotor actuators and contacts
  between the drones, 100 Hz logging and the safety bookkeeping. W = 1 is one world alone.
  A short probe of the same W sizes each world's flight so that flying takes about
  ``--duration`` s, but at least 2 s simulated a world (a flight has fixed costs of its own:
  256 worlds of 0.25 s each flew at about half the rate of 2 s flights). world-steps/s = W x
  physics steps / the threads' time flying (inside ``World.fly``, summed over the worlds,
  divided by the threads); beside it the same over the
  wall time of the whole ``run_batch``, which also builds each world's MuJoCo model and buffers
  in its thread and reads its result out (``outside_flight_ms_per_world``). Building the specs
  is timed apart, and so is the first call (the kernel's compile, or its load from numba's
  cache). Beside it, bare ``mj_step`` of the same scene (hover thrust held constant, one
  thread: ``ppfc_mj.bench.measure.bare_step_us``).
- Crazyflow (where it is installed): ``crazyflow.sim.Sim(n_worlds=W, n_drones=4, freq=1000,
  state_freq=100, control=Control.state, device="cpu")``; every cycle ``state_control`` with
  a (W, 4, 16) hover setpoint 1 m above each drone's start, then ``step(10)``; timed after a
  first cycle (the JIT compile, timed apart like the ``Sim`` construction), the clock read
  after ``jax.block_until_ready``.
- gym-pybullet-drones: where it is installed its version is recorded (this script has no
  runner for it); where not, the reason.

A peer that is not installed is reported so, not measured; the script does not fail. The peers
are an optional extra (``peers``) that pulls in JAX and ``mujoco-mjx``, which may move the
MuJoCo version; install them in a virtual environment of their own, never the project's::

    python -m venv ~/venv-peers && ~/venv-peers/bin/pip install -e '.[peers]'
    ~/venv-peers/bin/python benchmarks/bench_peers.py                     # both sides
    python benchmarks/bench_peers.py --worlds 1,64 --duration 2 --out /tmp/peers.json

Writes ``benchmarks/results/peers.json`` (``--out``): the rows, what each simulator simulates,
the machine (CPU model, cores, load averages before and after), Python and the version of every
installed package. ``python benchmarks/render_docs.py`` renders it into docs/speed.md. On a
shared machine absolute rates vary by tens of percent: compare rows measured in one run.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout without installing

SCENE = ROOT / "scenarios" / "paper_safe.yaml"
OUT = ROOT / "benchmarks" / "results" / "peers.json"
RATE_HZ = 1000
MIN_FLIGHT_S = 2.0  # each world flies at least this long: a flight has fixed costs of its own
DRONES = 4
KEY_PACKAGES = (
    "mujoco",
    "mujoco-mjx",
    "numpy",
    "numba",
    "llvmlite",
    "ppfc-mj",
    "crazyflow",
    "jax",
    "jaxlib",
    "flax",
    "gym-pybullet-drones",
    "pybullet",
)
PYBULLET_REASON = (
    "not installed; `pip install gym-pybullet-drones` finds no distribution on the package "
    "registry this machine reaches (tried 2026-12-24, in the peers' virtual environment)"
)

__all__ = ["measure_ppfc", "measure_crazyflow", "pybullet_status", "conditions", "main"]


def _installed(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def _commit(where: Path) -> str | None:
    """The git commit of the checkout at ``where`` (``+dirty`` with changes), else None."""
    try:
        head = subprocess.run(
            ["git", "-C", str(where), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
        dirty = subprocess.run(
            ["git", "-C", str(where), "status", "--porcelain", "--", "."],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def conditions() -> dict[str, Any]:
    """The machine and the environment: CPU model, cores, platform, Python, every package."""
    model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.lower().startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        model = platform.processor() or "unknown"
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count()
    packages = {d.metadata["Name"]: d.version for d in metadata.distributions()}
    return {
        "machine": {
            "cpu_model": model,
            "cpus": cores,
            "platform": platform.platform(),
            "python": platform.python_version(),
            "executable": sys.executable,
            "xla_flags": os.environ.get("XLA_FLAGS"),
            "scipy_array_api": os.environ.get("SCIPY_ARRAY_API"),
        },
        "versions": {
            "python": platform.python_version(),
            **{k: _installed(k) for k in KEY_PACKAGES},
        },
        "packages": dict(sorted(packages.items(), key=lambda kv: kv[0].lower())),
    }


# ppfc-mj ------------------------------------------------------------------------------------


def _specs(worlds: int, duration_s: float) -> list:
    from ppfc_mj.api import build_checked
    from ppfc_mj.scenario import read_scenario

    scenario = read_scenario(SCENE, [f"duration={duration_s!r}", "controller.engine=callback"])
    return [build_checked(scenario) for _ in range(worlds)]


def _bare_step_us(steps: int, repeat: int = 5) -> dict[str, Any]:
    """Bare ``mj_step`` of paper_safe's scene (``ppfc_mj.bench.measure.bare_step_us``: each
    rotor at the hover thrust, one thread), the fastest of ``repeat`` runs of ``steps`` steps."""
    from ppfc_mj.bench.measure import bare_step_us
    from ppfc_mj.scenario import read_scenario
    from ppfc_mj.sim.parts import make_scene

    scenario = read_scenario(SCENE, ["duration=1.0"])
    best = min(bare_step_us(scenario, steps) for _ in range(repeat))
    model = make_scene(_specs(1, 1.0)[0]).model
    return {
        "us_per_step": round(best, 3),
        "world_steps_per_s": round(1e6 / best, 1),
        "steps": steps,
        "bodies": model.nbody,
        "geoms": model.ngeom,
        "actuators": model.nu,
    }


def _batch(worlds: int, duration_s: float, threads: int) -> dict[str, Any]:
    from ppfc_mj.sim.batch import batch_unsupported, run_batch

    t0 = time.perf_counter()
    specs = _specs(worlds, duration_s)
    build = time.perf_counter() - t0
    refused = {r for s in specs if (r := batch_unsupported(s)) is not None}
    if refused:
        raise RuntimeError(f"run_batch cannot fly paper_safe.yaml here: {refused}")
    flown: list[tuple[float, int, str]] = []

    def done(k: int, result) -> None:
        flown.append((result.wall_time_s, result.steps, result.status))

    t1 = time.perf_counter()
    run_batch(specs, threads=threads, on_done=done, keep=False)
    wall = time.perf_counter() - t1
    steps = flown[0][1]
    used = min(threads, worlds)
    fly = sum(f[0] for f in flown) / used  # the threads' time inside World.fly(), per thread
    outside = max(0.0, wall - fly) * used / worlds  # a world's thread time outside fly()
    return {
        "worlds": worlds,
        "threads": used,
        "physics_steps": steps,
        "build_specs_s": round(build, 3),
        "flying_s": round(fly, 3),
        "run_batch_s": round(wall, 3),
        "world_steps_per_s": round(worlds * steps / fly, 1),
        "run_batch_world_steps_per_s": round(worlds * steps / wall, 1),
        "outside_flight_ms_per_world": round(1e3 * outside, 2),
        "statuses": sorted({f[2] for f in flown}),
    }


def measure_ppfc(
    worlds: list[int], seconds: float, threads: int, repeat: int = 1
) -> dict[str, Any]:
    """ppfc-mj's rows: ``run_batch`` of W paper_safe worlds, each row about ``seconds`` long
    (a short probe of the same W sizes it), the fastest of ``repeat``; and bare ``mj_step`` of
    the same scene."""
    if importlib.util.find_spec("ppfc_mj") is None:
        return {"not_measured": "ppfc-mj is not importable here"}
    import ppfc_mj

    t0 = time.perf_counter()
    _batch(1, 0.01, 1)  # compiles the kernel, or loads it from numba's cache
    first = time.perf_counter() - t0
    bare = _bare_step_us(max(1000, int(seconds / 5 * 3e5)))
    rows = []
    for w in worlds:
        probe = _batch(w, max(0.25, round(3e4 / w) / RATE_HZ), threads)
        rate = probe["world_steps_per_s"]  # sizes the row: flying takes about ``seconds``
        duration = max(MIN_FLIGHT_S, round(seconds * rate / w) / RATE_HZ)
        tries = [_batch(w, duration, threads) for _ in range(repeat)]
        row = max(tries, key=lambda r: r["world_steps_per_s"])
        row["world_steps_per_s_each"] = [r["world_steps_per_s"] for r in tries]
        rows.append(row)
        print(
            f"ppfc-mj    W = {w:4d}: {row['world_steps_per_s']:11.0f} world-steps/s "
            f"flying ({row['physics_steps']} steps a world, {row['flying_s']} s; run_batch "
            f"{row['run_batch_world_steps_per_s']:.0f} in {row['run_batch_s']} s; specs built "
            f"in {row['build_specs_s']} s)",
            flush=True,
        )
    print(f"bare mj_step: {bare['us_per_step']} us/step", flush=True)
    return {
        "what": "run_batch of W copies of scenarios/paper_safe.yaml (callback engine)",
        "simulates": {
            "dynamics": "MuJoCo rigid bodies (`mj_step`), float64",
            "contacts_between_drones": True,
            "rotor_lag": False,
            "actuators": "one site actuator per rotor (rotor_route actuators)",
            "controller": "ppfc: prescribed-performance funnels, disturbance observers and RBF "
            "networks, every physics step (1 kHz)",
            "per_step_extras": "truth disturbances (drag, sine force and torque), distances, "
            "funnel breaches, 100 Hz logging",
        },
        "code": str(Path(ppfc_mj.__file__).parent),
        "commit": _commit(Path(ppfc_mj.__file__).parent),
        "kernel_first_call_s": round(first, 2),
        "bare_mj_step": bare,
        "rows": rows,
    }


# Crazyflow ----------------------------------------------------------------------------------


def _crazyflow_row(worlds: int, seconds: float, repeat: int = 1) -> dict[str, Any]:
    import jax
    from crazyflow.control import Control
    from crazyflow.sim import Sim

    t0 = time.perf_counter()
    sim = Sim(
        n_worlds=worlds,
        n_drones=DRONES,
        freq=RATE_HZ,
        state_freq=100,
        control=Control.state,
        device="cpu",
    )
    build = time.perf_counter() - t0
    start = np.asarray(sim.data.states.pos)
    cmd = np.zeros((worlds, DRONES, 16), np.float32)  # x y z, v, a, quat xyzw, body rates
    cmd[..., :3] = start + [0.0, 0.0, 1.0]
    cmd[..., 12] = 1.0
    t1 = time.perf_counter()
    sim.state_control(cmd)
    sim.step(10)
    jax.block_until_ready(sim.data)
    compile_s = time.perf_counter() - t1
    tries = []  # (world-steps/s, steps, wall s) of each timed stretch
    for _ in range(repeat):
        cycles = 0
        t2 = time.perf_counter()
        while time.perf_counter() - t2 < seconds:
            sim.state_control(cmd)
            sim.step(10)
            cycles += 1
        jax.block_until_ready(sim.data)
        wall = time.perf_counter() - t2
        tries.append((worlds * 10 * cycles / wall, 10 * cycles, wall))
    rate, steps, wall = max(tries)
    height = np.asarray(sim.data.states.pos)[..., 2] - cmd[..., 2]
    return {
        "worlds": worlds,
        "physics_steps": steps,
        "build_s": round(build, 3),
        "compile_s": round(compile_s, 3),
        "wall_s": round(wall, 3),
        "world_steps_per_s": round(rate, 1),
        "world_steps_per_s_each": [round(x[0], 1) for x in tries],
        "height_error_m_at_end": round(float(np.max(np.abs(height))), 4),
        "controller_hz": {
            "state": int(sim.data.controls.state.freq),
            "attitude": int(sim.data.controls.attitude.freq),
        },
        "step_pipeline": list(sim.step_pipeline),
    }


def measure_crazyflow(worlds: list[int], seconds: float, repeat: int = 1) -> dict[str, Any]:
    """Crazyflow's rows (each the fastest of ``repeat`` stretches of ``seconds``, in one
    ``Sim``), or why there are none."""
    version = _installed("crazyflow")
    if version is None or importlib.util.find_spec("crazyflow") is None:
        return {
            "not_measured": "crazyflow is not installed (pip install '.[peers]' in a "
            "virtual environment of its own)"
        }
    import jax
    from crazyflow.control import Control
    from crazyflow.dynamics import Dynamics, available_dynamics, dynamics_features
    from crazyflow.sim.integration import Integrator

    rows = []
    for w in worlds:
        row = _crazyflow_row(w, seconds, repeat)
        rows.append(row)
        print(
            f"crazyflow  W = {w:4d}: {row['world_steps_per_s']:11.0f} world-steps/s "
            f"({row['physics_steps']} steps, {row['wall_s']} s; built in {row['build_s']} s, "
            f"compiled in {row['compile_s']} s)",
            flush=True,
        )
    dynamics, hz = Dynamics.default, rows[0]["controller_hz"]
    precision = "float64" if jax.config.jax_enable_x64 else "float32"
    return {
        "what": "crazyflow.sim.Sim(n_worlds=W, n_drones=4, freq=1000, state_freq=100, "
        "control=Control.state, device='cpu'); state_control((W, 4, 16)) then step(10)",
        "simulates": {
            "dynamics": f"its own JAX model ({dynamics.value}), {Integrator.default.value} "
            f"integrator, {precision}",
            "contacts_between_drones": any(
                "collision" in s or "contact" in s for s in rows[0]["step_pipeline"]
            ),
            "rotor_lag": dynamics_features(available_dynamics[dynamics])["rotor_dynamics"],
            "actuators": "four rotor speeds (RPM) into a fitted thrust and torque curve",
            "controller": f"Mellinger (the Crazyflie firmware's): state {hz['state']} Hz, "
            f"attitude {hz['attitude']} Hz",
            "per_step_extras": "MuJoCo (mujoco-mjx) only for contacts and rendering, on request",
        },
        "control": Control.state.value,
        "jax_devices": [str(d) for d in jax.devices("cpu")],
        "rows": rows,
    }


def pybullet_status() -> dict[str, Any]:
    """gym-pybullet-drones: not measured; its version where installed, else the reason."""
    version = _installed("gym-pybullet-drones")
    if version is None:
        return {"not_measured": PYBULLET_REASON}
    return {"not_measured": f"installed ({version}), but this script has no runner for it"}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog="Peers run in their own venv: see this script's docstring.",
    )
    ap.add_argument(
        "--worlds",
        type=lambda s: [int(x) for x in s.split(",")],
        default=[1, 16, 64, 256],
        help="world counts, comma-separated",
    )
    ap.add_argument(
        "--duration", type=float, default=3.0, help="wall seconds each measured row runs (about)"
    )
    ap.add_argument("--repeat", type=int, default=2, help="each row the fastest of N runs")
    ap.add_argument("--threads", type=int, default=2, help="ppfc-mj's run_batch threads")
    ap.add_argument("--out", type=Path, default=OUT, help=f"the JSON (default {OUT})")
    args = ap.parse_args(argv)
    if importlib.util.find_spec("crazyflow") is not None:
        import crazyflow  # noqa: F401  (first: it sets SCIPY_ARRAY_API before scipy is imported)
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    ours = measure_ppfc(args.worlds, args.duration, args.threads, args.repeat)
    crazyflow = measure_crazyflow(args.worlds, args.duration, args.repeat)
    if "not_measured" in crazyflow:
        print(f"crazyflow: {crazyflow['not_measured']}", file=sys.stderr)
    report = {
        "what": f"{DRONES} drones a world, {RATE_HZ} Hz physics, worlds {args.worlds}; "
        "world-steps/s = worlds x physics steps / wall s",
        "duration_s": args.duration,
        "repeat": args.repeat,
        "simulators": {
            "ppfc-mj": ours,
            "crazyflow": crazyflow,
            "gym-pybullet-drones": pybullet_status(),
        },
        "wall_s": round(time.perf_counter() - t0, 1),
        **conditions(),
    }
    load1 = os.getloadavg()
    report["machine"].update(
        load_average_before=[round(x, 2) for x in load0],
        load_average_after=[round(x, 2) for x in load1],
        load_1min=[round(load0[0], 2), round(load1[0], 2)],
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.out} (load {load0[0]:.2f} -> {load1[0]:.2f}, {report['wall_s']} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
