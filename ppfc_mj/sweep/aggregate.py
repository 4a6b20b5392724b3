"""What a sweep's rows say: per controller the safe fraction with its Wilson 95 % interval, the
minimum-distance quantiles, the worst sample; for a paired sweep the paired difference.

Definitions (also in docs/sweeps.md):

- safe fraction: ``safe`` rows over the *decided* rows (``safe``, ``unsafe``, ``breach``,
  ``diverged``); ``error`` and ``timeout`` rows say nothing about safety and are counted apart.
  Interval: Wilson's score interval at 95 % (z = 1.95996), which behaves at 0 and 1.
- separation fraction: the decided rows that kept the separation (``safe`` or ``breach``: no
  contact, the minimum distance above the safety distance, no divergence), with its Wilson
  interval: a controller without a funnel of its own is judged on distances alone here.
- minimum-distance quantiles: over the rows with a minimum distance, numpy's default (linear)
  quantiles at 1 %, 5 % and 50 %, and the smallest value.
- worst sample: the row with the smallest minimum distance (ties: the lowest sample id); it is
  written as ``worst_<controller>.yaml``, the scenario that sample flew, which ``ppfc-mj run``
  reproduces.
- paired difference (the first controller ``A`` against each other ``B``, over the samples where
  both are decided): how many samples only ``A`` or only ``B`` kept safe, the difference of the
  safe fractions ``A - B`` with McNemar's exact two-sided p-value (a binomial test on the
  discordant samples), the same for the separation (``separation``), and the mean and median
  of ``A``'s minimum distance less ``B``'s with the 95 % t-interval of the mean.
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from ppfc_mj.sweep.runner import DECIDED, VERDICTS
from ppfc_mj.sweep.spec import Sweep, scenario_of

__all__ = ["wilson", "aggregate", "paired", "write_worst", "format_summary", "Z95"]

Z95 = 1.959963984540054


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float] | None:
    """Wilson's score interval for ``k`` successes in ``n`` trials (None for ``n = 0``)."""
    if n == 0:
        return None
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo = 0.0 if k == 0 else max(0.0, centre - half)  # exactly 0 and 1 there, not 1 - 1e-16
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi


def _quantiles(d: list[float]) -> dict[str, float | None]:
    if not d:
        return {"min": None, "q01": None, "q05": None, "median": None}
    a = np.asarray(d, dtype=float)
    q = np.quantile(a, [0.01, 0.05, 0.5])
    return {"min": float(a.min()), "q01": float(q[0]), "q05": float(q[1]),
            "median": float(q[2])}  # fmt: skip


def _per_controller(rows: list[dict[str, Any]]) -> dict[str, Any]:
    counts = Counter(r["verdict"] for r in rows)
    decided = sum(counts[v] for v in DECIDED)
    interval = wilson(counts["safe"], decided)
    kept = counts["safe"] + counts["breach"]
    distances = [r for r in rows if r["min_distance_m"] is not None]
    worst = min(distances, key=lambda r: (r["min_distance_m"], r["sample"]), default=None)
    return {
        "runs": len(rows),
        "counts": {v: counts[v] for v in VERDICTS},
        "decided": decided,
        "safe_fraction": counts["safe"] / decided if decided else None,
        "wilson95": list(interval) if interval else None,
        "separation_fraction": kept / decided if decided else None,
        "separation_wilson95": list(wilson(kept, decided) or ()) or None,
        "min_distance_m": _quantiles([r["min_distance_m"] for r in distances]),
        "worst": None if worst is None else {
            "sample": worst["sample"], "seed": worst["seed"], "verdict": worst["verdict"],
            "min_distance_m": worst["min_distance_m"],
        },
    }  # fmt: skip


def _discordant(decided: list[tuple[dict, dict]], good: tuple[str, ...]) -> dict[str, Any]:
    """Paired counts of ``good`` verdicts, the difference of fractions and McNemar's exact p."""
    from scipy import stats

    a_ok = [x["verdict"] in good for x, _ in decided]
    b_ok = [y["verdict"] in good for _, y in decided]
    only_a = sum(x and not y for x, y in zip(a_ok, b_ok, strict=True))
    only_b = sum(y and not x for x, y in zip(a_ok, b_ok, strict=True))
    both = sum(x and y for x, y in zip(a_ok, b_ok, strict=True))
    n = len(decided)
    p = stats.binomtest(only_a, only_a + only_b).pvalue if only_a + only_b else 1.0
    return {"both": both, "only_a": only_a, "only_b": only_b, "neither": n - both - only_a - only_b,
            "difference": (only_a - only_b) / n if n else None, "mcnemar_p": float(p)}  # fmt: skip


