"""How much the Rerun recording adds to a run's wall time (budget: < 20 %). Not a test.

For the paper scenario (full duration), in one process: ``simulate()`` and then
``write_recording()`` of that run, ``--repeat`` times (after one warm-up of each); the best of each
counts, since this kind of VM is noisy (the medians are reported too). Then the large generated
formations (``scenarios/grid_64.yaml``, ``grid_256.yaml``, as shipped): one simulation each and
the best of ``--repeat`` recordings. Writes ``benchmarks/results/record.json``::

    python benchmarks/bench_record.py [--scenario scenarios/paper.yaml] [--repeat 5]
                                      [--large grid_64 grid_256 | --large] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rerun as rr

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout without installing

import ppfc_mj  # noqa: E402
from ppfc_mj.record import write_recording  # noqa: E402
from ppfc_mj.record.layout import plan_recording  # noqa: E402

BUDGET = 0.20  # recording may add at most 20 % to the run's wall time
LARGE = ("grid_64", "grid_256")


def _simulate(scenario) -> tuple[object, float]:
    t0 = time.perf_counter()
    result = ppfc_mj.simulate(scenario, progress=False)
    _ = result.summary
    return result, time.perf_counter() - t0


def _record(result, tmp: Path) -> tuple[float, Path]:
    rrd = tmp / f"recording-{time.perf_counter_ns()}.rrd"
    t0 = time.perf_counter()
    write_recording(result, rrd)
    return time.perf_counter() - t0, rrd


def _verify(rrd: Path) -> int:
    cmd = [sys.executable, "-m", "rerun_cli", "rrd", "verify", str(rrd)]
    return subprocess.run(cmd, capture_output=True, text=True).returncode


def _paper(scenario, repeat: int, tmp: Path) -> dict:
    _simulate(scenario)  # warm-up: loads the compiled kernel
    sims, records = [], []
    for _ in range(repeat):
        result, sim_s = _simulate(scenario)
        record_s, rrd = _record(result, tmp)
        sims.append(sim_s)
        records.append(record_s)
        size = rrd.stat().st_size
        if len(records) < repeat:
            rrd.unlink()
    ratios = [r / s for r, s in zip(records, sims, strict=True)]
    best = min(records) / min(sims)
    return {
        "scenario": scenario.name,
        "duration_s": scenario.duration,
        "n_drones": scenario.n_drones,
        "logging_rate_hz": scenario.logging.rate,
        "logged_samples": int(len(result.t)),
        "repeat": repeat,
        "simulate_s": round(min(sims), 4),
        "simulate_median_s": round(statistics.median(sims), 4),
        "record_s": round(min(records), 4),
        "record_median_s": round(statistics.median(records), 4),
        "record_over_simulate": round(best, 4),
        "record_over_simulate_median": round(statistics.median(ratios), 4),
        "within_budget": best < BUDGET,
        "budget": BUDGET,
        "file_bytes": size,
        "file_mb": round(size / 1e6, 2),
        "rrd_verify_rc": _verify(rrd),
    }


def _large(name: str, repeat: int, tmp: Path) -> dict:
    scenario = ppfc_mj.load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    result, sim_s = _simulate(scenario)
    records = []
    for _ in range(repeat):
        record_s, rrd = _record(result, tmp)
        records.append(record_s)
        size = rrd.stat().st_size
        if len(records) < repeat:
            rrd.unlink()
    plan = plan_recording(result, result.summary)
    return {
        "scenario": name,
        "n_drones": scenario.n_drones,
        "duration_s": scenario.duration,
        "logged_samples": int(len(result.t)),
        "pairs": int(plan.n_pairs),
        "pairs_logged": int(len(plan.pairs)),
        "simulate_s": round(sim_s, 3),
        "record_s": round(min(records), 3),
        "record_median_s": round(statistics.median(records), 3),
        "record_over_simulate": round(min(records) / sim_s, 4),
        "file_mb": round(size / 1e6, 2),
        "rrd_verify_rc": _verify(rrd),
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "paper.yaml")
    p.add_argument("--repeat", type=int, default=5, help="repeats; the best counts (default 5)")
    p.add_argument("--large", nargs="*", default=list(LARGE), help="large scenarios (none: skip)")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = p.parse_args()
    scenario = ppfc_mj.load_scenario(args.scenario)
    with tempfile.TemporaryDirectory() as tmp:
        report = _paper(scenario, max(1, args.repeat), Path(tmp))
        print(
            f"{scenario.name}: simulate {report['simulate_s']:.3f} s, record "
            f"{report['record_s']:.3f} s (best of {report['repeat']}; medians "
            f"{report['simulate_median_s']:.3f} / {report['record_median_s']:.3f} s) = "
            f"{100 * report['record_over_simulate']:.1f} % of the simulation (budget "
            f"{100 * BUDGET:.0f} %: {'ok' if report['within_budget'] else 'OVER'}); file "
            f"{report['file_mb']:.2f} MB; rerun rrd verify rc {report['rrd_verify_rc']}",
            flush=True,
        )
        report["large"] = []
        for name in args.large:
            large = _large(name, max(1, min(args.repeat, 3)), Path(tmp))
            report["large"].append(large)
            print(
                f"{name}: {large['n_drones']} drones, {large['pairs_logged']} of "
                f"{large['pairs']} pairs logged; simulate {large['simulate_s']:.2f} s, record "
                f"{large['record_s']:.3f} s ({100 * large['record_over_simulate']:.1f} %); file "
                f"{large['file_mb']:.1f} MB; rrd verify rc {large['rrd_verify_rc']}",
                flush=True,
            )
    report["machine"] = {
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "rerun_sdk": rr.__version__,
        "platform": platform.platform(),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "record.json").write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.out / 'record.json'}")
    ok = report["within_budget"] and report["rrd_verify_rc"] == 0
    return 0 if ok and all(x["rrd_verify_rc"] == 0 for x in report["large"]) else 1


if __name__ == "__main__":
    sys.exit(main())
