"""Per-step cost of rotor faults and downwash (``faults``, ``truth.downwash``) at N = 4.

Not a test. ``paper_safe.yaml`` for 5 s on the compiled backend, with and without each effect,
runs interleaved; the minimum of each case's loop wall time (``RunResult.wall_time_s``: the
closed loop alone, no build or compile) per physics step::

    python benchmarks/bench_rotor_effects.py [--repeats K] [--backend numba|numpy]

The fault is a rotor at ``thrust_factor: 1`` from 1 s on: the machinery of a fault (the event,
the factor in every rotor force, the kernel's copies) on the very same flight as without it
(to the bit), so that the difference is its cost and not a different flight's. Downwash is
measured on the scenario as it is and with follower 1 flying in the leader's wake (against the
same formation without downwash).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout

from ppfc_mj import load_scenario, simulate  # noqa: E402

CASES = {
    "plain": (),
    "faults (factor 1 at 1 s)": ("faults=[{drone: 1, rotor: 0, time: 1, thrust_factor: 1}]",),
    "downwash": ("truth.downwash=true",),
    "downwash, follower 1 0.5 m under the leader": (
        "truth.downwash=true",
        "drones[1].offset=[-0.1, 0, -0.5]",
    ),
    "the same, without downwash": ("drones[1].offset=[-0.1, 0, -0.5]",),
}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--backend", default="numba", choices=["numba", "numpy"])
    args = parser.parse_args()
    common = ("duration=5", f"controller.backend={args.backend}", "controller.on_breach=continue")
    path = ROOT / "scenarios" / "paper_safe.yaml"
    best: dict[str, float] = {}
    for _ in range(args.repeats):
        for name, extra in CASES.items():
            result = simulate(load_scenario(path, [*common, *extra]), progress=False)
            per_step = result.wall_time_s / max(1, result.steps)
            best[name] = min(best.get(name, float("inf")), per_step)
    base = best["plain"]
    print(f"paper_safe.yaml, 4 drones, 5 s, {args.backend}: loop time per physics step "
          f"(min of {args.repeats})")  # fmt: skip
    for name, t in best.items():
        print(f"  {name:46s} {t * 1e6:7.2f} us  ({(t - base) * 1e6:+.2f} us)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
