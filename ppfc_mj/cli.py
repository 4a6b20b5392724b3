"""The ``ppfc-mj`` command: run, validate and export scenarios.

Exit codes of ``run``: 0 completed and safe; 1 a safety criterion failed (minimum distance below
the safety distance, a drone-drone contact, a funnel breach; ``controller.on_breach: stop`` ends
the run at the breach); 2 bad input (including an output folder that holds an earlier run,
without ``--force``, one another ``ppfc-mj`` process is writing into, and
``safety.require_certificate`` with a certificate that fails) or bad ground (outputs that do not
fit the free disk space, or a full disk or an unwritable folder while writing them: one line
naming the file, what was written intact, nothing cut left under a final name);
3 the simulation diverged; 4 an internal error (a bug: one line on stderr, the traceback in
``DIR/error.txt``); 130 interrupted. Partial runs (1 after a stop, 3, 4, 130) still write
``summary.json`` (status and reason) and, where they can, ``recording.rrd``.

Before a run starts, ``run`` and ``validate`` estimate its peak memory, result size and time
(:mod:`ppfc_mj.sim.budget`) and refuse it (exit 2) when it would need more memory than the
machine has available, or than ``--max-memory``, and ``run`` refuses one whose outputs would not
fit the disk space free in ``--out`` (:func:`ppfc_mj.sim.budget.check_disk`).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from ppfc_mj.arguments import (
    EXIT_BAD_INPUT,
    EXIT_DIVERGED,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_UNSAFE,
    add_flight,
    add_force,
    add_out,
    add_quiet,
    add_set,
    exit_code_epilog,
    refuse_existing,
)
from ppfc_mj.errors import PpfcError, ScenarioError

__all__ = ["main"]

EXIT_SAFE = EXIT_OK
ERROR_FILE = "error.txt"
SCENARIO_FILE = "scenario.yaml"  # the effective scenario of a run, beside its summary


class _OneLineParser(argparse.ArgumentParser):
    """Usage errors as one line on stderr and exit 2, like every other bad input."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _parser() -> argparse.ArgumentParser:
    p = _OneLineParser(
        prog="ppfc-mj",
        description="MuJoCo testbed for safe quadrotor formation flight under "
        "prescribed-performance control (PPF + disturbance observer + RBF networks).",
        epilog=exit_code_epilog() + "\n\nScenario keys: docs/scenarios.md; the command grammar: "
        "docs/cli.md.\nExample: ppfc-mj run scenarios/paper.yaml --out runs/paper",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--version", action=_Version, nargs=0,
        help="print the ppfc-mj version and those of its main dependencies, and exit",
    )  # fmt: skip
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser(
        "run",
        help="run a scenario headless, write summary.json and recording.rrd",
        description="Run a scenario headless. Writes DIR/summary.json and DIR/recording.rrd "
        "and prints the metrics beside the paper's Table 3 and every safety criterion that "
        "failed. Never overwrites an earlier run in DIR unless --force. Refuses a run whose "
        "estimated peak memory exceeds the memory available (or --max-memory), or whose "
        "outputs would not fit the free disk space. Exit codes: "
        "0 safe, 1 unsafe, 2 bad input, too big, or outputs that cannot be written (a full "
        "disk; what was written stays intact), 3 diverged, 4 internal error (traceback in "
        "DIR/error.txt), 130 interrupted (partial results are written).",
    )
    run.add_argument("scenario", type=Path, help="scenario YAML file")
    add_out(run, "output folder (default: runs/NAME-TIME)")
    add_flight(run)
    run.add_argument("--no-record", action="store_true", help="skip the Rerun recording")
    add_force(run, "an earlier run in --out")
    add_quiet(run, "progress bar, no table")
    run.add_argument(
        "--max-memory", type=_size, default=None, metavar="SIZE",
        help="refuse runs estimated to need more, e.g. 3G (default: the memory available)",
    )  # fmt: skip
    from ppfc_mj.video import add_watch_options

    add_watch_options(run)  # --live, --connect, --video and the video's options

    val = sub.add_parser(
        "validate",
        help="check scenarios without running them; print the a-priori safety certificate",
        description="Check schema, physical sense, topology reachability and |E(0)| < rho0, "
        "print the a-priori safety certificate and the run's estimated peak memory, result size "
        "and time. Exit 0 when every file is valid and fits, else 2.",
    )
    val.add_argument(
        "scenarios", type=Path, nargs="+",
        help="scenario YAML files, or folders (every *.yaml / *.yml under them)",
    )  # fmt: skip
    add_flight(val, "every file's run")
    add_quiet(val, "certificate and estimate lines (only the files that fail)")
    val.add_argument(
        "--max-memory", type=_size, default=None, metavar="SIZE",
        help="refuse runs estimated to need more, e.g. 3G (default: the memory available)",
    )  # fmt: skip
    val.add_argument(
        "--no-record", action="store_true", help="estimate a run without the recording"
    )

    exp = sub.add_parser(
        "export-model",
        help="write the composed MuJoCo model of a scenario as one MJCF file",
        description="Write exactly the model that `run` simulates as one standalone MJCF file "
        "(open it with `python -m mujoco.viewer --mjcf FILE`); its keyframe `initial` holds "
        "the scenario's initial state. Never overwrites an existing file unless --force.",
    )
    exp.add_argument("scenario", type=Path, help="scenario YAML file")
    add_out(exp, "MJCF file to write", required=True, aliases=["--output"], metavar="FILE")
    add_set(exp)
    add_force(exp, "an existing file")
    add_quiet(exp, "'wrote FILE' line")

    snap = sub.add_parser(
        "snapshot",
        help="save a PNG of a run's recording in the Rerun viewer's default layout",
        description="Open DIR/recording.rrd in the real Rerun web viewer (served on 127.0.0.1) "
        "in headless Chromium and save a PNG of the default layout. Needs Debian's chromium "
        "package (apt-get install chromium); takes about 30-60 s (minutes for 64 drones).",
    )
    snap.add_argument("run_dir", type=Path, help="a run's output folder (or its .rrd file)")
    add_out(snap, "PNG to write (default: DIR/snapshot.png)", aliases=["--output"], metavar="FILE")
    add_force(snap, "an existing PNG")
    add_quiet(snap, "'wrote FILE' line")
    snap.add_argument("--width", type=int, default=1600, help="image width, pixels (default 1600)")
    snap.add_argument("--height", type=int, default=1000, help="image height, px (default 1000)")
    snap.add_argument(
        "--wait",
        type=float,
        default=180.0,
        metavar="SECONDS",
        help="give up when the viewer shows no data after this long (default 180)",
    )

    for tool in _tools():  # their own arguments, help and code
        cmd = sub.add_parser(tool.COMMAND, help=tool.HELP, description=tool.DESCRIPTION,
                             epilog=tool.EPILOG)  # fmt: skip
        tool.add_arguments(cmd)
    return p


