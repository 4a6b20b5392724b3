"""Soak: one long flight (``ppfc-mj run scenarios/paper_safe.yaml --duration 3600``) in a fresh
process: its peak resident memory against the estimate ``ppfc-mj validate`` prints
(:mod:`ppfc_mj.sim.budget`), its wall time, its resident memory over time (sampled every
second from ``/proc/PID/status``: it should grow with the logged rows, as the estimate's model
says, and stay under the estimate), the recording's size against its estimate and whether the
recording is whole (:func:`ppfc_mj.record.writer.rrd_complete`), and the summary's status. Not a
test.

    python benchmarks/soak.py                   # the hour-long flight (about an hour and more)
    python benchmarks/soak.py --duration 300    # a shorter soak; the estimate scales it
    python benchmarks/soak.py --no-record

Writes ``benchmarks/results/soak.json`` (``--json`` elsewhere).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "paper_safe.yaml"
MiB = 1 << 20


def _rss(pid: int) -> int | None:
    """The resident memory of ``pid`` now, bytes (None once it has ended)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError):
        return None
    return None


def estimate_for(scenario: Path, duration: float, record: bool):
    from ppfc_mj.api import build_checked
    from ppfc_mj.scenario import read_scenario
    from ppfc_mj.sim.budget import estimate

    spec = build_checked(read_scenario(scenario).with_overrides(duration=duration))
    return estimate(spec, recording=record)


def soak(scenario: Path, duration: float, record: bool, out: Path) -> dict:
    """The flight in a fresh process; peak memory from ``wait4``, the RSS over time."""
    cmd = [sys.executable, "-m", "ppfc_mj.cli", "run", str(scenario), "--duration",
           f"{duration:g}", "--out", str(out), "--quiet", "--force",
           *([] if record else ["--no-record"])]  # fmt: skip
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=ROOT)
    samples: list[tuple[float, int]] = []
    stop = threading.Event()

    def watch() -> None:
        while not stop.is_set():
            rss = _rss(proc.pid)
            if rss is not None:
                samples.append((round(time.perf_counter() - t0, 1), rss))
            stop.wait(1.0)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    stop.set()
    watcher.join()
    err = proc.stderr.read().decode() if proc.stderr else ""
    summary = json.loads((out / "summary.json").read_text())
    rrd = out / "recording.rrd"
    from ppfc_mj.record.writer import rrd_complete

    return {
        "exit_code": os.waitstatus_to_exitcode(status),
        "stderr": err.strip()[-2000:],
        "peak_bytes": usage.ru_maxrss * 1024,
        "wall_s": round(wall, 1),
        "rss_over_time": samples,
        "status": summary.get("status"),
        "simulated_s": summary.get("simulated_s"),
        "recording_bytes": rrd.stat().st_size if rrd.exists() else None,
        "recording_whole": rrd_complete(rrd) if rrd.exists() else None,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", type=Path, default=SCENARIO, help="scenario (paper_safe.yaml)")
    p.add_argument("--duration", type=float, default=3600.0, help="seconds flown (3600)")
    p.add_argument("--no-record", action="store_true", help="skip the recording")
    p.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "soak.json",
                   help="where the report goes")  # fmt: skip
    args = p.parse_args(argv)
    from ppfc_mj.provenance import machine

    record = not args.no_record
    est = estimate_for(args.scenario, args.duration, record)
    print(f"soak: {args.scenario.name} for {args.duration:g} s; estimated {est.describe()}",
          flush=True)  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="ppfc-mj-soak-") as tmp:
        r = soak(args.scenario, args.duration, record, Path(tmp) / "run")
    r["rss_over_time"] = r["rss_over_time"][:: max(1, len(r["rss_over_time"]) // 200)]
    report = {
        "scenario": str(args.scenario.relative_to(ROOT)) if args.scenario.is_relative_to(ROOT)
        else str(args.scenario),
        "duration_s": args.duration, "recording": record, "cpus": os.cpu_count(),
        "load_average_at_start": os.getloadavg()[0], "machine": machine(),
        "estimate": {"peak_bytes": est.peak_bytes, "log_bytes": est.log_bytes,
                     "recording_bytes": est.recording_bytes, "total_s": round(est.total_s, 1)},
        **r,
    }  # fmt: skip
    print(
        f"  exit {r['exit_code']}, status {r['status']}, {r['simulated_s']} s simulated in "
        f"{r['wall_s']:.0f} s wall\n"
        f"  peak memory {r['peak_bytes'] / MiB:.0f} MiB (estimate {est.peak_bytes / MiB:.0f} MiB, "
        f"{'within' if r['peak_bytes'] <= est.peak_bytes else 'OVER'} it)\n"
        + (f"  recording {r['recording_bytes'] / MiB:.1f} MiB (estimate "
           f"{est.recording_bytes / MiB:.1f} MiB), whole: {r['recording_whole']}"
           if r["recording_bytes"] is not None else "  no recording")
    )  # fmt: skip
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.json}")
    return 0 if r["exit_code"] in (0, 1) and r["peak_bytes"] <= est.peak_bytes else 1


if __name__ == "__main__":
    sys.exit(main())
