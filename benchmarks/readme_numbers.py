"""Every number the README quotes about the paper scenarios, measured (not a test)::

python benchmarks/readme_numbers.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout

import ppfc_mj  # noqa: E402


def fly(name: str, *overrides: str):
    s = ppfc_mj.load_scenario(ROOT / "scenarios" / f"{name}.yaml", list(overrides))
    return ppfc_mj.simulate(s, progress=False)


def mse_after(r, t0: float = 5.0) -> float:
    late = r.t >= t0
    return float(np.mean((r.position - r.desired_position)[late] ** 2))


def main() -> None:
    p = fly("paper")
    s = p.summary
    late = p.t >= 5.0
    err = np.linalg.norm(p.position - p.desired_position, axis=2)
    contact = next(e.time_s for e in p.events if e.kind == "contact")
    print("paper.yaml (Table 3):")
    print(f"  MSE position {s['mse_position_m2']:.4g} m^2 (after 5 s {mse_after(p):.2g})")
    print(f"  MSE attitude {s['mse_attitude_rad2']:.4g} rad^2 (steady "
          f"{s['mse_attitude_steady_rad2']:.2g}; against the command "
          f"{s['mse_attitude_command_rad2']:.4g})")  # fmt: skip
    print(f"  min distance {s['min_distance_m']:.4f} m {s['min_distance_pair']} at "
          f"{s['min_distance_time_s']:.3f} s, contact at {contact:.3f} s")  # fmt: skip
    print(f"  mean thrust {s['mean_thrust_n']:.4g} N, convergence {s['convergence_time_s']} s")
    print(f"  max |E|/rho {s['max_funnel_ratio']:.3f}, position error after 5 s "
          f"{err[late].max():.4f} m, observer error after 3 s "
          f"{100 * s['observer_error_position']:.2f} % of the amplitude")  # fmt: skip
    nn = np.abs(p.network_position).max()
    d_hat = np.abs(p.d_hat_position[p.t >= 3.0]).max()
    off = fly("paper", "controller.network.enabled=false")
    rel = abs(mse_after(off) - mse_after(p)) / mse_after(p)
    print(f"  networks: output max {nn:.2g} m/s^2 vs observer {d_hat:.3f} m/s^2; off changes the "
          f"MSE after 5 s by {rel:.1g} (relative)")  # fmt: skip
    print("rho0 sweep (paper.yaml --set funnel.rho0=R):")
    for rho0 in (2.5, 2.6, 2.65, 2.7, 2.75, 3.0):
        r = fly("paper", f"funnel.rho0={rho0}")
        print(f"  {rho0}: {r.summary['min_distance_m']:.4f} m, contacts {r.summary['collisions']}")
    safe = fly("paper_safe")
    ss = safe.summary
    print(f"paper_safe: min {ss['min_distance_m']:.4f} m (margin "
          f"{1000 * (ss['min_distance_m'] - 0.25):.0f} mm), MSE after 5 s {mse_after(safe):.2g}, "
          f"convergence {ss['convergence_time_s']} s")  # fmt: skip
    abl = fly("ablation_no_estimators")
    print(f"ablation: MSE after 5 s {mse_after(abl):.2g} ({mse_after(abl) / mse_after(safe):.1f}x),"
          f" convergence {abl.summary['convergence_time_s']} s")  # fmt: skip
    lit = fly("paper", "controller.position_law=literal")
    lit_err = np.linalg.norm(lit.position - lit.desired_position, axis=2)[lit.t >= 20.0].max()
    print(f"literal law: min {lit.summary['min_distance_m']:.4f} m, error after 20 s "
          f"{lit_err:.3f} m")  # fmt: skip
    lit_off = fly("paper", "controller.position_law=literal", "controller.observer.enabled=false",
                  "controller.network.enabled=false")  # fmt: skip
    b = next((e.time_s for e in lit_off.events if e.kind == "funnel_breach"), None)
    print(f"  without observers/networks: {lit_off.status}, first breach {b}")
    real = fly("realistic")
    rs = real.summary
    print(f"realistic: max |E|/rho {rs['max_funnel_ratio']:.3f}, min {rs['min_distance_m']:.4f} m, "
          f"contacts {rs['collisions']}")  # fmt: skip


if __name__ == "__main__":
    main()
