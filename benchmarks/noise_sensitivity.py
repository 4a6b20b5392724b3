"""How much measurement noise the paper's gains take: for each sensor channel alone, the largest
noise level at which paper_safe keeps every error inside its funnel (issue 11, item 11).

Each level is flown with three seeds for the full 40 s (``on_breach: stop`` ends a breaching
run at its breach); a level "keeps the funnel" when no seed breaches. Not a test; prints a table
and writes ``benchmarks/results/noise_sensitivity.json``::

    python benchmarks/noise_sensitivity.py [--seeds 3]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout

import ppfc_mj  # noqa: E402

CHANNELS = {  # key: (unit, levels)
    "position_noise": ("m", [0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05]),
    "velocity_noise": ("m/s", [0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1]),
    "attitude_noise": ("rad", [0.001, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5]),
    "rate_noise": ("rad/s", [0.001, 0.01, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0]),
}


def fly(key: str, level: float, seed: int) -> dict:
    path = ROOT / "scenarios" / "paper_safe.yaml"
    s = ppfc_mj.load_scenario(path, [f"sensors.{key}={level}", f"seed={seed}"])
    summary = ppfc_mj.simulate(s, progress=False).summary
    breach = next((e for e in summary["events"] if e["kind"] == "funnel_breach"), None)
    return {
        "breach_s": None if breach is None else breach["time_s"],
        "min_distance_m": summary["min_distance_m"],
        "safe": summary["safe"],
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=3)
    args = p.parse_args()
    report = {}
    for key, (unit, levels) in CHANNELS.items():
        rows = []
        for level in levels:
            runs = [fly(key, level, seed) for seed in range(args.seeds)]
            kept = all(r["breach_s"] is None for r in runs)
            first = min((r["breach_s"] for r in runs if r["breach_s"] is not None), default=None)
            safe = sum(bool(r["safe"]) for r in runs)
            rows.append({"level": level, "kept_funnel": kept, "first_breach_s": first,
                         "safe_runs": safe, "runs": runs})  # fmt: skip
            print(f"{key} {level:g} {unit}: funnel {'kept' if kept else 'BREACHED'}"
                  + ("" if kept else f" (first at {first:.3f} s)")
                  + f", safe {rows[-1]['safe_runs']}/{args.seeds}", flush=True)  # fmt: skip
        kept_levels = [r["level"] for r in rows if r["kept_funnel"]]
        report[key] = {"unit": unit, "largest_kept": max(kept_levels, default=None), "rows": rows}
    out = ROOT / "benchmarks" / "results" / "noise_sensitivity.json"
    out.write_text(json.dumps(report, indent=2) + "\n")
    for key, r in report.items():
        print(f"{key}: funnel kept up to {r['largest_kept']} {r['unit']}")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
