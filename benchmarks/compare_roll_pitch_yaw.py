"""The paper's yaw reference against the measured yaw in the roll/pitch inversion, measured on
the paper scenarios (issue 11, item 3). Not a test; prints one line per run::

    python benchmarks/compare_roll_pitch_yaw.py
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout

import ppfc_mj  # noqa: E402

for name in ("paper", "paper_safe"):
    for opt in ("reference", "measured"):
        r = ppfc_mj.simulate(
            ppfc_mj.load_scenario(
                Path(__file__).resolve().parents[1] / "scenarios" / f"{name}.yaml",
                [f"controller.roll_pitch_yaw={opt}"],
            ),
            progress=False,
        )
        s = r.summary
        print(
            f"{name} {opt}: min {s['min_distance_m']:.4f} m at {s['min_distance_time_s']:.3f} s, contacts {s['collisions']}, max |E|/rho {s['max_funnel_ratio']:.3f}, MSE pos {s['mse_position_m2']:.4f}, MSE att {s['mse_attitude_rad2']:.5f}, conv {s['convergence_time_s']}, final err {s['final_position_error_m']:.4f}"
        )
