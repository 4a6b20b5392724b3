"""``ppfc-mj tune``: its arguments, help and the command itself."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ppfc_mj.arguments import add_flight

__all__ = ["COMMAND", "HELP", "DESCRIPTION", "EPILOG", "add_arguments", "run_from_args"]

EXIT_DONE, EXIT_INTERRUPTED = 0, 130

COMMAND = "tune"
HELP = "tune every controller's gains with the same budget on a distribution; check held out"
DESCRIPTION = (
    "Tune the gains of each controller of the tune file (or --controllers) with Optuna: every "
    "controller gets the same number of trials on the same tuning samples of the tune's sweep "
    "(samples 0..N-1 of its SeedSequence(seed)); a trial flies them all with the trial's gains. "
    "Objective (default): maximise the safe fraction over all tuning samples (an error, "
    "time-out or divergence counts as unsafe), then minimise rms_position_steady_m and "
    "rms_thrust_deviation_n; the chosen point is the lexicographic best of the Pareto front, "
    "or the untuned gains where no trial beats them. Then the chosen and the untuned gains fly "
    "the held-out samples N..N+M-1, never seen by the tuner. Writes DIR/tuned_<kind>.yaml "
    "(runnable with ppfc-mj run), DIR/study.journal (Optuna's journal: --resume), DIR/tune.json, "
    "DIR/tune.png, DIR/tune.html; prints a table."
)
EPILOG = (
    "Exit status: 0 done (a measurement, not a gate); 2 bad input (the tune file, its sweep or "
    "base scenario, a search-space key or range, an objective metric, an output folder that "
    "holds another tune); 130 interrupted (complete trials are kept in DIR/study.journal, the "
    "ones in flight are marked failed; --resume continues). Tune keys, default search spaces, "
    "the objective: docs/tune.md."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("tune", type=Path, help="tune YAML file (docs/tune.md)")
    p.add_argument("--controllers", nargs="+", default=None, metavar="K",
                   help="the controllers to tune (default: the tune file's)")  # fmt: skip
    p.add_argument("--trials", type=int, default=None, metavar="N",
                   help="complete trials per controller (default: the file's, 100)")  # fmt: skip
    p.add_argument("-o", "--out", type=Path, default=None, metavar="DIR",
                   help="output folder (default: runs/tune-NAME)")  # fmt: skip
    p.add_argument("--executor", choices=["local", "ray", "serial", "threads"], default="local",
                   help="where the runs fly, as for ppfc-mj sweep: local (a process pool, "
                   "default), ray, serial (this process), threads (callback engine)")  # fmt: skip
    p.add_argument("--address", default=None, metavar="ADDR",
                   help="Ray cluster to join (--executor ray; default: a local Ray)")  # fmt: skip
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help=f"worker processes, threads or a local Ray's CPUs (default: every core, "
                   f"{os.cpu_count()} here); with one, trials run one after the other")  # fmt: skip
    add_flight(
        p,
        "every run",
        seed_help="the sampler's seed (default: the file's sampler.seed, 0)",
        duration_help="the duration of every run (s; default: the sweep's)",
        set_help="override a key of the base scenario (repeatable; the value is YAML)",
    )
    p.add_argument("--resume", action="store_true",
                   help="continue the tune in DIR (its complete trials are kept)")  # fmt: skip
    p.add_argument("--force", action="store_true",
                   help="start over in a DIR that holds an earlier tune")  # fmt: skip
    p.add_argument("--quiet", action="store_true", help="no line per trial")
    p.add_argument("--no-plots", action="store_true", help="skip tune.png and tune.html")


def run_from_args(args: argparse.Namespace) -> int:
    """``ppfc-mj tune``: plan, tune, check, write, print; the exit status of the epilog."""
    from ppfc_mj.tune.report import format_table
    from ppfc_mj.tune.run import TuneInterrupted, run_tune
    from ppfc_mj.tune.spec import read_tune

    for name in ("workers", "trials"):
        value = getattr(args, name)
        if value is not None and value < 1:
            print(f"ppfc-mj: error: --{name}: must be >= 1 (got {value})", file=sys.stderr)
            return 2
    if args.duration is not None and not args.duration > 0:
        print(f"ppfc-mj: error: --duration: must be > 0 (got {args.duration})", file=sys.stderr)
        return 2
    tune = read_tune(args.tune, tuple(args.controllers) if args.controllers else None,
                     args.trials, args.seed, args.duration, tuple(args.overrides))  # fmt: skip
    out = args.out or Path("runs") / f"tune-{tune.name}"
    for note in tune.sweep.notes:
        print(f"ppfc-mj tune: {note}", file=sys.stderr)
    print(
        f"ppfc-mj tune: {tune.name}: {len(tune.controllers)} controller(s) "
        f"({', '.join(tune.controllers)}) x {tune.config.trials} trials x {tune.samples} tuning "
        f"samples, {tune.test_samples} held out, on {args.executor} into {out}",
        file=sys.stderr,
        flush=True,
    )

    def on_trial(kind: str, done: int, total: int, ev) -> None:
        if not args.quiet:
            means = ", ".join(f"{k} {v:.4g}" for k, v in ev.means.items())
            print(f"ppfc-mj tune: {kind} trial {done}/{total}: {tune.config.objective.maximize} "
                  f"{ev.fraction:.3f}, {means}", file=sys.stderr, flush=True)  # fmt: skip

    try:
        outcome = run_tune(tune, out, executor=args.executor, workers=args.workers,
                           address=args.address, resume=args.resume, force=args.force,
                           plots=not args.no_plots, on_trial=on_trial)  # fmt: skip
    except TuneInterrupted as exc:
        print(f"ppfc-mj tune: {exc}", file=sys.stderr)
        print(format_table(tune, exc.outcome.controllers))
        return EXIT_INTERRUPTED
    print(f"tune {tune.name}: {outcome.wall_s:.1f} s ({args.executor})")
    print(format_table(tune, outcome.controllers))
    for path in outcome.files:
        print(f"  wrote {path}")
    return EXIT_DONE