def paired(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> dict[str, Any]:
    """The paired difference of controller A's rows against B's (see the module docstring)."""
    from scipy import stats

    by_b = {r["sample"]: r for r in b}
    pairs = [(r, by_b[r["sample"]]) for r in a if r["sample"] in by_b]
    decided = [(x, y) for x, y in pairs if x["verdict"] in DECIDED and y["verdict"] in DECIDED]
    safe = _discordant(decided, ("safe",))
    kept = _discordant(decided, ("safe", "breach"))
    diff = np.array(
        [
            x["min_distance_m"] - y["min_distance_m"]
            for x, y in pairs
            if x["min_distance_m"] is not None and y["min_distance_m"] is not None
        ]
    )
    ci = None
    if diff.size > 1:
        half = stats.t.ppf(0.975, diff.size - 1) * diff.std(ddof=1) / math.sqrt(diff.size)
        ci = [float(diff.mean() - half), float(diff.mean() + half)]
    return {
        "pairs": len(decided),
        "both_safe": safe["both"], "only_a_safe": safe["only_a"], "only_b_safe": safe["only_b"],
        "neither_safe": safe["neither"], "safe_fraction_difference": safe["difference"],
        "mcnemar_p": safe["mcnemar_p"],
        "separation": kept,
        "min_distance_difference_m": {
            "pairs": int(diff.size),
            "mean": float(diff.mean()) if diff.size else None,
            "median": float(np.median(diff)) if diff.size else None,
            "ci95_mean": ci,
        },
    }  # fmt: skip


def aggregate(sweep: Sweep, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The aggregates of ``sweep.json``: per controller, then the paired differences."""
    by = {c: [r for r in rows if r["controller"] == c] for c in sweep.controllers}
    out: dict[str, Any] = {"controllers": {c: _per_controller(by[c]) for c in sweep.controllers}}
    first = sweep.controllers[0]
    out["paired"] = {f"{first} - {c}": {"a": first, "b": c, **paired(by[first], by[c])}
                     for c in sweep.controllers[1:]}  # fmt: skip
    return out


def write_worst(sweep: Sweep, agg: dict[str, Any], out: Path) -> list[Path]:
    """``worst_<controller>.yaml``: the worst sample's scenario, runnable by ``ppfc-mj run``."""
    from ppfc_mj.outputs import write_text_atomic
    from ppfc_mj.scenario.load import effective_yaml

    items = {(i.sample, i.controller): i for i in sweep.items()}
    written = []
    for c, stats in agg["controllers"].items():
        worst = stats["worst"]
        if worst is None:
            continue
        item = items[(worst["sample"], c)]
        scenario = scenario_of(sweep.plan, item)
        header = [
            f"The worst sample of sweep {sweep.name} ({sweep.file}) for controller {c}:",
            f"sample {item.sample}, seed {item.seed}, minimum distance "
            f"{worst['min_distance_m']:.6g} m ({worst['verdict']}).",
            f"Base scenario: {sweep.plan.base_file}; sampled values:",
            *(f"  {k} = {v}" for k, v in item.values),
            "Reproduce it with: ppfc-mj run THIS_FILE",
        ]
        path = out / f"worst_{_safe_name(c)}.yaml"
        write_text_atomic(path, effective_yaml(scenario, header))
        worst["file"] = str(path)
        written.append(path)
    return written


def _safe_name(kind: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in kind)


def _num(x: float | None, fmt: str = ".3f") -> str:
    return "n/a" if x is None else format(x, fmt)


def _fraction(p: float | None, interval: list[float] | None) -> str:
    return "n/a" if p is None or not interval else f"{p:.3f} [{interval[0]:.3f}, {interval[1]:.3f}]"


def format_summary(sweep: Sweep, agg: dict[str, Any]) -> str:
    """The aggregates as the text table ``ppfc-mj sweep`` prints."""
    head = (f"{'controller':<12} {'runs':>5} " + " ".join(f"{v:>8}" for v in VERDICTS)
            + f"  {'safe fraction [95 % Wilson]':<28} {'separation kept [95 %]':<24} "
            f"{'min d':>7} {'1 %':>7} {'5 %':>7} "
            f"{'median':>7}  worst (sample: min d)")  # fmt: skip
    lines = [head]
    for c, s in agg["controllers"].items():
        w, q = s["wilson95"], s["min_distance_m"]
        frac, kept = (
            _fraction(s["safe_fraction"], w),
            _fraction(s["separation_fraction"], s["separation_wilson95"]),
        )
        worst = "n/a" if s["worst"] is None else (
            f"{s['worst']['sample']}: {s['worst']['min_distance_m']:.4f} m")  # fmt: skip
        lines.append(
            f"{c:<12} {s['runs']:>5} " + " ".join(f"{s['counts'][v]:>8}" for v in VERDICTS)
            + f"  {frac:<28} {kept:<24} {_num(q['min'], '.4f'):>7} {_num(q['q01'], '.4f'):>7} "
            f"{_num(q['q05'], '.4f'):>7} {_num(q['median'], '.4f'):>7}  {worst}"
        )  # fmt: skip
    for name, p in agg["paired"].items():
        d = p["min_distance_difference_m"]
        ci = d["ci95_mean"]
        lines.append(
            f"paired {name} over {p['pairs']} samples: safe fraction difference "
            f"{_num(p['safe_fraction_difference'], '+.3f')} (only {p['a']} safe: "
            f"{p['only_a_safe']}, only {p['b']} safe: {p['only_b_safe']}; McNemar p = "
            f"{p['mcnemar_p']:.3g}); separation kept difference "
            f"{_num(p['separation']['difference'], '+.3f')} (only {p['a']}: "
            f"{p['separation']['only_a']}, only {p['b']}: {p['separation']['only_b']}; McNemar "
            f"p = {p['separation']['mcnemar_p']:.3g}); min distance difference mean "
            f"{_num(d['mean'], '+.4f')} m"
            + (f" [95 % CI {ci[0]:+.4f}, {ci[1]:+.4f}]" if ci else "")
            + f", median {_num(d['median'], '+.4f')} m"
        )
    return "\n".join(lines)
