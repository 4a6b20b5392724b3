"""The README's table of the paper's controller in a realistic world, measured (not a test)::

    python benchmarks/world_table.py            # the shipped world scenarios, full length
    python benchmarks/world_table.py --set      # also the issue's --set runs on paper_safe

Each row is one run of a shipped scenario (``scenarios/``) at its full duration on the compiled
backend; ``realistic.yaml`` (still air, no faults, the paper's coupling over perfect links) and
``crazyflie_formation.yaml`` are the references the world scenarios change. The columns come
from ``summary.json`` and the world series of the run (``RunResult.series``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout

import ppfc_mj  # noqa: E402

ROWS = ("realistic", "windy", "rotor_fault", "lossy_comm", "model_mismatch", "stacked",
        "crazyflie_formation")  # fmt: skip
SET_RUNS = (
    ("none", ()),
    ("truth.wind.mean=[2,0,0]", ("truth.wind.mean=[2,0,0]",)),
    ("faults=[{drone: 1, rotor: 0, time: 5, thrust_factor: 0.5}]",
     ("faults=[{drone: 1, rotor: 0, time: 5, thrust_factor: 0.5}]",)),
    ("communication.delay=0.05", ("communication.delay=0.05",)),
    ("controller.model.mass=0.8", ("controller.model.mass=0.8",)),
)  # fmt: skip


def _world(r) -> str:
    """The largest value of each world series of the run, in words."""
    out = []
    for name, unit in (("wind", "m/s"), ("downwash", "N"), ("comm_age", "s")):
        if name in r.series:
            v = r.series[name]
            size = np.linalg.norm(v, axis=2) if v.shape[2] > 1 else np.abs(v[..., 0])
            out.append(f"{name} up to {np.nanmax(size):.2f} {unit}")
    faults = [e for e in r.events if e.kind == "fault"]
    out += [f"fault at {e.time_s:g} s" for e in faults]
    if r.summary["controller_model"]:
        out.append(r.summary["controller_model"])
    return ", ".join(out) or "-"


def _row(label: str, r) -> str:
    s = r.summary
    verdict = "safe" if s["safe"] else ("UNSAFE" if s["safe"] is False else "unknown")
    first_bad = next((e for e in r.events if e.kind in ("contact", "funnel_breach")), None)
    why = f" ({first_bad.kind} at {first_bad.time_s:.2f} s)" if first_bad else ""
    final = s["final_position_error_m"]
    return (
        f"| {label} | {verdict}{why} | {s['min_distance_m']:.3f} | {s['max_funnel_ratio']:.3f} | "
        f"{'-' if final is None else f'{final:.3f}'} | {s['status']} | {_world(r)} |"
    )


HEAD = ("| run | verdict | min distance (m) | max \\|E\\|/rho | steady error (m) | status | "
        "the world's effect |\n|---|---|---|---|---|---|---|")  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--set", action="store_true", help="also the --set runs on paper_safe.yaml")
    args = p.parse_args()
    print(HEAD)
    for name in ROWS:
        r = ppfc_mj.simulate(ppfc_mj.load_scenario(ROOT / "scenarios" / f"{name}.yaml"),
                             progress=False)  # fmt: skip
        print(_row(f"`{name}.yaml`", r), flush=True)
    if args.set:
        print("\n`ppfc-mj run scenarios/paper_safe.yaml --set ...`\n")
        print(HEAD)
        for label, overrides in SET_RUNS:
            s = ppfc_mj.load_scenario(ROOT / "scenarios" / "paper_safe.yaml", list(overrides))
            print(_row(f"`{label}`", ppfc_mj.simulate(s, progress=False)), flush=True)


if __name__ == "__main__":
    main()
