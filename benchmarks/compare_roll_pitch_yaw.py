"""The paper's yaw reference against the measured yaw in the roll/pitch inversion, measured on
the paper scenarios (issue 11, item 3). Not a test; prints one line per run::

    python benchmarks/compare_roll_pitch_yaw.py
"""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout

import ppfc_mj  # noqa: E402

for name in ("paper", "paper_safe"):
    for option in ("reference", "measured"):
        path = ROOT / "scenarios" / f"{name}.yaml"
        scenario = ppfc_mj.load_scenario(path, [f"controller.roll_pitch_yaw={option}"])
        s = ppfc_mj.simulate(scenario, progress=False).summary
        print(
            f"{name} {option}: min {s['min_distance_m']:.4f} m at {s['min_distance_time_s']:.3f} "
            f"s, contacts {s['collisions']}, max |E|/rho {s['max_funnel_ratio']:.3f}, MSE pos "
            f"{s['mse_position_m2']:.4f}, MSE att {s['mse_attitude_rad2']:.5f}, convergence "
            f"{s['convergence_time_s']} s"
        )
