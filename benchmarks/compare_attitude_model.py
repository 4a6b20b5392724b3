"""The paper's attitude model against the rigid-body one, measured on the shipped scenarios that
fly the paper's controller (issue 11, item 4). Not a test; prints one line per run::

    python benchmarks/compare_attitude_model.py
"""

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout

import ppfc_mj  # noqa: E402

for name in ("paper", "paper_safe", "realistic"):
    for model in ("paper", "rigid_body"):
        path = ROOT / "scenarios" / f"{name}.yaml"
        scenario = ppfc_mj.load_scenario(path, [f"controller.attitude_model={model}"])
        r = ppfc_mj.simulate(scenario, progress=False)
        s, late = r.summary, r.t >= 3.0
        d_att = np.abs(r.d_hat_attitude[late]).max()
        print(
            f"{name} {model}: min {s['min_distance_m']:.4f} m, contacts {s['collisions']}, "
            f"max |E|/rho {s['max_funnel_ratio']:.3f}, MSE att {s['mse_attitude_rad2']:.5f} "
            f"(steady {s['mse_attitude_steady_rad2']:.2e}), attitude observer |D_hat| after 3 s "
            f"{d_att:.3f} rad/s^2"
        )
