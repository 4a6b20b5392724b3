"""The arguments of ``ppfc-mj bench`` and ``python benchmarks/bench_speed.py``."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from ppfc_mj.arguments import add_flight, add_force, add_out, add_quiet, refuse_existing
from ppfc_mj.bench.measure import DEFAULT_STEPS, flight_overrides, row_steps, run_benchmark
from ppfc_mj.bench.report import _HEADER, _format_row, print_report

EXIT_MEASURED, EXIT_MISSED, EXIT_BAD_INPUT = 0, 1, 2

COMMAND = "bench"
HELP = "measure the closed loop against bare mj_step (N = 4, 16, 64 drones)"
DESCRIPTION = (
    "Speed benchmark (ppfc_mj.bench): bare mj_step, the closed loop and the closed loop with "
    "the recording, per physics step, for both rotor routes on generated grids of paper drones; "
    "then paper.yaml's 40 s run, `ppfc-mj run scenarios/paper.yaml` end to end and the kernel's "
    "compile time (skipped by --quick). Prints a table and the speed targets, each naming what "
    "is measured against what limit; writes the report as JSON where -o/--out says."
)
EPILOG = (
    "Exit status: 0 after measuring, whatever the targets (a measurement, not a gate); with "
    "--check, 1 when a measured target is missed; 2 a bad --controller. --controller K times "
    "the closed loop of controller K (ppfc, another shipped kind, or module:Class) on the same "
    "runs. Targets: closed/bare <= 2.5x at 4 drones and "
    "<= 1.5x at 64 (--world: <= 3x at 4); recording <= +20 % of the closed loop on paper.yaml "
    "(40 s); paper.yaml end to end <= 3 s. --sweep measures a Monte-Carlo sweep instead: the "
    "local pool and Ray against the same runs flown serially in one process "
    "(ppfc_mj.bench.sweep; Ray only inside a loopback-only network namespace: .ci/loopback)."
)


def add_arguments(p: argparse.ArgumentParser, default_json: Path | None = None) -> None:
    where = "none, nothing is written" if default_json is None else str(default_json)
    add_out(p, f"also write the report as JSON to FILE (default: {where})",
            default=default_json, aliases=["--json"], metavar="FILE")  # fmt: skip
    add_force(p, "an existing report FILE (checked before measuring)")
    if default_json is not None:  # a benchmarks/ script refreshes its committed result file
        p.set_defaults(force=True)
    add_flight(p, "every run measured", duration_help="the simulated seconds of every row (its "
               "physics steps, unless --steps) and of the paper runs")  # fmt: skip
    add_quiet(p, "rows and report (only the 'wrote FILE' line and the --check verdict)")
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
        "--estimator",
        choices=("ekf", "complementary"),
        default=None,
        help="each row also flies this estimator.kind and reports its cost against the same "
        "loop without it (all on the numpy loop, the one that flies estimators): the compiled "
        "filter and its numpy twin",
    )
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
    p.add_argument(
        "--batch", type=int, nargs="+", default=[], metavar="W",
        help="also fly W worlds of scenarios/paper_safe.yaml at once (run_batch, --workers "
        "threads, default 2; each the file's 40 s, or --duration) and report world-steps/s "
        "against the cores' bare limit",
    )  # fmt: skip
    p.add_argument(
        "--profile",
        action="store_true",
        help="instead: where a physics step of the compiled closed loop goes, per part of the "
        "kernel and of the controller's step (callback engine, each --drones and --routes), in "
        "us per step beside the unprofiled step and bare mj_step (in hover and from the flight's "
        "last state), and the floor of the laws' elementary functions against what the "
        "callback target leaves",
    )
    from ppfc_mj.bench.sweep import add_sweep_arguments

    add_sweep_arguments(p)


def run_from_args(args: argparse.Namespace) -> int:
    """Measure, print each row as it comes, then the rest; exit status per ``--check``."""
    if args.out is not None:
        refuse_existing(args.out, args.force)
    if args.sweep:  # ppfc-mj bench --sweep: ppfc_mj.bench.sweep
        from ppfc_mj.bench.sweep import run_from_args as sweep_benchmark

        return sweep_benchmark(args)
    if args.profile:
        return _profile(args)
    printed = []

    def show(row: dict) -> None:
        if args.quiet:
            return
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
        seed=args.seed, duration=args.duration, overrides=args.overrides,
        estimator=args.estimator,
    )  # fmt: skip
    if args.batch:  # many worlds at once (ppfc_mj.bench.batch), then the targets again
        from ppfc_mj.bench.batch import batch_row
        from ppfc_mj.bench.report import _targets

        sets = flight_overrides(args.seed, args.overrides)
        report["batch"] = [batch_row(w, args.workers or 2, args.duration, sets) for w in args.batch]
        report["targets"] = _targets(report)
    if not args.quiet:
        print_report(report, rows=False)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {args.out}")
    missed = [name for name, t in report["targets"].items() if not t["met"]]
    if args.check:
        if missed:
            print(f"--check: {len(missed)} target(s) missed: {', '.join(missed)}; exit 1")
            return EXIT_MISSED
        print("--check: every measured target met; exit 0")
        return EXIT_MEASURED
    if args.quiet:
        return EXIT_MEASURED
    print(
        f"exit 0: a measurement, not a gate ({len(missed)} target(s) missed; --check exits 1 "
        "on a missed target)"
    )
    return EXIT_MEASURED


def _profile(args: argparse.Namespace) -> int:
    """``--profile``: one profiled run per drone count and route, its table, the JSON."""
    from ppfc_mj.bench.profile import format_profile, profile_run
    from ppfc_mj.provenance import machine

    rows = []
    for n in args.drones:
        for route in args.routes:
            steps = row_steps(n, args.steps, args.duration)
            sets = flight_overrides(args.seed, args.overrides)
            try:
                row = profile_run(n, route, steps, args.controller, sets)
            except ValueError as exc:  # a controller without a compiled step
                print(f"ppfc-mj bench --profile: {exc}", file=sys.stderr)
                return EXIT_BAD_INPUT
            rows.append(row)
            if not args.quiet:
                print(format_profile(row), flush=True)
    if args.out is not None:
        report = {"profile": rows, "machine": machine()}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {args.out}")
    return EXIT_MEASURED


def main(argv: Sequence[str] | None = None, default_json: Path | None = None) -> int:
    p = argparse.ArgumentParser(description=DESCRIPTION, epilog=EPILOG)
    add_arguments(p, default_json)
    return run_from_args(p.parse_args(argv))
