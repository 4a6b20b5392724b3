"""The safety filter's cost: the closed loop per physics step with and without it (issue 18).

``n`` paper drones in a grid (1 m apart) on the paper's helix, PPF controller, compiled kernel
(``ppfc_mj.bench.formation_scenario``); the same scenario with ``safety_filter: {kind: cbf}``
(every neighbour within 2 m gets a barrier row every control step; the QP runs where a row is
violated). Runs alternate filtered and unfiltered and the minimum of each is kept (the machine
is shared: ratios within one process, minima of alternating repeats). Writes
``benchmarks/results/filter.json``.

    PYTHONPATH=. python benchmarks/bench_filter.py [--steps 2000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import platform
from pathlib import Path

from ppfc_mj.bench import closed_step_us, formation_scenario
from ppfc_mj.scenario.schema import SafetyFilterConfig

TARGETS = {4: 1.5, 64: 2.0}  # the bound on filtered / unfiltered


def measure(n: int, steps: int, repeat: int) -> dict:
    plain = formation_scenario(n, "actuators", steps)
    filtered = plain.model_copy(update={"safety_filter": SafetyFilterConfig(kind="cbf")})
    closed_step_us(plain), closed_step_us(filtered)  # compile / load the kernels
    times: dict[str, list[float]] = {"none": [], "cbf": []}
    acted = 0.0
    for _ in range(repeat):
        times["none"].append(closed_step_us(plain)[0])
        us, result = closed_step_us(filtered)
        times["cbf"].append(us)
        acted = result.summary["filter_acted_fraction"] if result.summary else acted
    best = {k: min(v) for k, v in times.items()}
    return {
        "n_drones": n, "steps": steps, "repeat": repeat,
        "unfiltered_us_per_step": round(best["none"], 2),
        "filtered_us_per_step": round(best["cbf"], 2),
        "ratio": round(best["cbf"] / best["none"], 3), "target_ratio": TARGETS[n],
        "filter_acted_fraction": acted,
    }  # fmt: skip


def measure_paper(repeat: int) -> dict:
    """The same on paper.yaml's first 3 s, where the filter acts (the start-up transient)."""
    from ppfc_mj.api import load_scenario

    root = Path(__file__).resolve().parents[1] / "scenarios"
    plain = load_scenario(root / "paper.yaml", ["duration=3"])
    filtered = load_scenario(root / "paper.yaml", ["duration=3", "safety_filter.kind=cbf"])
    closed_step_us(plain), closed_step_us(filtered)
    none = min(closed_step_us(plain)[0] for _ in range(repeat))
    cbf, result = min((closed_step_us(filtered) for _ in range(repeat)), key=lambda x: x[0])
    return {"scenario": "paper.yaml, 3 s", "unfiltered_us_per_step": round(none, 2),
            "filtered_us_per_step": round(cbf, 2), "ratio": round(cbf / none, 3),
            "filter_acted_fraction": result.summary["filter_acted_fraction"]}  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "filter.json")
    a = p.parse_args()
    rows = [measure(n, a.steps, a.repeat) for n in TARGETS]
    paper = measure_paper(a.repeat)
    print(f"paper.yaml 3 s: {paper['unfiltered_us_per_step']:.1f} us unfiltered, "
          f"{paper['filtered_us_per_step']:.1f} us filtered, "
          f"ratio {paper['ratio']:.2f}")  # fmt: skip
    for r in rows:
        print(f"N = {r['n_drones']:3d}: {r['unfiltered_us_per_step']:8.1f} us unfiltered, "
              f"{r['filtered_us_per_step']:8.1f} us filtered, ratio {r['ratio']:.2f} "
              f"(target <= {r['target_ratio']})")  # fmt: skip
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps({"machine": platform.processor() or platform.machine(),
                                 "rows": rows, "paper": paper}, indent=2) + "\n")  # fmt: skip
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
