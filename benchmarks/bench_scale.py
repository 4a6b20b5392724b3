"""Scale: peak memory and time of ``ppfc-mj run`` against the estimate, and the all-pairs
minimum of a 1024-drone run against brute force at every physics step. Not a test.

For each (drones, duration, recording) it runs ``ppfc-mj run scenarios/grid_64.yaml --set
formation.count=N --duration T`` in a fresh process and reads that process's peak resident
memory (``wait4``), its wall time and its ``summary.json``; beside them the estimate that
``validate`` prints (:mod:`ppfc_mj.sim.budget`). ``--brute-force N T`` flies the same run again
in this process with a probe that computes every pair's distance at every physics step
(``ppfc_mj.sim.loop.run(on_step=...)``, a compiled loop over all N (N - 1) / 2 pairs) and
compares its minimum, pair and time with the first run's ``summary.json``.

    python benchmarks/bench_scale.py                       # the default table
    python benchmarks/bench_scale.py --brute-force 1024 10 # the issue's must-show run
    python benchmarks/bench_scale.py --cases --brute-force 1024 10 --set formation.jitter=0.3

Writes ``benchmarks/results/scale.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import njit

ROOT = Path(__file__).resolve().parents[1]
GRID = ROOT / "scenarios" / "grid_64.yaml"
DEFAULT_CASES = [(64, 20.0), (256, 10.0), (1024, 0.5), (1024, 10.0)]


EXTRA: list[str] = []  # --set overrides for every run (e.g. formation.jitter=0.3)


def overrides(n: int, duration: float) -> list[str]:
    return [f"formation.count={n}", f"duration={duration}", *EXTRA]


def measure(n: int, duration: float, record: bool, out: Path) -> dict:
    """One ``ppfc-mj run`` in a fresh process: peak memory, wall time, its summary."""
    sets = [a for o in overrides(n, duration) for a in ("--set", o)]
    cmd = [sys.executable, "-m", "ppfc_mj.cli", "run", str(GRID), *sets, "--out", str(out),
           "--quiet", "--force", *([] if record else ["--no-record"])]  # fmt: skip
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=ROOT)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    err = proc.stderr.read().decode() if proc.stderr else ""
    summary = json.loads((out / "summary.json").read_text())
    rrd = out / "recording.rrd"
    return {
        "exit_code": os.waitstatus_to_exitcode(status),
        "stderr": err.strip(),
        "peak_bytes": usage.ru_maxrss * 1024,
        "wall_s": wall,
        "simulate_s": summary["wall_time_s"],
        "recording_bytes": rrd.stat().st_size if record and rrd.exists() else 0,
        "summary": summary,
    }


def estimate_for(n: int, duration: float, record: bool):
    from ppfc_mj import load_scenario
    from ppfc_mj.api import build_checked
    from ppfc_mj.sim.budget import estimate

    spec = build_checked(load_scenario(GRID, overrides(n, duration)))
    return estimate(spec, recording=record)


@njit(cache=True)
def _every_pair(pos, best, who, when, t):
    """Each drone's nearest other drone over every pair; keep each drone's minimum."""
    n = pos.shape[0]
    for i in range(n):
        near, partner = np.inf, -1
        for j in range(n):
            if j != i:
                dx = pos[i, 0] - pos[j, 0]
                dy = pos[i, 1] - pos[j, 1]
                dz = pos[i, 2] - pos[j, 2]
                d = np.sqrt(dx * dx + dy * dy + dz * dz)
                if d < near:
                    near, partner = d, j
        if near < best[i]:
            best[i], who[i], when[i] = near, partner, t


def brute_force(n: int, duration: float, summary: dict) -> dict:
    """Fly the run again with a probe over every pair at every step; compare with ``summary``."""
    from ppfc_mj import load_scenario
    from ppfc_mj.api import build_checked
    from ppfc_mj.sim.loop import run

    spec = build_checked(load_scenario(GRID, overrides(n, duration)))
    best, who, when = np.full(n, np.inf), np.full(n, -1), np.zeros(n)
    dt = spec.timing.dt

    def probe(k: int, data) -> None:
        t = 0.0 if k == 0 else (k - 1) * dt + dt
        _every_pair(data.qpos.reshape(-1, 7)[:, :3], best, who, when, t)

    t0 = time.perf_counter()
    result = run(spec, on_step=probe)
    i = int(np.argmin(best))
    pair = sorted((i, int(who[i])))
    got = (summary["min_distance_m"], summary["min_distance_pair"], summary["min_distance_time_s"])
    want = (float(best[i]), pair, float(when[i]))
    return {
        "drones": n, "duration_s": duration, "steps": result.steps,
        "pairs_per_step": n * (n - 1) // 2, "wall_s": round(time.perf_counter() - t0, 1),
        "brute_force": {"min_distance_m": want[0], "pair": want[1], "time_s": want[2]},
        "summary": {"min_distance_m": got[0], "pair": got[1], "time_s": got[2]},
        "equal": got == want,
        "every_drone_equal": bool(np.array_equal(result.drone_min_distance, best)),
    }  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", nargs="*", default=None, metavar="N:T",
                   help="drones:duration (default 64:20 256:10 1024:0.5 1024:10)")  # fmt: skip
    p.add_argument("--brute-force", nargs=2, type=float, metavar=("N", "T"), default=None)
    p.add_argument("--set", dest="extra", action="append", default=[], metavar="KEY=VALUE",
                   help="a scenario override for every run, e.g. formation.jitter=0.3")  # fmt: skip
    p.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "scale.json")
    args = p.parse_args(argv)
    EXTRA[:] = args.extra
    cases = DEFAULT_CASES
    if args.cases is not None:
        cases = [(int(c.split(":")[0]), float(c.split(":")[1])) for c in args.cases]
    from ppfc_mj.sim.budget import size

    rows, report, last = [], {}, {}
    print(f"{'N':>5} {'T s':>6} {'rec':>4} {'peak':>10} {'estimate':>10} {'ratio':>6} "
          f"{'wall s':>7} {'est s':>6} {'rrd':>10} {'est rrd':>10}")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        for n, duration in cases:
            for record in (False, True):
                m = measure(n, duration, record, Path(tmp) / f"run-{n}-{duration}-{record}")
                e = estimate_for(n, duration, record)
                row = {
                    "drones": n, "duration_s": duration, "recording": record,
                    "exit_code": m["exit_code"], "peak_bytes": m["peak_bytes"],
                    "estimated_peak_bytes": e.peak_bytes,
                    "estimate_over_peak": round(e.peak_bytes / m["peak_bytes"], 3),
                    "wall_s": round(m["wall_s"], 2), "estimated_s": round(e.total_s, 2),
                    "simulate_s": m["simulate_s"], "estimated_simulate_s": round(e.simulate_s, 2),
                    "recording_bytes": m["recording_bytes"],
                    "estimated_recording_bytes": e.recording_bytes,
                    "min_distance_m": m["summary"]["min_distance_m"],
                }  # fmt: skip
                rows.append(row)
                print(f"{n:>5} {duration:>6g} {'yes' if record else 'no':>4} "
                      f"{size(m['peak_bytes']):>10} {size(e.peak_bytes):>10} "
                      f"{row['estimate_over_peak']:>6.2f} {m['wall_s']:>7.1f} {e.total_s:>6.1f} "
                      f"{size(m['recording_bytes']):>10} {size(e.recording_bytes):>10}",
                      flush=True)  # fmt: skip
                last = m["summary"]
        report["rows"], report["overrides"] = rows, EXTRA
        if args.brute_force is not None:
            n, duration = int(args.brute_force[0]), float(args.brute_force[1])
            if not rows or (n, duration) != (rows[-1]["drones"], rows[-1]["duration_s"]):
                last = measure(n, duration, False, Path(tmp) / "brute")["summary"]
            bf = brute_force(n, duration, last)
            report["brute_force"] = bf
            print(f"brute force, {n} drones, {bf['steps']} steps x {bf['pairs_per_step']:,} "
                  f"pairs: {bf['brute_force']}; summary.json: {bf['summary']}; "
                  f"{'EQUAL' if bf['equal'] else 'DIFFERENT'} (every drone's minimum: "
                  f"{'equal' if bf['every_drone_equal'] else 'different'})")  # fmt: skip
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
