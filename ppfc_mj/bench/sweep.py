"""``ppfc-mj bench --sweep``: a sweep's throughput on the local pool and on Ray, against the same
runs flown serially in one process, and the sweep's own overhead per run.

The runs are the first ``--sweep-samples`` samples of ``--sweep-file`` (default
``sweeps/paper_robustness.yaml``), every controller of it: ``K`` runs. Measured in one process:

- ``overhead_per_run``: for each of the ``K`` runs, alternately (the order swapped every run),
  one ``simulate`` call of its built spec and the sweep's own path for it (build the spec, fly,
  summarize, make the row, write its shard: :func:`ppfc_mj.sweep.runner.run_item` and
  :meth:`ppfc_mj.sweep.store.Store.add`); the sweep's total over ``simulate``'s, less 1;
- throughput, ``--repeat`` rounds (fastest of each kept: the rest is other load on a shared
  machine), each round in turn: ``serial``, the plain loop a user would write (each spec built
  and flown by :func:`ppfc_mj.simulate`, kernels warm); ``local``, the sweep on the local pool of
  ``--workers`` processes (no plots; the pool's start and each worker's warm-up included: what
  a user waits for); ``ray``, the sweep on a local Ray of ``--workers`` CPUs, ``ray.init``
  included, measured only inside a loopback-only network namespace (``.ci/loopback ppfc-mj
  bench --sweep``), where a local Ray binds 127.0.0.1, else reported as not measured.

Each executor's ``runs_per_s`` is ``K`` over its wall time; ``steady_runs_per_s`` counts the rows
from its first batch of rows to its last (start-up left out). Targets: local >= 1.7x serial on
2 cores, Ray within 25 % of the local pool (``ray_vs_local >= 0.75``), overhead < 10 %.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_SWEEP = ROOT / "sweeps" / "paper_robustness.yaml"
TARGETS = {"local_vs_serial_min": 1.7, "ray_vs_local_min": 0.75, "overhead_max": 0.10}

__all__ = ["run_sweep_benchmark", "run_from_args", "add_sweep_arguments", "DEFAULT_SWEEP"]


def add_sweep_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--sweep",
        action="store_true",
        help="measure a sweep's throughput instead (local pool, Ray, serial)",
    )
    p.add_argument(
        "--sweep-file",
        type=Path,
        default=DEFAULT_SWEEP,
        metavar="FILE",
        help="the sweep to measure (default sweeps/paper_robustness.yaml)",
    )
    p.add_argument(
        "--sweep-samples",
        type=int,
        default=40,
        metavar="K",
        help="its first K samples, every controller (default 40)",
    )
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="--sweep: pool processes and Ray CPUs (default: every core); --batch: "
                   "threads (default 2)")  # fmt: skip


def _limited(path: Path, samples: int, folder: Path) -> Path:
    """A copy of the sweep file with ``samples`` samples and its base as an absolute path."""
    from ppfc_mj.scenario.load import read_yaml

    data, _ = read_yaml(path)
    data["samples"] = min(samples, data["samples"])
    data["base"] = str((path.parent / data["base"]).resolve())
    out = folder / path.name
    out.write_text(json.dumps(data))  # JSON is YAML
    return out


def _overhead(sweep, folder: Path) -> dict[str, Any]:
    """Per run, alternately: ``simulate`` alone and the sweep's path (run_item + its shard)."""
    from ppfc_mj.api import simulate
    from ppfc_mj.sweep.runner import build_spec, run_item, warm_up
    from ppfc_mj.sweep.store import Store

    warm_up(sweep.plan, sweep.controllers)
    store = Store(folder, sweep, force=True)
    sim = swept = 0.0
    for k, item in enumerate(sweep.items()):
        spec = build_spec(sweep.plan, item)
        for part in ("sim", "sweep") if k % 2 == 0 else ("sweep", "sim"):
            t0 = time.perf_counter()
            if part == "sim":
                simulate(spec, progress=False)
                sim += time.perf_counter() - t0
            else:
                store.add([run_item(sweep.plan, item)])
                swept += time.perf_counter() - t0
    n = len(sweep.items())
    return {"simulate_per_run_s": round(sim / n, 5), "sweep_per_run_s": round(swept / n, 5),
            "overhead_per_run": round(swept / sim - 1, 4)}  # fmt: skip


def _serial(sweep) -> dict[str, Any]:
    """The plain loop: each spec built and flown, kernels warmed first."""
    from ppfc_mj.api import simulate
    from ppfc_mj.sweep.runner import build_spec, warm_up

    warm_up(sweep.plan, sweep.controllers)
    t0 = time.perf_counter()
    for item in sweep.items():
        simulate(build_spec(sweep.plan, item), progress=False)
    wall = time.perf_counter() - t0
    return {"wall_s": round(wall, 3), "runs_per_s": round(len(sweep.items()) / wall, 3)}


