"""``ppfc-mj claims``: its arguments, the table's files and the command itself."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

# runs is cheap to import (numpy and the simulation load inside fly_claims); rows is not
from ppfc_mj.arguments import add_flight, add_force, add_out, add_quiet
from ppfc_mj.claims.runs import QUICK_DURATION_S, ClaimRuns, fly_claims

__all__ = ["COMMAND", "HELP", "DESCRIPTION", "EPILOG", "add_arguments", "run_from_args",
           "claims_report", "table_markdown", "DEFAULT_OUT"]  # fmt: skip

COMMAND = "claims"
DEFAULT_OUT = Path("claims")
HELP = "measure every quantitative claim of the paper: paper's value, measured, verdict"
DESCRIPTION = (
    "Fly what the paper's claims need (paper.yaml, the same with the networks off, "
    "paper_safe.yaml with ppfc, pid and smc, and generated grids of 4 to 256 drones timed with "
    "centralized and distributed coupling) and print one table: each claim with the paper's "
    "value, the measured value, how it was measured and a verdict (reproduced, not reproduced, "
    "not measurable) with the reason. Writes DIR/claims.json and DIR/claims.md; never "
    "overwrites an earlier result in DIR unless --force. --quick or --duration shorten every run "
    "(the test's mode): the values are printed, but no verdict is claimed from a shortened run."
)
EPILOG = (
    "Exit status: 0 after measuring, whatever the verdicts (a measurement, not a gate); 2 bad "
    "input (an output folder with an earlier result, without --force). Method of each row: "
    "docs/claims.md."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_out(p, f"output folder (default: {DEFAULT_OUT}/)", default=DEFAULT_OUT)
    p.add_argument(
        "--quick", action="store_true",
        help=f"shorten every run ({QUICK_DURATION_S:g} s unless --duration; the scale timing at "
        "4 and 16 drones, one repeat): values only, no verdicts",
    )  # fmt: skip
    add_flight(
        p, "every scenario the table flies (paper, paper_safe; not the scale timing's grids)",
        note="values only, no verdicts",
    )  # fmt: skip
    add_force(p, "an earlier result in --out")
    add_quiet(p, "progress lines and table")


def _command_line(args: argparse.Namespace) -> str:
    parts = ["ppfc-mj claims"]
    if args.out != DEFAULT_OUT:
        parts.append(f"--out {args.out}")
    if args.quick:
        parts.append("--quick")
    if args.duration is not None:
        parts.append(f"--duration {args.duration:g}")
    if args.seed is not None:
        parts.append(f"--seed {args.seed}")
    parts += [f"--set {o}" for o in args.overrides]
    return " ".join(parts)


def claims_report(runs: ClaimRuns, command: str = "ppfc-mj claims") -> dict[str, Any]:
    """``claims.json``: what ran and every row."""
    from ppfc_mj.claims.rows import CLAIM_IDS, claim_rows
    from ppfc_mj.provenance import VERSION, machine, versions

    rows = claim_rows(runs)
    return {
        "command": command, "ppfc_mj_version": VERSION, "versions": versions(),
        "machine": machine(),
        "shortened": runs.shortened, "duration_s": runs.duration_s, "quick": runs.quick,
        "claims": list(CLAIM_IDS), "rows": rows, "wall_s": runs.wall_s,
        "runs": {
            "paper": _brief(runs.paper.summary),
            "paper_no_network": _brief(runs.paper_no_network.summary),
            "compare_paper_safe": [run.row for run in runs.comparison.runs],
            **{f"compare_{name}": [run.row for run in c.runs]
               for name, c in runs.adaptation.items()},
        },
    }  # fmt: skip


def _brief(s: dict[str, Any]) -> dict[str, Any]:
    keys = (
        "scenario",
        "status",
        "duration_s",
        "simulated_s",
        "overrides",
        "min_distance_m",
        "mse_position_m2",
        "mse_attitude_rad2",
        "mean_thrust_n",
        "convergence_time_s",
    )
    return {k: s.get(k) for k in keys}


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def table_markdown(report: dict[str, Any]) -> str:
    """The table as Markdown (``claims.md``; the README's findings are this table)."""
    head = [f"Produced by `{report['command']}` (ppfc-mj {report['ppfc_mj_version']})."]
    if report["shortened"]:
        what = (f"Shortened runs ({report['duration_s']:g} s each, scale timing reduced)"
                if report["duration_s"] is not None or report.get("quick") else
                "Runs changed by --seed or --set")  # fmt: skip
        head.append(f"**{what}: the values are not the paper's setting and no verdict is "
                    "claimed.**")  # fmt: skip
    lines = ["| # | claim (section) | paper | measured | how measured | verdict | why |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for k, r in enumerate(report["rows"], 1):
        claim = f"{r['claim']} ({r['section']})"
        cells = [str(k), claim, r["paper"], r["measured"], r["method"], f"**{r['verdict']}**",
                 r["why"]]  # fmt: skip
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return "\n\n".join([" ".join(head), "\n".join(lines)]) + "\n"


def _text(report: dict[str, Any]) -> str:
    out = []
    for k, r in enumerate(report["rows"], 1):
        out.append(f"{k:>2}. [{r['verdict']}] {r['id']}: paper {r['paper']}; "
                   f"measured {r['measured']}")  # fmt: skip
    if report["shortened"]:
        out.append("(shortened or changed runs: no verdicts claimed)")
    return "\n".join(out)


def run_from_args(args: argparse.Namespace) -> int:
    """``ppfc-mj claims``: refuse an earlier result, fly, write, print; exit 0."""
    from ppfc_mj.errors import PpfcError
    from ppfc_mj.outputs import prepare_out_dir, write_json_atomic, write_text_atomic

    if args.duration is not None and not args.duration > 0:
        raise PpfcError(f"--duration: {args.duration:g} s; give a positive duration")
    out: Path = args.out
    prepare_out_dir(out, args.force)  # before anything flies

    def say(text: str) -> None:
        if not args.quiet:
            print(f"ppfc-mj claims: {text}", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    runs = fly_claims(args.duration, args.quick, say, seed=args.seed, overrides=args.overrides)
    report = claims_report(runs, _command_line(args))
    report["wall_s"]["total"] = round(time.perf_counter() - t0, 2)
    write_json_atomic(out / "claims.json", report)
    write_text_atomic(out / "claims.md", table_markdown(report))
    if not args.quiet:
        print(_text(report))
    say(f"measured in {report['wall_s']['total']:.1f} s; wrote {out / 'claims.json'}, "
        f"{out / 'claims.md'}")  # fmt: skip
    return 0
