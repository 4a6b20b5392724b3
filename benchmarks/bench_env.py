"""Environment steps per second at N = 4 against the plain closed loop. Not a test.

One environment step is one control period (``paper.yaml``: 1 kHz control on 1 kHz physics,
so one physics step). In one process, alternately ``--repeat`` times (the fastest of each
counts: this kind of VM is noisy), over ``--duration`` s of ``scenarios/paper.yaml``:

- ``closed_numpy``: ``ppfc_mj.sim.loop.run`` on the numpy backend (the backend every
  environment steps), parts built included;
- ``closed_numba``: the same on the compiled kernel (``ppfc-mj run``'s default backend);
- ``dm_env``: ``ppfc_mj.env.make`` with drone 1 the agent (``control="acceleration"``) flown by
  the PD policy of ``examples/pd_policy_gym.py``, the others by the scenario's PPF controller
  (``terminate_on=()``: every episode runs to its end);
  ``reset()`` (which builds the parts) and every ``step()`` included, the policy too;
- ``gym``: the same through ``make_gym``;
- ``parallel``: ``make_parallel`` with all four drones agents, each flown by the PD policy.

Writes ``benchmarks/results/env.json``::

    python benchmarks/bench_env.py [--duration 5] [--repeat 3] [--out DIR]

``--vec`` measures the batched environment instead (``ppfc_mj.env.make_vec``, writes
``env_vec.json``): ``paper.yaml`` at 1 kHz physics and a 100 Hz policy
(``physics.control_rate=100``), all four drones agents (``control="acceleration"``) flown by
the same PD policy on every world at once, ``--worlds`` worlds (default 1, 64, 256, 1024) in
``--threads`` threads, beside today's single environment (``make_parallel``, the same four
agents, policy and rates) measured in the same process. Rates are environment steps per second
(one world's control period) and agent-steps per second (one drone's action applied for one
period); the worlds' construction is timed apart. Where ``crazyflow`` is installed its
Gymnasium vector environment ``DroneReachPos-v0`` is stepped beside (random actions)::

    python benchmarks/bench_env.py --vec [--worlds 1,64,256] [--duration 2] [--threads 2]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout without installing
sys.path.insert(0, str(ROOT / "examples"))

from pd_policy_gym import pd_policy  # noqa: E402

import ppfc_mj  # noqa: E402
from ppfc_mj.api import build_checked  # noqa: E402
from ppfc_mj.env import make, make_gym, make_parallel, make_vec  # noqa: E402
from ppfc_mj.provenance import machine  # noqa: E402
from ppfc_mj.sim.loop import run  # noqa: E402

PAPER = ROOT / "scenarios" / "paper.yaml"
AGENT = 1


def _closed(backend: str, overrides: list[str]) -> tuple[float, int]:
    spec = build_checked(
        ppfc_mj.load_scenario(PAPER, [*overrides, f"controller.backend={backend}"])
    )
    t0 = time.perf_counter()
    result = run(spec)
    return time.perf_counter() - t0, result.steps // spec.timing.every_ctrl


def _dm(overrides: list[str]) -> tuple[float, int]:
    env = make(PAPER, agents=AGENT, control="acceleration", terminate_on=(), overrides=overrides)
    h = float(env.core.spec.topology.coupling[AGENT, AGENT])
    t0 = time.perf_counter()
    step, steps = env.reset(), 0
    while not step.last():
        step, steps = env.step(pd_policy(step.observation, h)), steps + 1
    return time.perf_counter() - t0, steps


def _gym(overrides: list[str]) -> tuple[float, int]:
    env = make_gym(PAPER, agent=AGENT, control="acceleration", terminate_on=(), overrides=overrides)
    h = float(env.core.spec.topology.coupling[AGENT, AGENT])
    t0 = time.perf_counter()
    obs, _ = env.reset()
    steps, done = 0, False
    while not done:
        obs, _, terminated, truncated, _ = env.step(pd_policy(obs, h))
        steps, done = steps + 1, terminated or truncated
    return time.perf_counter() - t0, steps


def _parallel(overrides: list[str]) -> tuple[float, int]:
    env = make_parallel(PAPER, control="acceleration", terminate_on=(), overrides=overrides)
    coupling = env.core.spec.topology.coupling
    h = {f"drone{i}": float(coupling[i, i]) for i in range(len(coupling))}
    t0 = time.perf_counter()
    obs, _ = env.reset()
    steps = 0
    while env.agents:
        obs, *_ = env.step({name: pd_policy(obs[name], h[name]) for name in env.agents})
        steps += 1
    return time.perf_counter() - t0, steps


CASES = {
    "closed_numpy": lambda o: _closed("numpy", o),
    "closed_numba": lambda o: _closed("numba", o),
    "dm_env": _dm,
    "gym": _gym,
    "parallel": _parallel,
}


VEC_RATE = ["physics.control_rate=100"]


def _today(duration: float) -> tuple[float, int]:
    """Today's single environment: four PD agents through ``make_parallel``."""
    env = make_parallel(PAPER, control="acceleration", terminate_on=(),
                        overrides=[f"duration={duration}", *VEC_RATE])  # fmt: skip
    coupling = env.core.spec.topology.coupling
    h = {f"drone{i}": float(coupling[i, i]) for i in range(len(coupling))}
    obs, _ = env.reset()
    t0, steps = time.perf_counter(), 0
    while env.agents:
        obs, *_ = env.step({name: pd_policy(obs[name], h[name]) for name in env.agents})
        steps += 1
    return time.perf_counter() - t0, steps