def _timed_sweep(sweep, folder: Path, executor: str, workers: int | None) -> dict[str, Any]:
    from ppfc_mj.sweep import run_sweep

    stamps: list[tuple[float, int]] = []
    t0 = time.perf_counter()
    run_sweep(
        sweep,
        folder,
        executor=executor,
        workers=workers,
        force=True,
        plots=False,
        on_progress=lambda done, total, counts: stamps.append((time.perf_counter(), done)),
    )
    wall = time.perf_counter() - t0
    n = len(sweep.items())
    (t_first, n_first), (t_last, n_last) = stamps[0], stamps[-1]
    steady = (n_last - n_first) / (t_last - t_first) if t_last > t_first else None
    return {"wall_s": round(wall, 3), "runs_per_s": round(n / wall, 3),
            "steady_runs_per_s": None if steady is None else round(steady, 3),
            "first_rows_s": round(t_first - t0, 3),
            "after_last_row_s": round(t0 + wall - t_last, 3)}  # fmt: skip


def run_sweep_benchmark(path: Path = DEFAULT_SWEEP, samples: int = 40, workers: int | None = None,
                        repeat: int = 2, ray: bool | None = None) -> dict[str, Any]:  # fmt: skip
    """Measure (see the module docstring); ``ray=None``: only in a loopback-only namespace."""
    from ppfc_mj.sweep import read_sweep
    from ppfc_mj.sweep.ray_executor import loopback_only

    workers = workers or os.cpu_count() or 1
    if ray is None:
        ray = loopback_only()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        sweep = read_sweep(_limited(path, samples, folder))
        n = len(sweep.items())
        report: dict[str, Any] = {
            "sweep": str(path), "samples": sweep.config.samples,
            "controllers": list(sweep.controllers), "runs": n, "workers": workers,
            "duration_s": sweep.plan.base_data["duration"], "repeat": repeat,
            **_overhead(sweep, folder / "overhead"),
        }  # fmt: skip
        rounds: dict[str, list[dict[str, Any]]] = {"serial": [], "local": [], "ray": []}
        for k in range(max(1, repeat)):
            rounds["serial"].append(_serial(sweep))
            rounds["local"].append(_timed_sweep(sweep, folder / f"local{k}", "local", workers))
            if ray:
                rounds["ray"].append(_timed_sweep(sweep, folder / f"ray{k}", "ray", workers))
    for name, measured in rounds.items():
        report[name] = min(measured, key=lambda m: m["wall_s"]) if measured else {
            "not_measured": "a local Ray here needs a loopback-only network namespace: "
            ".ci/loopback ppfc-mj bench --sweep"}  # fmt: skip
    local = report["local"]
    report["local_vs_serial"] = round(local["runs_per_s"] / report["serial"]["runs_per_s"], 3)
    if "runs_per_s" in report["ray"]:
        report["ray_vs_local"] = round(report["ray"]["runs_per_s"] / local["runs_per_s"], 3)
        report["ray_vs_local_steady"] = round(
            report["ray"]["steady_runs_per_s"] / local["steady_runs_per_s"], 3)  # fmt: skip
    report["targets"] = _targets(report)
    from ppfc_mj.provenance import machine

    report["machine"] = machine()
    return report


def _targets(r: dict[str, Any]) -> dict[str, Any]:
    out = {
        "local_vs_serial": {"value": r["local_vs_serial"], "min": TARGETS["local_vs_serial_min"],
                            "met": r["local_vs_serial"] >= TARGETS["local_vs_serial_min"]},
        "overhead_per_run": {"value": r["overhead_per_run"], "max": TARGETS["overhead_max"],
                             "met": r["overhead_per_run"] < TARGETS["overhead_max"]},
    }  # fmt: skip
    if "ray_vs_local" in r:
        out["ray_vs_local"] = {"value": r["ray_vs_local"], "min": TARGETS["ray_vs_local_min"],
                               "met": r["ray_vs_local"] >= TARGETS["ray_vs_local_min"]}  # fmt: skip
    return out


def format_report(r: dict[str, Any]) -> str:
    machine = r["machine"]
    lines = [f"sweep benchmark: {r['runs']} runs ({r['samples']} samples x "
             f"{', '.join(r['controllers'])}, {r['duration_s']:g} s flights), {r['workers']} "
             f"workers, {machine['cpus']} CPUs (load {machine['load_1min']})"]  # fmt: skip
    lines.append(f"  per run: simulate {r['simulate_per_run_s'] * 1e3:.1f} ms, the sweep's path "
                 f"{r['sweep_per_run_s'] * 1e3:.1f} ms")  # fmt: skip
    for name in ("serial", "local", "ray"):
        m = r[name]
        if "not_measured" in m:
            lines.append(f"  {name:<13} not measured: {m['not_measured']}")
            continue
        steady = m.get("steady_runs_per_s")
        lines.append(f"  {name:<13} {m['wall_s']:8.2f} s  {m['runs_per_s']:7.2f} runs/s"
                     + (f"  (steady {steady:.2f} runs/s)" if steady else ""))  # fmt: skip
    for name, t in r["targets"].items():
        bound = f">= {t['min']}" if "min" in t else f"< {t['max']}"
        lines.append(f"  target {name}: {t['value']} ({bound}): {'met' if t['met'] else 'MISSED'}")
    return "\n".join(lines)


def run_from_args(args: argparse.Namespace) -> int:
    """``ppfc-mj bench --sweep``: measure, print, write ``--json``; exit 0 (1 with ``--check``
    and a missed target)."""
    report = run_sweep_benchmark(args.sweep_file, args.sweep_samples, args.workers, args.repeat)
    print(format_report(report))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {args.out}")
    missed = [name for name, t in report["targets"].items() if not t["met"]]
    return 1 if args.check and missed else 0
