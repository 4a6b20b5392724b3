"""MuJoCo's rotor transmission on level drones against tilted ones (docs/speed.md).

``python benchmarks/bench_transmission.py [--drones 64]`` builds the benchmark's grid of paper
drones (``ppfc-mj bench``'s scene, per-rotor site actuators), sets every drone's attitude to a
roll of 0, 1e-6, 0.05 and 0.2 rad in turn (at rest, in its slot) and times ``mj_transmission``
and ``mj_fwdPosition`` on each, the fastest of 5 rounds of 300 calls. On level drones MuJoCo
skips the zeros of their moment arms, so the hover step that ``ppfc-mj bench`` measures as bare
``mj_step`` is a cheaper special case than any flight.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ppfc_mj.bench.measure import formation_scenario  # noqa: E402
from ppfc_mj.runspec import build  # noqa: E402
from ppfc_mj.sim.parts import make_scene  # noqa: E402

TILTS = (0.0, 1e-6, 0.05, 0.2)


def _us(fn, m, d, calls: int = 300, rounds: int = 5) -> float:
    best = float("inf")
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn(m, d)
        best = min(best, time.perf_counter() - t0)
    return best / calls * 1e6


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--drones", type=int, default=64, help="drones in the grid (default 64)")
    args = p.parse_args(argv)
    scene = make_scene(build(formation_scenario(args.drones, "actuators", 100)))
    scene.reset()
    m, d = scene.model, scene.data
    q0 = d.qpos.copy()
    print(f"{args.drones} drones, {m.nu} rotor actuators")
    print(f"{'roll, rad':>10} {'mj_transmission us':>19} {'mj_fwdPosition us':>18}")
    for tilt in TILTS:
        d.qpos[:] = q0
        for b in scene.body_ids:
            a = m.jnt_qposadr[m.body_jntadr[b]]
            d.qpos[a + 3 : a + 7] = [np.cos(tilt / 2), np.sin(tilt / 2), 0.0, 0.0]
        mujoco.mj_forward(m, d)
        print(f"{tilt:>10g} {_us(mujoco.mj_transmission, m, d):>19.1f} "
              f"{_us(mujoco.mj_fwdPosition, m, d):>18.1f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
