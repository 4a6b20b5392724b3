"""``ppfc-mj sweep``: its arguments, help and the command itself."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ppfc_mj.arguments import add_flight, add_force, add_out, add_quiet

__all__ = ["COMMAND", "HELP", "DESCRIPTION", "EPILOG", "add_arguments", "run_from_args"]

EXIT_DONE, EXIT_INCOMPLETE, EXIT_INTERRUPTED = 0, 5, 130

COMMAND = "sweep"
HELP = "Monte-Carlo sweep: fly a scenario over many sampled variations; how often is it safe?"
DESCRIPTION = (
    "Fly the sweep file's base scenario SAMPLES times with the keys of its vary block drawn per "
    "sample (numpy SeedSequence(seed): sample k gets child k, whatever the executor or the "
    "number of workers), each sample by every controller of its controllers list (paired). "
    "Workers warm the compiled kernel once and never record. Writes DIR/runs.parquet (one row "
    "per sample and controller, written as runs finish), DIR/sweep.json (per controller the "
    "safe fraction with its Wilson 95 % interval, minimum-distance quantiles, the worst sample; "
    "the paired difference), DIR/worst_<controller>.yaml (the worst sample, runnable with "
    "ppfc-mj run), DIR/sweep.png and DIR/sweep.html; prints the aggregates."
)
EPILOG = (
    "Exit status: 0 when every row is written, whatever the verdicts (a measurement, not a "
    "gate; error and timeout rows are counted in the table); 2 bad input (the sweep file, its "
    "base scenario, a vary key, an output folder that holds another sweep or that another "
    "ppfc-mj process is writing into) or a full disk (the rows written so far are kept; "
    "--resume continues); 5 incomplete: runs the infrastructure could not fly (a worker or a "
    "Ray node lost on each of its 3 attempts, an executor that failed) are not rows and not in "
    "the table, which covers the others; a last line says how many and how to resume (--resume "
    "flies them, on any executor); 130 interrupted (the finished rows are kept in "
    "DIR/runs.parquet; --resume continues). Ray: pip install "
    "'ppfc-mj[ray]'; --executor ray starts a local Ray unless --address names a cluster. "
    "Sweep keys and columns: docs/sweeps.md."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("sweep", type=Path, help="sweep YAML file (docs/sweeps.md)")
    add_out(p, "output folder (default: runs/sweep-NAME)")
    add_flight(
        p, "every sample's run",
        seed_help="override the sweep file's seed (every sample's seed is drawn from it)",
        duration_help="override the sweep file's duration of every run (s)",
        set_help="override a key of the base scenario for every sample, e.g. --set "
        "funnel.rho0=3.0 (repeatable; the value is YAML; a varied key is still drawn)",
    )  # fmt: skip
    p.add_argument(
        "--executor", choices=["local", "ray", "serial", "threads"], default="local",
        help="local: a process pool on this machine (default); ray: Ray tasks (a local Ray, or "
        "--address); serial: every run in this process, one after the other; threads: the "
        "compiled runs as worlds in C threads of this process (the callback engine), the rest "
        "in the local pool",
    )  # fmt: skip
    p.add_argument("--address", default=None, metavar="ADDR",
                   help="the Ray cluster to join (ray.init(address=ADDR); 'auto': the running "
                   "one); default: start a local Ray")  # fmt: skip
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help=f"worker processes, or a local Ray's CPUs (default: every core, "
                   f"{os.cpu_count()} here)")  # fmt: skip
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the sweep in DIR: skip the rows already written",
    )
    add_force(p, "an earlier sweep in --out (start over)")
    add_quiet(p, "progress, table and file list")
    p.add_argument("--no-plots", action="store_true", help="skip sweep.png and sweep.html")


def run_from_args(args: argparse.Namespace) -> int:
    """``ppfc-mj sweep``: plan, fly, write, print; the exit status of the epilog."""
    from ppfc_mj.sweep.aggregate import format_summary
    from ppfc_mj.sweep.run import SweepInterrupted, progress_printer, run_sweep
    from ppfc_mj.sweep.spec import read_sweep

    if args.workers is not None and args.workers < 1:
        print(f"ppfc-mj: error: --workers: must be >= 1 (got {args.workers})", file=sys.stderr)
        return 2
    sweep = read_sweep(args.sweep, seed=args.seed, duration=args.duration,
                       overrides=args.overrides)  # fmt: skip
    out = args.out or Path("runs") / f"sweep-{sweep.name}"
    where = {"serial": "this process", "local": f"{args.workers or os.cpu_count()} workers",
             "threads": f"{args.workers or os.cpu_count()} threads of this process",
             "ray": f"Ray at {args.address}" if args.address else
             f"a local Ray of {args.workers or os.cpu_count()} CPUs"}[args.executor]  # fmt: skip

    def announce() -> None:  # once the inputs and the folder are checked: bad input is one line
        if args.quiet:
            return
        for note in sweep.notes:
            print(f"ppfc-mj sweep: {note}", file=sys.stderr)
        print(
            f"ppfc-mj sweep: {sweep.name}: {sweep.config.samples} samples x "
            f"{len(sweep.controllers)} controller(s) ({', '.join(sweep.controllers)}) on "
            f"{args.executor} ({where}) into {out}",
            file=sys.stderr,
            flush=True,
        )

    try:
        outcome = run_sweep(
            sweep,
            out,
            executor=args.executor,
            workers=args.workers,
            address=args.address,
            resume=args.resume,
            force=args.force,
            plots=not args.no_plots,
            on_progress=None if args.quiet else progress_printer(),
            on_start=announce,
        )
    except SweepInterrupted as exc:
        print(f"ppfc-mj sweep: {exc}", file=sys.stderr)
        print(format_summary(sweep, exc.outcome.aggregates))
        return EXIT_INTERRUPTED
    if outcome.skipped:
        print(
            f"ppfc-mj sweep: resumed: {outcome.skipped} rows were already written", file=sys.stderr
        )
    incomplete = outcome.status == "incomplete"
    if args.quiet and not incomplete:
        return EXIT_DONE
    print(
        f"sweep {sweep.name}: {len(outcome.rows)} rows in {outcome.wall_s:.1f} s ({args.executor})"
    )
    print(format_summary(sweep, outcome.aggregates))
    for path in outcome.files:
        print(f"  wrote {path}")
    if incomplete:
        print(f"ppfc-mj sweep: incomplete: {outcome.note}: ppfc-mj sweep {args.sweep} --out "
              f"{out} --resume", file=sys.stderr)  # fmt: skip
        return EXIT_INCOMPLETE
    return EXIT_DONE