def _batched(worlds: int, duration: float, threads: int) -> dict[str, float]:
    """``worlds`` worlds for ``duration`` s of flight each, the PD policy on all at once."""
    from ppfc_mj.env.batch import OBSERVATION

    t0 = time.perf_counter()
    env = make_vec(PAPER, num_envs=worlds, control="acceleration", terminate_on=(),
                   overrides=[f"duration={duration}", *VEC_RATE], threads=threads)  # fmt: skip
    build = time.perf_counter() - t0
    at, cols = 0, {}
    for name, width in OBSERVATION:
        cols[name], at = slice(at, at + width), at + width
    h = np.diag(env.core.coupling)[env.core.agents][:, None]
    obs, _ = env.reset(seed=0)
    periods = int(round(duration / (env.core.every * env.core.dt)))
    t0 = time.perf_counter()
    for _ in range(periods):
        obs, *_ = env.step(pd_policy({k: obs[..., c] for k, c in cols.items()}, h))
    wall = time.perf_counter() - t0
    env.close()
    steps = periods * worlds
    return {"build_s": round(build, 3), "wall_s": round(wall, 4), "env_steps": steps,
            "env_steps_per_s": round(steps / wall, 1),
            "agent_steps_per_s": round(4 * steps / wall, 1)}  # fmt: skip


def _crazyflow(worlds: int, steps: int) -> dict[str, Any]:
    """Crazyflow's ``DroneReachPos-v0`` vector environment, where it is installed."""
    try:
        import crazyflow  # noqa: F401  (registers its environments)
        import gymnasium
    except ImportError:
        return {"skipped": "crazyflow is not installed"}
    try:
        env = gymnasium.make_vec("DroneReachPos-v0", num_envs=worlds)
        env.reset(seed=0)
        action = env.action_space.sample()
        t0 = time.perf_counter()
        for _ in range(steps):
            env.step(action)
        wall = time.perf_counter() - t0
        env.close()
    except Exception as exc:  # an API this script does not know: say so, measure the rest
        return {"skipped": f"{type(exc).__name__}: {exc}"}
    return {"env_steps_per_s": round(steps * worlds / wall, 1)}


def main_vec(args: argparse.Namespace) -> int:
    load0 = os.getloadavg()[0]
    _today(0.05)  # warm-up: builds and loads what the environments need
    _batched(1, 0.05, 1)
    wall, steps = _today(args.duration)
    today = {"env_steps_per_s": round(steps / wall, 1),
             "agent_steps_per_s": round(4 * steps / wall, 1)}  # fmt: skip
    rows = {}
    for w in args.worlds:
        rows[w] = _batched(w, args.duration, args.threads)
        rows[w]["over_today"] = round(rows[w]["env_steps_per_s"] / today["env_steps_per_s"], 2)
        rows[w]["crazyflow"] = _crazyflow(w, 200)
        print(
            f"W = {w:5d}: {rows[w]['env_steps_per_s']:11.1f} env-steps/s "
            f"{rows[w]['agent_steps_per_s']:11.1f} agent-steps/s "
            f"({rows[w]['over_today']}x today's env; built in {rows[w]['build_s']} s)"
        )
    print(f"today's env: {today['env_steps_per_s']:.1f} env-steps/s")
    report = {
        "scenario": "paper.yaml, physics 1 kHz, policy 100 Hz, 4 drones (all agents), "
                    "control acceleration, PD policy",
        "duration_s": args.duration, "threads": args.threads, "today_make_parallel": today,
        "make_vec": {str(w): r for w, r in rows.items()},
        "machine": {**machine(), "python": platform.python_version(),
                    "load_average_1min": [round(load0, 2), round(os.getloadavg()[0], 2)]},
    }  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "env_vec.json").write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.out / 'env_vec.json'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vec", action="store_true", help="measure the batched environment")
    ap.add_argument(
        "--worlds",
        type=lambda s: [int(x) for x in s.split(",")],
        default=[1, 64, 256, 1024],
        help="--vec: world counts, comma-separated",
    )
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1,
                    help="--vec: threads stepping the worlds")  # fmt: skip
    ap.add_argument("--duration", type=float, default=5.0, help="s of paper.yaml per run")
    ap.add_argument("--repeat", type=int, default=3, help="alternate runs; the fastest counts")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = ap.parse_args(argv)
    if args.vec:
        return main_vec(args)
    overrides = [f"duration={args.duration}"]
    load0 = os.getloadavg()[0]  # this VM is shared: how busy it was, at the start and the end
    _closed("numba", ["duration=0.01"])  # warm-up: loads (or compiles) the kernel
    best: dict[str, float] = {}
    steps: dict[str, int] = {}
    for _ in range(args.repeat):
        for name, case in CASES.items():
            wall, n = case(overrides)
            best[name] = min(best.get(name, np.inf), wall)
            steps[name] = n
    rates = {name: steps[name] / best[name] for name in CASES}
    report = {
        "scenario": "paper.yaml",
        "n_drones": 4,
        "duration_s": args.duration,
        "repeat": args.repeat,
        "steps": steps,
        "best_wall_s": {k: round(v, 4) for k, v in best.items()},
        "steps_per_s": {k: round(v, 1) for k, v in rates.items()},
        "env_over_closed_numpy": {
            k: round(rates[k] / rates["closed_numpy"], 3) for k in ("dm_env", "gym", "parallel")
        },
        "machine": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            "load_average_1min": [round(load0, 2), round(os.getloadavg()[0], 2)],
        },  # fmt: skip
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "env.json").write_text(json.dumps(report, indent=2) + "\n")
    for name in CASES:
        print(f"{name:13s} {steps[name]:6d} steps  {rates[name]:9.1f} steps/s")
    print(f"wrote {args.out / 'env.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