def _tools() -> tuple:
    """The commands that live in their own package (``COMMAND``, ``HELP``, ``DESCRIPTION``,
    ``EPILOG``, ``add_arguments``, ``run_from_args``); importing them is cheap (argparse and
    strings only, the work is imported inside ``run_from_args``)."""
    from ppfc_mj import bench, benchmark, claims, compare, sweep, tune, video

    return (bench, compare, claims, sweep, tune, benchmark, video)


class _Version(argparse.Action):
    """``--version``: one unwrapped line (argparse's own action re-wraps it to the terminal)."""

    def __call__(self, parser, namespace, values, option_string=None) -> NoReturn:
        from ppfc_mj.provenance import describe

        print(describe())
        parser.exit(EXIT_SAFE)


def _size(text: str) -> int:
    from ppfc_mj.sim.budget import parse_size

    try:
        return parse_size(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def main(argv: Sequence[str] | None = None) -> int:
    from ppfc_mj.outputs import release_out_dirs

    try:
        return _main(argv)
    finally:
        release_out_dirs()  # the output folders this command held (ppfc_mj.outputs)


def _main(argv: Sequence[str] | None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "run":
            return _run(args)
        if args.command == "validate":
            return _validate(args)
        if args.command == "export-model":
            return _export(args)
        if args.command == "snapshot":
            return _snapshot(args)
        tools = {tool.COMMAND: tool for tool in _tools()}
        if args.command in tools:
            return tools[args.command].run_from_args(args)
    except PpfcError as exc:
        print(f"ppfc-mj: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        # Before the simulation loop (loading, building the model): nothing was computed yet.
        # Inside the loop, Ctrl-C ends the run with partial results (see _run).
        print("ppfc-mj: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # a bug: one line here, the traceback in a file
        _internal_error(_internal(exc), traceback.format_exc(), None)
        return EXIT_INTERNAL
    return EXIT_BAD_INPUT


def _internal(exc: BaseException, doing: str = "") -> str:
    """``internal error [doing]: Type: message``."""
    return f"internal error{' ' + doing if doing else ''}: {type(exc).__name__}: {exc}"


def _internal_error(what: str, trace: str, out: Path | None) -> Path:
    """Write ``trace`` to ``out/error.txt`` (or a temporary file); say ``what`` in one line."""
    path = None
    if out is not None:
        try:
            (out / ERROR_FILE).write_text(trace)
            path = out / ERROR_FILE
        except OSError:
            pass
    if path is None:
        fd, name = tempfile.mkstemp(prefix="ppfc-mj-error-", suffix=".txt")
        with open(fd, "w") as f:
            f.write(trace)
        path = Path(name)
    print(f"ppfc-mj: {what} (traceback in {path})", file=sys.stderr)
    return path


def _memory_limit(max_memory: int | None) -> tuple[int | None, str]:
    from ppfc_mj.sim.budget import available_memory

    if max_memory is not None:
        return max_memory, "--max-memory"
    return available_memory(), "the memory available on this machine"


def _check_budget(spec, recording: bool, max_memory: int | None):
    """The run's :class:`~ppfc_mj.sim.budget.Estimate`; raises when it does not fit."""
    from ppfc_mj.sim.budget import check_fits, estimate

    est = estimate(spec, recording=recording)
    limit, name = _memory_limit(max_memory)
    if limit is not None:
        check_fits(spec, est, limit, name)
    return est


def _load(
    path: Path,
    overrides: Sequence[str] = (),
    seed: int | None = None,
    duration: float | None = None,
):
    """The built run of a scenario file (read, overridden, built and checked once)."""
    from ppfc_mj.api import build_checked
    from ppfc_mj.scenario import read_scenario

    scenario = read_scenario(path, overrides).with_overrides(seed=seed, duration=duration)
    return build_checked(scenario)


def _run(args: argparse.Namespace) -> int:
    from ppfc_mj.analysis.verdict import why_unsafe
    from ppfc_mj.outputs import (
        default_out_dir,
        prepare_out_dir,
        write_json_atomic,
        write_text_atomic,
    )

    spec = _load(args.scenario, args.overrides, args.seed, args.duration)
    est = _check_budget(spec, not args.no_record, args.max_memory)  # before anything is big
    scenario = spec.scenario
    if args.out is None:
        out = default_out_dir(Path("runs"), f"{scenario.name}-{time.strftime('%Y%m%d-%H%M%S')}")
    else:
        out = args.out
    from ppfc_mj.sim.budget import check_disk

    check_disk(spec, est, out)  # before anything is written
    prepare_out_dir(out, args.force)
    (out / ERROR_FILE).unlink(missing_ok=True)  # an earlier run's (--force)
    write_text_atomic(out / SCENARIO_FILE, _effective_scenario(args.scenario, scenario))

    from ppfc_mj.api import simulate

    started = False

    def announce(step: int, total: int) -> None:
        nonlocal started
        if not started and not args.quiet:
            started = True
            print(
                f"ppfc-mj: {scenario.name}: simulating {scenario.duration:g} s "
                f"({total} steps) into {out} (estimated {est.describe()}); Ctrl-C stops and "
                "keeps the partial results",
                file=sys.stderr,
                flush=True,
            )

    progress = sys.stderr.isatty() and not args.quiet
    summary_path, recording_path = out / "summary.json", out / "recording.rrd"
    from ppfc_mj.video import film_for_run, live_for_run, run_video_spec

    video_path, filming = out / "video.mp4", run_video_spec(args)  # bad options: before the run
    live = live_for_run(spec, args)
    try:
        result = simulate(spec, progress=progress, on_block=announce,
                          on_rows=live.rows if live is not None else None)  # fmt: skip
    except Exception as exc:  # outside the loop (building the parts, the summary): no result
        reason = _internal(exc)
        write_json_atomic(summary_path, _error_summary(spec, reason))
        _internal_error(reason, traceback.format_exc(), out)
        return EXIT_INTERNAL
    code = {
        "interrupted": EXIT_INTERRUPTED, "diverged": EXIT_DIVERGED, "error": EXIT_INTERNAL
    }.get(result.status)  # fmt: skip
    written: list[Path] = []
    summary = result.summary
    try:
        # The summary first: it is small and says what happened; the recording takes longer.
        write_json_atomic(summary_path, summary)
        written.append(summary_path)
        if live is not None:
            live.finish(result, summary)
        video = film_for_run(result, video_path, filming, progress)
        if video is not None:
            written.append(video_path)
        elif args.force:
            video_path.unlink(missing_ok=True)  # no stale video beside the summary
        if args.no_record:
            if args.force:
                recording_path.unlink(missing_ok=True)  # no stale recording beside the summary
        else:
            from ppfc_mj.record import write_recording

            write_recording(result, recording_path, summary, video=video)
            written.append(recording_path)
    except KeyboardInterrupt:
        # write_json_atomic and write_recording leave nothing half-written under a final name;
        # an earlier run's recording (--force) must not stay beside this run's summary.
        if summary_path in written:
            recording_path.unlink(missing_ok=True)
        kept = ", ".join(str(p) for p in written) or "nothing"
        print(f"ppfc-mj: interrupted while writing the outputs; written: {kept}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except PpfcError as exc:  # a full disk, a folder gone unwritable: bad ground, not a bug
        # Nothing half-written under a final name (temporary names, checked, then renamed); a
        # summary written before the recording failed stays, intact, beside no recording.
        recording_path.unlink(missing_ok=True)
        kept = ", ".join(str(p) for p in written) or "nothing"
        print(f"ppfc-mj: error: {exc}; written: {kept}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # the run is fine, writing its outputs failed: say so in both
        recording_path.unlink(missing_ok=True)
        where = "the summary" if summary_path not in written else "the recording"
        reason = _internal(exc, f"writing {where}")
        fallback = {**summary, "status": "error", "reason": reason, "partial": True}
        write_json_atomic(summary_path, fallback if summary_path in written else
                          _error_summary(spec, reason))  # fmt: skip
        _internal_error(reason, traceback.format_exc(), out)
        return EXIT_INTERNAL
    if result.status == "error":
        _internal_error(result.reason, result.traceback, out)
    if args.quiet:
        if result.status != "error":
            for reason in why_unsafe(summary):
                print(f"ppfc-mj: {summary['scenario']}: {reason}", file=sys.stderr)
    else:
        from ppfc_mj.report import print_report

        print_report(summary, scenario, out, recorded=not args.no_record)
    if code is not None:
        return code
    return EXIT_SAFE if summary["safe"] else EXIT_UNSAFE


def _effective_scenario(path: Path, scenario) -> str:
    """``DIR/scenario.yaml``: what ran, re-runnable as it is (``ppfc-mj run DIR/scenario.yaml``)."""
    from ppfc_mj.provenance import VERSION
    from ppfc_mj.scenario.load import effective_yaml

    header = [
        f"The scenario this run flew: {path}, as ppfc-mj {VERSION} read it, every key spelt out.",
        "Overrides: " + (", ".join(scenario.overrides) or "none") + " (applied below).",
        "Re-run it as it is: ppfc-mj run THIS_FILE --out NEW_DIR",
    ]
    return effective_yaml(scenario, header)


def _error_summary(spec, reason: str) -> dict:
    """The summary of a run that produced no result: what it was and why it stopped."""
    from ppfc_mj.provenance import VERSION, versions

    s = spec.scenario
    return {
        "scenario": s.name, "seed": s.seed, "source_file": s.source_file,
        "overrides": list(s.overrides), "ppfc_mj_version": VERSION, "versions": versions(),
        "status": "error", "reason": reason,
        "partial": True, "duration_s": s.duration, "simulated_s": 0.0,
        "n_drones": s.n_drones, "safe": None, "events": [],
    }  # fmt: skip


def _validate(args: argparse.Namespace) -> int:
    from ppfc_mj.analysis.certificate import certify
    from ppfc_mj.scenario import scenario_files
    from ppfc_mj.sim.budget import BudgetError

    failed, paths = 0, []
    for given in args.scenarios:
        try:
            paths += scenario_files(given)
        except ScenarioError as exc:
            print(f"ppfc-mj: error: {exc}", file=sys.stderr)
            failed += 1
    for path in paths:
        try:
            spec = _load(path, args.overrides, args.seed, args.duration)
            est = _check_budget(spec, not args.no_record, args.max_memory)
        except (ScenarioError, BudgetError) as exc:
            print(f"ppfc-mj: error: {exc}", file=sys.stderr)
            failed += 1
            continue
        if args.quiet:
            continue
        scenario = spec.scenario
        cert = certify(spec)
        p = cert.paper
        verdict = {True: "holds", False: "fails"}
        print(f"{path}: valid ({scenario.n_drones} drones, {scenario.duration:g} s)")
        print(f"  estimated run: {est.describe()}")
        print(
            "  paper condition d < |h_i - h_j| - sum(rho): "
            f"{verdict[p.holds_initially]} at t = 0 (margin {p.margin_initial_m:.3f} m, "
            f"drone{p.worst_pair[0]}-drone{p.worst_pair[1]}), {verdict[p.holds_steady]} "
            f"at steady state (margin {p.margin_steady_m:.3f} m)"
        )
        print(f"  graph bound (H^-1): {'holds' if cert.holds else 'does not hold'}: {cert.reason}")
        for line in cert.premise:
            print(f"  premise: {line}")
    return EXIT_BAD_INPUT if failed else EXIT_SAFE


def _export(args: argparse.Namespace) -> int:
    from ppfc_mj.sim.parts import make_scene

    refuse_existing(args.out, args.force)
    spec = _load(args.scenario, args.overrides)
    s, scene = spec.scenario, make_scene(spec)
    try:
        scene.export(args.out)
    except OSError as exc:
        raise PpfcError(f"{args.out}: cannot write: {exc.strerror}") from None
    if not args.quiet:
        print(f"wrote {args.out} ({s.n_drones} drones, {scene.model.nu} actuators)")
    return EXIT_SAFE


def _snapshot(args: argparse.Namespace) -> int:
    from ppfc_mj.snapshot import snapshot

    base = args.run_dir if args.run_dir.is_dir() else args.run_dir.parent
    png = args.out or base / "snapshot.png"
    refuse_existing(png, args.force)
    snapshot(args.run_dir, png, width=args.width, height=args.height, wait_s=args.wait)
    if not args.quiet:
        print(f"wrote {png}")
    return EXIT_SAFE


if __name__ == "__main__":
    sys.exit(main())
