"""The report ``ppfc-mj run`` prints when a run ends: what ran, the Table 3 metrics (beside the
paper's values where the scenario says it reproduces the paper), the closest approach, the
funnels, what the funnels alone guarantee (in plain words), the verdict and why, and the files
written. Made from the summary, never from the run itself.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ppfc_mj.analysis.metrics import table3_rows
from ppfc_mj.analysis.verdict import verdict_words, why_unsafe
from ppfc_mj.scenario import Scenario

__all__ = ["print_report", "MAX_LISTED"]

MAX_LISTED = 10  # reasons and events listed; the rest are in summary.json
_GATED_EVENTS = ("contact", "funnel_breach", "diverged")  # listed by why_unsafe already


def print_report(summary: dict[str, Any], scenario: Scenario, out: Path, recorded: bool) -> None:
    """Print a finished run's report on stdout (see the module docstring)."""
    why = f" ({summary['reason']})" if summary["reason"] else ""
    print(
        f"scenario {summary['scenario']}: {summary['status']}{why}, "
        f"{summary['simulated_s']:.2f} s simulated in {summary['wall_time_s']:.2f} s"
    )
    if summary["overrides"]:
        print(f"  overrides: {', '.join(summary['overrides'])}")
    paper = scenario.reproduces == "paper"  # the paper's column only where it is meant to compare
    header = ("metric", "measured", "paper", "unit") if paper else ("metric", "measured", "unit")
    rows = [header, *(r if paper else (r[0], r[1], r[3]) for r in table3_rows(summary))]
    widths = [max(len(r[c]) for r in rows) for c in range(len(header))]
    for k, r in enumerate(rows):
        print(
            "  "
            + "  ".join(
                v.ljust(w) if c == 0 else v.rjust(w)
                for c, (v, w) in enumerate(zip(r, widths, strict=True))
            )
        )  # noqa: E501
        if k == 0:
            print("  " + "  ".join("-" * w for w in widths))
    pair = summary["min_distance_pair"]
    if pair is not None:
        print(
            f"  min distance {summary['min_distance_m']:.3f} m between drone{pair[0]} and "
            f"drone{pair[1]} at t = {summary['min_distance_time_s']:.3f} s "
            f"(safety distance {summary['safety_distance_m']:g} m)"
        )
    print(
        f"  funnel: max |E|/rho = {summary['max_funnel_ratio']:.3f}, "
        f"{summary['funnel_breaches']} breach(es); contacts: {summary['collisions']}"
    )
    cert = summary["a_priori_certificate"]
    for k, f in enumerate(scenario.faults):
        if f.time >= scenario.duration:
            print(f"  note: faults[{k}] at t = {f.time:g} s comes after the end of the run "
                  f"({scenario.duration:g} s): not applied")  # fmt: skip
    print(f"  safety from the funnels alone (a-priori certificate): {cert['in_words']}")
    for caveat in cert["premise"][1:]:
        print(f"    (and the guarantee is weaker here: {caveat})")
    verdict, because = verdict_words(summary, scenario.expect)
    print(f"  verdict: {verdict}" + (f": {because}" if because else ""))
    reasons = why_unsafe(summary)
    for reason in reasons[:MAX_LISTED]:
        print(f"    - {reason}")
    if len(reasons) > MAX_LISTED:
        print(f"    ... {len(reasons) - MAX_LISTED} more in summary.json (events)")
    others = [e for e in summary["events"] if e["kind"] not in _GATED_EVENTS]
    for e in others[:MAX_LISTED]:
        print(f"    event {e['kind']} at t = {e['time_s']:.3f} s: {e['detail']}")
    print(f"  wrote {out / 'summary.json'}")
    print(
        f"  wrote {out / 'scenario.yaml'}  (the scenario as it ran: ppfc-mj run it to fly it again)"
    )
    if recorded:
        print(f"  wrote {out / 'recording.rrd'}  (open it with: rerun {out / 'recording.rrd'})")
