"""``ppfc-mj compare``: its arguments, help and the command itself."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ppfc_mj.arguments import add_flight, add_force, add_out, add_quiet
from ppfc_mj.compare.report import format_table, write_outputs
from ppfc_mj.compare.runs import (
    EXIT_INTERRUPTED,
    CompareError,
    ControllerRun,
    fly,
    plan_comparison,
    tuned_blocks,
)

__all__ = ["COMMAND", "HELP", "DESCRIPTION", "EPILOG", "add_arguments", "run_from_args"]

COMMAND = "compare"
HELP = "fly one scenario with several controllers; one table, JSON, CSV and recording"
DESCRIPTION = (
    "Fly the same scenario (same seed, start, reference, truth and noise) with each controller "
    "of --controllers, every one with controller.on_breach: continue so that each flies the "
    "whole scenario and a funnel breach is counted, not a stop. Prints one table (rows: the "
    "controllers; the Table 3 metrics, minimum distance with pair and time, max |E|/rho, funnel "
    "breaches, contacts, steady position error, peak rotor command, verdict) and writes "
    "DIR/compare.json, DIR/compare.csv and DIR/compare.rrd (every controller's formation and "
    "distance curve in one recording, one colour each). Never overwrites an earlier compare in "
    "DIR unless --force. Progress on stderr, one line as each controller starts and finishes."
)
EPILOG = (
    "Exit status: 0 when every controller's run completed, whatever the verdicts (a "
    "measurement, not a gate); 2 bad input (an unknown controller, with did-you-mean); 3 a run "
    "diverged, 4 a run failed with an internal error (named on stderr; the other controllers' "
    "results are written all the same); 130 interrupted (what finished is written). A "
    "module:Class of your own needs its module on the Python path, e.g. PYTHONPATH=examples "
    "ppfc-mj compare scenarios/paper_safe.yaml --controllers ppfc my_controller:FormationPD. "
    "Details: docs/compare.md."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scenario", type=Path, nargs="?", default=None,
        help="scenario YAML file (with --tuned: default its first tuned file)",
    )  # fmt: skip
    p.add_argument("--tuned", type=Path, default=None, metavar="DIR",
                   help="a ppfc-mj tune folder: every tuned_<controller>.yaml in it flies with "
                   "its tuned gains (default --controllers: those of the folder)")  # fmt: skip
    p.add_argument(
        "--controllers", nargs="+", default=None, metavar="KIND",
        help="controller kinds to fly, in this order: shipped names or module:Class of your own "
        "(default: every controller that ships with ppfc-mj)",
    )  # fmt: skip
    add_out(p, "output folder (default: runs/compare-NAME-TIME)")
    add_flight(p, "every controller's run")
    p.add_argument(
        "--filter", choices=("none", "cbf", "both"), default=None,
        help="the safety filter for every run: none, cbf, or both (each controller twice, rows "
        "KIND and KIND+cbf; same scenario and seed); default: the scenario's safety_filter",
    )  # fmt: skip
    p.add_argument(
        "--ablations", action="store_true",
        help="also fly ppfc without its observer and networks (row ppfc-no-estimators) and "
        "each baseline with the PPF law's disturbance observer (rows KIND+observer): the law "
        "apart from the estimators",
    )  # fmt: skip
    p.add_argument("--no-record", action="store_true", help="skip DIR/compare.rrd")
    add_force(p, "an earlier compare in --out")
    add_quiet(p, "progress lines and table (the files are written all the same)")
    p.add_argument(
        "--keep-runs", action="store_true",
        help="also write each controller's summary.json into DIR/KIND/",
    )  # fmt: skip


def run_from_args(args: argparse.Namespace) -> int:
    """``ppfc-mj compare``: plan, fly, write, print; the exit status of the module docstring."""
    import sys

    from ppfc_mj.outputs import default_out_dir, prepare_out_dir, write_text_atomic
    from ppfc_mj.sim.budget import available_memory, check_fits, estimate

    scenario = args.scenario
    if scenario is None:
        if args.tuned is None:
            raise CompareError("compare needs a scenario file, or --tuned DIR")
        tuned_blocks(args.tuned)  # the folder checked before its files are globbed
        scenario = sorted(args.tuned.glob("tuned_*.yaml"))[0]
    comparison = plan_comparison(
        scenario, args.controllers, overrides=args.overrides, seed=args.seed,
        duration=args.duration, filter=args.filter, tuned=args.tuned, ablations=args.ablations,
    )  # fmt: skip
    limit = available_memory()
    for run in comparison.runs:  # one run at a time is in memory (each is reduced to its trace)
        if limit is not None:
            check_fits(run.spec, estimate(run.spec, recording=False), limit,
                       "the memory available on this machine")  # fmt: skip
    s = comparison.scenario
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out = args.out or default_out_dir(Path("runs"), f"compare-{s.name}-{stamp}")
    prepare_out_dir(out, args.force)
    for stale in ("error.txt", *(() if not args.no_record else ("compare.rrd",))):
        (out / stale).unlink(missing_ok=True)  # an earlier compare's (--force)
    total = len(comparison.runs)

    def say(text: str) -> None:
        if not args.quiet:
            print(f"ppfc-mj compare: {text}", file=sys.stderr, flush=True)

    def start(k: int, run: ControllerRun) -> None:
        say(f"[{k + 1}/{total}] {run.label}: flying {s.name} for {s.duration:g} s "
            f"({run.backend} backend)")  # fmt: skip

    def done(k: int, run: ControllerRun, wall: float) -> None:
        verdict = f", {run.row['verdict']}" if run.row else ""
        say(f"[{k + 1}/{total}] {run.label}: {run.status}{verdict} in {wall:.2f} s")

    for note in comparison.notes:
        say(note)
    fly(comparison, on_start=start, on_done=done)
    if comparison.interrupted:
        names = ", ".join(r.label for r in comparison.finished) or "none"
        say(f"interrupted; writing what finished ({names})")
    try:
        written = write_outputs(comparison, out, record=not args.no_record,
                                keep_runs=args.keep_runs)  # fmt: skip
    except KeyboardInterrupt:
        say("interrupted while writing the outputs (each file is complete or absent)")
        return EXIT_INTERRUPTED
    failed = [r for r in comparison.runs if r.status in ("diverged", "error")]
    traces = [f"--- {r.label}: {r.reason}\n{r.traceback}" for r in failed if r.traceback]
    if traces:
        write_text_atomic(out / "error.txt", "\n".join(traces))
    for r in failed:
        where = f" (traceback in {out / 'error.txt'})" if r.traceback else ""
        print(f"ppfc-mj compare: {r.label} {r.status}: {r.reason}{where}; the other controllers' "
              "results are written", file=sys.stderr)  # fmt: skip
    if args.quiet:
        return comparison.exit_code()
    print(format_table(comparison))
    for path in written:
        print(f"  wrote {path}" + (f"  (open it with: rerun {path})" if path.suffix == ".rrd"
                                   else ""))  # fmt: skip
    return comparison.exit_code()
