"""Claims 15 and 16: the PPF law against PID and sliding-mode control, measured fairly.

Each scenario (``paper_safe`` and :data:`~ppfc_mj.claims.runs.ADAPTATION_SCENARIOS`) is flown by
``compare --ablations``: ppfc, ppfc without its observer and networks, and each baseline with
and without the PPF law's observer, every baseline with its practice defaults
(``docs/baselines.md``). "Guaranteed safety bounds" is the funnel: reproduced where the PPF law
keeps it and a baseline does not. "Better adaptation" is the steady RMS position error
(``rms_position_steady_m``): reproduced only where the PPF law beats the baselines that have the
same observer, so that the verdict is about the law and not about the estimator.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["versus_rows", "comparison_rows"]

SECTION = "Discussion (vs PID / SMC)"
HOW = (
    "ppfc-mj compare SCENARIO --controllers ppfc pid smc --ablations on paper_safe, realistic, "
    "harsh_disturbance and windy (same start, truth, seed; on_breach: continue; the baselines' "
    "practice defaults, docs/baselines.md; +observer: the PPF law's NDO, same gain)"
)


def _g(x: float | None, digits: int = 3) -> str:
    return "n/a" if x is None else f"{x:.{digits}g}"


def comparison_rows(comparison: Any) -> dict[str, dict[str, Any]]:
    """The finished rows of one comparison, by label."""
    return {run.label: run.row for run in comparison.runs if run.row}


def _bounds(rows: Mapping[str, dict[str, Any]]) -> tuple[bool, str]:
    base = [k for k in ("pid", "smc") if k in rows]
    ppf = rows.get("ppfc", {})
    ok = ppf.get("funnel_breaches") == 0 and all(rows[k]["funnel_breaches"] > 0 for k in base)
    text = ", ".join(f"{k} {rows[k]['funnel_breaches']} ({_g(rows[k]['max_funnel_ratio'])})"
                     for k in ("ppfc", *base) if k in rows)  # fmt: skip
    return ok, text


def _adaptation(rows: Mapping[str, dict[str, Any]]) -> tuple[bool, bool, str]:
    """``(better than the baselines, better than the baselines with the observer, text)``."""

    def rms(label: str) -> float:
        value = rows.get(label, {}).get("rms_position_steady_m")
        return float("inf") if value is None else float(value)

    ppf = rms("ppfc")
    raw = all(ppf < rms(k) for k in ("pid", "smc") if k in rows)
    law = all(ppf < rms(k + "+observer") for k in ("pid", "smc") if k + "+observer" in rows)
    order = ("ppfc", "ppfc-no-estimators", "pid", "pid+observer", "smc", "smc+observer")
    text = ", ".join(f"{k} {_g(rows[k].get('rms_position_steady_m'))}" for k in order if k in rows)
    return raw, law, text


def versus_rows(
    by_scenario: Mapping[str, Any], shortened: bool, make_row: Callable[..., dict[str, Any]]
) -> list[dict[str, Any]]:
    """Rows ``vs_pid_smc_bounds`` and ``vs_pid_smc_adaptation`` from ``{scenario: Comparison}``
    (``make_row`` is the claims table's row builder)."""
    tables = {name: comparison_rows(c) for name, c in by_scenario.items()}
    bounds = {name: _bounds(rows) for name, rows in tables.items()}
    adapt = {name: _adaptation(rows) for name, rows in tables.items()}
    bounds_ok = all(ok for ok, _ in bounds.values())
    ppf_inside = all(rows.get("ppfc", {}).get("funnel_breaches") == 0 for rows in tables.values())
    kept = [
        n
        for n, rows in tables.items()
        if all(rows[k]["funnel_breaches"] == 0 for k in ("pid", "smc") if k in rows)
    ]
    if bounds_ok:
        why_b = "only the PPF law keeps every formation error in its funnel, on every scenario"
    elif ppf_inside:
        why_b = ("the bound holds by construction for the PPF law (no breach anywhere); "
                 f"fair baselines also stay inside on {', '.join(kept) or 'no scenario'}: the "
                 "advantage is the guarantee, not a measured difference there")  # fmt: skip
    else:
        why_b = "the PPF law itself leaves its funnel on a scenario: the bound is not kept"
    raw_ok = all(raw for raw, _, _ in adapt.values())
    law_ok = all(law for _, law, _ in adapt.values())
    if law_ok:
        why_a = "the PPF law is ahead even of the baselines with the same observer"
    elif raw_ok:
        why_a = ("the PPF controller is ahead of the plain baselines, but the baselines with "
                 "the same observer match or beat it: the adaptation advantage is the "
                 "observer's, not the law's")  # fmt: skip
    else:
        why_a = "a plain baseline tracks as well as the PPF controller"
    per = "; ".join(f"{n}: {text}" for n, (_, text) in bounds.items())
    err = "; ".join(f"{n}: {text}" for n, (_, _, text) in adapt.items())
    values_b = {n: {k: {"funnel_breaches": r["funnel_breaches"],
                        "max_funnel_ratio": r["max_funnel_ratio"]} for k, r in rows.items()}
                for n, rows in tables.items()}  # fmt: skip
    values_a = {n: {k: r.get("rms_position_steady_m") for k, r in rows.items()}
                for n, rows in tables.items()}  # fmt: skip
    return [
        make_row("vs_pid_smc_bounds", SECTION,
                 "\"Compared to ... PID or sliding mode control, this approach offers "
                 "guaranteed safety bounds\"", "PPF bounded, baselines not",
                 f"funnel breaches (max |E|/rho): {per}", HOW, bounds_ok, why_b,
                 {"rows": values_b}, shortened=shortened),
        make_row("vs_pid_smc_adaptation", SECTION,
                 "\"... and better adaptation to unknown dynamics\"",
                 "smaller error under the uncertainty",
                 f"steady RMS position error (m, rms_position_steady_m): {err}", HOW,
                 law_ok, why_a, {"rms_position_steady_m": values_a,
                                 "ahead_of_plain_baselines": raw_ok},
                 shortened=shortened),
    ]  # fmt: skip
