"""The noise envelope on estimated states: per controller, the largest sensor-noise scale at
which the formation is safe in at least 95 % of its samples. Not a test; reads the rows of a
finished ``ppfc-mj sweep sweeps/noise_envelope_mocap.yaml`` and writes
``benchmarks/results/noise_envelope.json`` (the README's table is rendered from it)::

    ppfc-mj sweep sweeps/noise_envelope_mocap.yaml -o runs/noise_envelope
    python benchmarks/noise_envelope.py runs/noise_envelope

A level counts only when every lower level counts too (an envelope, not a lucky level above
an unsafe one). Each level's safe fraction carries its Wilson 95 % interval.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter, defaultdict
from pathlib import Path

import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout

from ppfc_mj.provenance import machine  # noqa: E402
from ppfc_mj.sweep.aggregate import wilson  # noqa: E402

KEY = "vary.estimator.noise_scale"
THRESHOLD = 0.95


def envelope(rows: list[dict]) -> dict:
    """``{controller: {"levels": [...], "envelope": scale or None}}`` from a sweep's rows."""
    verdicts: dict[str, dict[float, Counter]] = defaultdict(lambda: defaultdict(Counter))
    for r in rows:
        verdicts[r["controller"]][float(r[KEY])][r["verdict"]] += 1
    out = {}
    for kind, levels in verdicts.items():
        table, best, ok = [], None, True
        for scale in sorted(levels):
            safe, n = levels[scale]["safe"], levels[scale].total()
            lo, hi = wilson(safe, n)
            ok = ok and safe / n >= THRESHOLD
            best = scale if ok else best
            table.append({"noise_scale": scale, "safe": safe, "samples": n,
                          "safe_fraction": safe / n, "wilson95": [lo, hi],
                          "verdicts": dict(levels[scale])})  # fmt: skip
        out[kind] = {"levels": table, "envelope": best}
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("sweep_dir", type=Path, help="the sweep's output folder (runs.parquet)")
    p.add_argument("--json", type=Path, default=ROOT / "benchmarks/results/noise_envelope.json")
    args = p.parse_args(argv)
    rows = pq.read_table(args.sweep_dir / "runs.parquet").to_pylist()
    sweep = json.loads((args.sweep_dir / "sweep.json").read_text())
    report = {
        "command": "ppfc-mj sweep sweeps/noise_envelope_mocap.yaml; "
        "python benchmarks/noise_envelope.py DIR",
        "threshold": THRESHOLD,
        "duration_s": sweep.get("duration_s", sweep.get("duration")),
        "controllers": envelope(rows),
        "machine": machine(),
    }
    args.json.write_text(json.dumps(report, indent=2) + "\n")
    for kind, e in report["controllers"].items():
        fr = ", ".join(f"{lv['noise_scale']:g}: {lv['safe']}/{lv['samples']}" for lv in e["levels"])
        print(f"{kind:10s} envelope {e['envelope']}  ({fr})")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
