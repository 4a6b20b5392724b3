"""Many runs of one scene: the threaded callback engine (``ppfc_mj.sim.batch.run_batch``) against
a process pool over ``ppfc_mj.simulate`` on the loop engine, with the same rows.

    PYTHONPATH=. python benchmarks/bench_batch.py                 # 100 x paper_safe.yaml, 40 s
    PYTHONPATH=. python benchmarks/bench_batch.py --samples 8 --duration 5
    PYTHONPATH=. python benchmarks/bench_batch.py --scenarios     # every shipped file, both engines

Each sample is paper_safe.yaml with its own seed and its followers' initial positions jittered by
up to 2 cm (so the runs differ); ``--noise`` adds light sensor noise (so the seed matters too).
A row is the run's summary (``ppfc_mj.analysis.metrics.summarize``) plus a digest of its logged
positions; the two executors must give identical rows. Both use ``--workers`` cores (threads or
processes); the wall times include building the runs (specs in the parent; the pool builds its
own). Writes ``benchmarks/results/batch.json``. On a shared machine absolute times are noisy:
the ratio of the two, measured in one run, and the load average are recorded with them.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import multiprocessing
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenarios" / "paper_safe.yaml"
BASE = [(2.0, 2.0, 0.0), (1.7, 1.7, 0.0), (1.25, 1.25, 0.0), (0.85, 0.85, 0.0)]
OFFSETS = [(0.0, 0, 0), (-0.4, 0, 0), (-0.8, 0, 0), (-1.2, 0, 0)]
NOISE = "sensors={position_noise: 0.0005, velocity_noise: 0.005}"


NOISY = False  # --noise: every sample also has light sensor noise (its seed then matters)


def overrides(k: int, duration: float, engine: str) -> list[str]:
    rng = np.random.default_rng([17, k])
    drones = []
    for i, (p, h) in enumerate(zip(BASE, OFFSETS, strict=True)):
        jitter = rng.uniform(-0.02, 0.02, 3) * [1, 1, 0] if i else 0.0
        q = [float(x) for x in np.asarray(p) + jitter]
        drones.append(f"{{position: [{q[0]!r}, {q[1]!r}, {q[2]!r}], offset: {list(h)}}}")
    return [f"duration={duration}", f"seed={k}", *([NOISE] if NOISY else []),
            "drones=[" + ", ".join(drones) + "]", f"controller.engine={engine}"]  # fmt: skip


def spec(k: int, duration: float, engine: str):
    from ppfc_mj.api import build_checked
    from ppfc_mj.scenario import read_scenario

    s = read_scenario(SCENE, overrides(k, duration, engine))
    return build_checked(s)


UNCOMPARED = ("wall_time_s", "overrides")  # the clock, and the --set that names the engine


def row(result) -> dict:
    from ppfc_mj.analysis.metrics import summarize

    digest = hashlib.sha256(np.ascontiguousarray(result.series["position"]).tobytes()).hexdigest()
    summary = {k: v for k, v in summarize(result).items() if k not in UNCOMPARED}
    return {"summary": summary, "positions_sha256": digest, "status": result.status}


def pool_row(args: tuple[int, float, bool]) -> dict:
    """One sample as the process pool runs it: build, ``simulate`` on the loop engine, row."""
    from ppfc_mj.api import simulate
    from ppfc_mj.scenario import read_scenario

    global NOISY
    k, duration, NOISY = args
    result = simulate(read_scenario(SCENE, overrides(k, duration, "loop")), progress=False)
    return row(result)


def check_scenarios() -> dict:
    """Every shipped scenario (short), loop against callback: identical arrays and events."""
    from ppfc_mj.api import build_checked
    from ppfc_mj.scenario import read_scenario
    from ppfc_mj.sim.loop import run

    out = {}
    for path in sorted((ROOT / "scenarios").glob("*.yaml")):
        d = {"grid_1024": 0.02, "grid_256": 0.05}.get(path.stem, 1.0)
        runs = [run(build_checked(read_scenario(path, [f"duration={d}",
                                                         f"controller.engine={e}"])))
                for e in ("loop", "callback")]  # fmt: skip
        a, b = runs
        same = all(np.array_equal(a.series[k], b.series[k], equal_nan=True) for k in a.series)
        events = [e.to_dict() for e in a.events] == [e.to_dict() for e in b.events]
        out[path.stem] = {"duration_s": d, "identical_series": same, "identical_events": events,
                          "status": [a.status, b.status]}  # fmt: skip
        print(path.stem, out[path.stem], flush=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100)
    ap.add_argument("--duration", type=float, default=40.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scenarios", action="store_true", help="check every shipped scenario")
    ap.add_argument("--noise", action="store_true", help="light sensor noise in every sample")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "batch.json")
    args = ap.parse_args()
    if args.scenarios:
        print(json.dumps(check_scenarios(), indent=1))
        return 0
    global NOISY
    NOISY = args.noise
    from ppfc_mj.sim.batch import batch_unsupported, run_batch

    load0 = os.getloadavg()
    run_batch([spec(0, 0.01, "callback")])  # compile or load the kernel before the clocks
    n = args.samples
    t0 = time.perf_counter()
    specs = [spec(k, args.duration, "callback") for k in range(n)]
    t1 = time.perf_counter()
    assert all(batch_unsupported(s) is None for s in specs)
    rows_threads: list[dict | None] = [None] * n

    def done(k: int, result) -> None:
        rows_threads[k] = row(result)

    run_batch(specs, threads=args.workers, on_done=done, keep=False)
    t2 = time.perf_counter()
    del specs
    ctx = multiprocessing.get_context("spawn")  # fresh interpreters, as the sweep's pool
    t3 = time.perf_counter()
    with ctx.Pool(args.workers) as pool:
        work = [(k, args.duration, NOISY) for k in range(n)]
        rows_pool = pool.map(pool_row, work, chunksize=4)
    t4 = time.perf_counter()
    load1 = os.getloadavg()
    same = rows_threads == rows_pool
    unequal = [k for k in range(n) if rows_threads[k] != rows_pool[k]]
    report = {
        "what": f"{n} samples of paper_safe.yaml, {args.duration:g} s each, {args.workers} workers"
        + (", sensor noise" if NOISY else ""),
        "threads_engine_s": round(t2 - t0, 2),
        "threads_build_specs_s": round(t1 - t0, 2),
        "process_pool_loop_s": round(t4 - t3, 2),
        "speedup": round((t4 - t3) / (t2 - t0), 2),
        "world_steps": n * int(round(args.duration * 1000)),
        "threads_us_per_world_step": round((t2 - t0) / (n * args.duration * 1000) * 1e6, 3),
        "identical_rows": same,
        "rows_compare": "summarize() without " + ", ".join(UNCOMPARED) + "; sha256 of positions",
        "unequal_samples": unequal,
        "statuses": sorted({r["status"] for r in rows_pool}),
        "conditions": {
            "cpus": os.cpu_count(),
            "load_average_before": load0,
            "load_average_after": load1,
            "python": platform.python_version(),
            "platform": platform.platform(),
        },  # fmt: skip
    }
    print(json.dumps(report, indent=1))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1) + "\n")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
