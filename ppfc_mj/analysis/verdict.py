"""The verdict of a run in words: safe or not, and whether that is what the scenario expects.

One phrasing for the CLI's report and the recording's verdict panel. A scenario that documents
itself as unsafe (``expect: {safe: false, because: "..."}``) reads "UNSAFE, as expected" with its
reason. :func:`why_unsafe` lists the safety criteria a run failed (the gate, the CLI and the
recording use it).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["verdict_words", "why_unsafe", "separation_lost"]


def verdict_words(summary: Mapping[str, Any], expect: Mapping[str, Any]) -> tuple[str, str]:
    """``(headline, why)``: e.g. ``("UNSAFE, as expected", "<expect.because>")``.

    ``why`` is the scenario's ``expect.because`` where its expectation is stated, else ``""``.
    """
    safe = summary.get("safe")
    expected_safe = expect.get("safe", True)
    because = str(expect.get("because", "") or "")
    if safe is None:
        return "UNKNOWN (the run did not finish)", ""
    word = "SAFE" if safe else "UNSAFE"
    if "safe" not in expect:
        return word, ""
    if safe == expected_safe:
        return f"{word}, as expected", because
    wanted = "safe" if expected_safe else "unsafe (expect.safe: false)"
    return f"{word}, but the scenario expects it to be {wanted}", because


def separation_lost(summary: Mapping[str, Any]) -> bool:
    """A contact (drones or an obstacle), the minimum distance at or below the safety distance,
    or an obstacle clearance at or below its limit: the distance criteria of ``safe``."""
    d, limit = summary["min_distance_m"], summary["safety_distance_m"]
    clear = summary.get("obstacle_clearance_min_m")
    return bool(
        summary["collisions"] or summary.get("obstacle_contacts")
        or (d is not None and d <= limit)
        or (clear is not None and clear <= summary["obstacle_clearance_limit_m"])
    )  # fmt: skip


def why_unsafe(summary: Mapping[str, Any]) -> list[str]:
    """The safety criteria a run failed, each naming pair or drone, time and value."""
    reasons = []
    if summary["status"] != "completed":
        reasons.append(f"run {summary['status']}: {summary['reason']}")
    d, limit = summary["min_distance_m"], summary["safety_distance_m"]
    if d is not None and d <= limit:
        i, j = summary["min_distance_pair"]
        where = "below" if d < limit else "at"
        reasons.append(
            f"minimum distance {d:.4f} m between drone{i} and drone{j} at "
            f"t = {summary['min_distance_time_s']:.3f} s is {where} the safety distance {limit:g} m"
        )
    clear = summary.get("obstacle_clearance_min_m")
    if clear is not None and clear <= summary["obstacle_clearance_limit_m"]:
        k = summary["obstacle_clearance_m"].index(clear)
        reasons.append(
            f"clearance {clear:.4f} m of drone{summary['obstacle_clearance_drone'][k]} to "
            f"obstacle{k} at t = {summary['obstacle_clearance_time_s'][k]:.3f} s is not above "
            f"{summary['obstacle_clearance_limit_m']:g} m"
        )
    for e in summary["events"]:
        if e["kind"] == "contact":
            i, j = e["drones"]
            reasons.append(f"contact between drone{i} and drone{j} at t = {e['time_s']:.3f} s")
        elif e["kind"] == "obstacle_contact":
            reasons.append(f"{e['detail']} at t = {e['time_s']:.3f} s")
        elif e["kind"] == "funnel_breach":
            who = f"drone{e['drones'][0]} axis {e['axis']}"
            reasons.append(
                f"funnel breach of {who} at t = {e['time_s']:.3f} s (|E|/rho = {e['value']:.3f})"
            )
    return reasons
