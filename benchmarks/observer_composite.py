"""The observers against the composite disturbance they estimate and against the injected part
alone (issue 19). Not a test; prints a JSON report::

    python benchmarks/observer_composite.py [SCENARIO [KEY=VALUE ...]]
    python benchmarks/observer_composite.py paper
    python benchmarks/observer_composite.py paper_safe controller.model.mass=0.8

Per observer and axis (max over the drones): the largest ``|D_hat - target|`` from 3 s on
(``target`` = composite less the network, ``ppfc_mj.analysis.metrics.observer_target``), the
largest ``|D_hat - d_true|`` (the injected part alone), the amplitudes, and the time from which
every drone's error stays within 5 % of that axis' target amplitude (from 3 s on).
"""

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout

import ppfc_mj  # noqa: E402
from ppfc_mj.analysis.metrics import observer_target  # noqa: E402

name = sys.argv[1] if len(sys.argv) > 1 else "paper"
overrides = sys.argv[2:]
r = ppfc_mj.simulate(
    ppfc_mj.load_scenario(ROOT / "scenarios" / f"{name}.yaml", overrides), progress=False
)
t, late = r.t, r.t >= 3.0
report: dict = {
    "scenario": name,
    "overrides": overrides,
    "status": r.status,
    "observer_error_position": r.summary["observer_error_position"],
    "observer_error_attitude": r.summary["observer_error_attitude"],
}
for part in ("position", "attitude"):
    hat, target = r.series[f"d_hat_{part}"], observer_target(r, part)
    injected = r.series[f"d_true_{part}"]
    err = np.abs(hat - target)
    amplitude = np.abs(target[late]).max(axis=(0, 1))
    within = []
    for a in range(3):
        outside = np.flatnonzero((err[..., a] > 0.05 * amplitude[a]).any(axis=1))
        if outside.size and outside[-1] == t.size - 1:
            within.append(None)
        else:
            within.append(float(t[outside[-1] + 1]) if outside.size else 0.0)
    report[part] = {
        "max_error_vs_composite_after_3s": err[late].max(axis=(0, 1)).round(6).tolist(),
        "max_error_vs_injected_after_3s": np.abs(hat - injected)[late]
        .max(axis=(0, 1))
        .round(6)
        .tolist(),
        "target_amplitude_after_3s": amplitude.round(6).tolist(),
        "injected_amplitude_after_3s": np.abs(injected[late]).max(axis=(0, 1)).round(6).tolist(),
        "within_5_percent_from_s": within,
    }
print(json.dumps(report, indent=1))
