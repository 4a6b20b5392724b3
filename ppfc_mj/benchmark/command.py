"""``ppfc-mj benchmark``: its arguments, help and the command itself."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

__all__ = [
    "COMMAND",
    "HELP",
    "DESCRIPTION",
    "EPILOG",
    "add_arguments",
    "run_from_args",
]

EXIT_DONE, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 2, 130

COMMAND = "benchmark"
HELP = "the formation-safety benchmark: every task of a suite, every controller, one report"
DESCRIPTION = (
    "Fly every task of the suite (default: the shipped benchmark/suite.yaml) for every "
    "controller on the same samples (paired; the samples' seeds are the suite's), without "
    "and/or with the safety filter, on the sweep's executors. Writes DIR/benchmark.json (suite "
    "name, version and digest, ppfc-mj and dependency versions, CPU, every task's rows), "
    "DIR/leaderboard.md, DIR/leaderboard.html and DIR/leaderboard.png (one table per task and "
    "the overall one; where each controller breaks), DIR/runs.parquet (every row) and "
    "DIR/tasks/<task>-<filter>/ (each task's sweep)."
)
EPILOG = (
    "Exit status: 0 when every row is written, whatever the verdicts (a measurement); 2 bad "
    "input (the suite, a controller, a tuned file, a --set key, an output folder that holds "
    "another benchmark); 130 interrupted (the finished rows are kept; --resume continues, also "
    "after the process was killed). A controller of one's own: --controllers ppfc "
    "mypkg.mod:MyController (docs/benchmark.md)."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from ppfc_mj.benchmark.kinds import CONTROLLERS, FILTERS

    p.add_argument("suite", type=Path, nargs="?", default=None,
                   help="suite YAML file (default: the shipped benchmark/suite.yaml)")  # fmt: skip
    p.add_argument("-o", "--out", type=Path, default=None, metavar="DIR",
                   help="output folder (default: runs/benchmark-NAME-VERSION)")  # fmt: skip
    p.add_argument("--controllers", nargs="+", default=list(CONTROLLERS), metavar="KIND",
                   help="controllers to fly, shipped kinds or module:Class (default: "
                   f"{' '.join(CONTROLLERS)})")  # fmt: skip
    p.add_argument("--filter", choices=list(FILTERS), default="both",
                   help="the safety filter: off, on, or both (each task flown twice; "
                   "default: both)")  # fmt: skip
    p.add_argument("--tuned", type=Path, default=None, metavar="DIR",
                   help="tuned gains: DIR/tuned_<kind>.yaml, whose controller mapping is set "
                   "on every task for that controller (default: the rule gains)")  # fmt: skip
    p.add_argument("--quick", action="store_true",
                   help="each task's quick form (2 samples, shortened, smaller): a smoke test "
                   "of every file, not a result")  # fmt: skip
    p.add_argument("--executor", choices=["local", "ray", "serial", "threads"], default="local",
                   help="where the runs fly (as ppfc-mj sweep): local process pool (default), "
                   "ray, serial (this process), threads")  # fmt: skip
    p.add_argument(
        "--address", default=None, metavar="ADDR", help="the Ray cluster to join (--executor ray)"
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help=f"worker processes (default: every core, {os.cpu_count()} here)",
    )
    p.add_argument("--seed", type=int, default=None,
                   help="add this to every task's seed (the rows are then not the suite's; "
                   "benchmark.json says so)")  # fmt: skip
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        help="every task's duration, s (marks the result modified)",
    )
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="set a scenario key on every task's base (repeatable; value is YAML; "
                   "marks the result modified)")  # fmt: skip
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the benchmark in DIR: skip the rows already written",
    )
    p.add_argument(
        "--force", action="store_true", help="start over in a DIR that holds an earlier benchmark"
    )
    p.add_argument("--no-plots", action="store_true", help="skip leaderboard.png")
    p.add_argument("--quiet", action="store_true", help="print only the overall table")


def run_from_args(args: argparse.Namespace) -> int:
    """``ppfc-mj benchmark``: plan, fly, write, print; the exit status of the epilog."""
    from ppfc_mj.benchmark.report import format_leaderboard, report, write_outputs
    from ppfc_mj.benchmark.run import BenchmarkInterrupted, Options, run_benchmark
    from ppfc_mj.benchmark.suite import read_suite
    from ppfc_mj.sweep.run import progress_printer

    if args.workers is not None and args.workers < 1:
        print(f"ppfc-mj: error: --workers: must be >= 1 (got {args.workers})", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.duration is not None and not args.duration > 0:
        print(f"ppfc-mj: error: --duration: must be > 0 (got {args.duration})", file=sys.stderr)
        return EXIT_BAD_INPUT
    twice = sorted({c for c in args.controllers if args.controllers.count(c) > 1})
    if twice:
        print(f"ppfc-mj: error: --controllers: {', '.join(twice)} named twice", file=sys.stderr)
        return EXIT_BAD_INPUT
    from ppfc_mj.control.base import ControllerLookupError, controller_class

    for k, kind in enumerate(args.controllers):  # before the header: a typo is one line
        try:
            controller_class(kind)
        except ControllerLookupError as exc:
            print(f"ppfc-mj: error: --controllers: controllers[{k}]: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    suite = read_suite(args.suite)
    out = args.out or Path("runs") / f"benchmark-{suite.name}-{suite.version}"
    opts = Options(controllers=tuple(args.controllers), filter=args.filter, quick=args.quick,
                   tuned=args.tuned, executor=args.executor, workers=args.workers,
                   address=args.address, seed=args.seed, duration=args.duration,
                   sets=tuple(args.overrides))  # fmt: skip
    say = (lambda *a: None) if args.quiet else (lambda m: print(m, file=sys.stderr, flush=True))
    header = (f"ppfc-mj benchmark: {suite.name} {suite.version} ({len(suite.config.tasks)} "
              f"tasks) x {len(opts.controllers)} controller(s) x filter {opts.filter} on "
              f"{opts.executor} into {out}")  # fmt: skip

    started = False

    def on_task(task: str, filt: str, k: int, n: int) -> None:
        nonlocal started
        if not started:  # once every task is planned: bad input stays one line
            started = True
            say(header)
        say(f"ppfc-mj benchmark: [{k}/{n}] {task}, filter {filt}")

    t0 = time.perf_counter()
    status = "completed"
    try:
        runs = run_benchmark(suite, out, opts, resume=args.resume, force=args.force,
                             on_task=on_task,
                             on_progress=None if args.quiet else progress_printer())  # fmt: skip
    except BenchmarkInterrupted as exc:
        runs, status = exc.runs, "interrupted"
    wall = time.perf_counter() - t0
    files = write_outputs(suite, runs, opts, out, status, wall, plots=not args.no_plots)
    text = format_leaderboard(suite, report(suite, runs, opts, status, wall))
    print(text.split("\n![")[0] if args.quiet else text)
    for run in runs:
        if run.status == "refused":
            say(f"ppfc-mj benchmark: {run.task} with the filter: refused ({run.reason})")
    for path in files:
        say(f"  wrote {path}")
    if status == "interrupted":
        print(
            "ppfc-mj benchmark: interrupted; ppfc-mj benchmark --resume continues it",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    return EXIT_DONE
