"""Centralized against distributed coupling: the cost of the paper's controller per physics step.

The paper: "for large-scale drone formation, computational complexity may increase due to the
neural networks and observers, but decentralized implementation can mitigate this issue". Here
the formation is a generated grid of the paper's drones (:func:`ppfc_mj.bench.formation_scenario`,
nearest-neighbour graph, 1 m spacing, the paper's helix), flown on the compiled backend and the
wrench route with ``controller.coupling: inverse`` (every drone's desired error acceleration from
the whole ``H^-1``, a centralized computation, ``O(n^2)`` per step) and with
``controller.coupling: distributed`` (each drone from its own row of ``H`` and the messages of its
neighbours, ``O(edges)``; a perfect channel). In one process, alternately ``repeat`` times: bare
``mj_step``, the inverse closed loop, the distributed closed loop; the fastest of each counts (on
a shared machine the minimum is the cost of the work, the rest is other load: as
``ppfc-mj bench``). The controller's cost per step is the closed loop's minus bare ``mj_step``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["SIZES", "QUICK_SIZES", "steps_for", "coupling_cost"]

SIZES = (4, 16, 64, 256)
QUICK_SIZES = (4, 16)
_STEPS = {4: 2000, 16: 1000, 64: 1000, 256: 500}


def steps_for(n: int, quick: bool) -> int:
    """Physics steps of each timed run: a few hundred at least, fewer for ``--quick``."""
    return 100 if quick else _STEPS.get(n, 300)


def coupling_cost(
    sizes: Sequence[int] = SIZES,
    *,
    quick: bool = False,
    repeat: int = 3,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """One row per formation size: fastest bare, inverse and distributed step (us), the
    controllers' shares (closed minus bare), and centralized / distributed ratios."""
    from ppfc_mj.bench import bare_step_us, closed_step_us, formation_scenario

    rows = []
    for n in sizes:
        k = steps_for(n, quick)
        runs = {c: formation_scenario(n, "wrench", k, coupling=c)
                for c in ("inverse", "distributed")}  # fmt: skip
        bare: list[float] = []
        closed: dict[str, list[float]] = {c: [] for c in runs}
        status = {}
        for _ in range(max(1, repeat)):
            bare.append(bare_step_us(runs["inverse"], k))
            for c, s in runs.items():
                us, result = closed_step_us(s)
                closed[c].append(us)
                status[c] = result.status
        b = min(bare)
        inv, dist = min(closed["inverse"]), min(closed["distributed"])
        ctrl_inv, ctrl_dist = inv - b, dist - b
        row = {
            "drones": n, "steps": k, "repeat": max(1, repeat), "bare_us": round(b, 2),
            "inverse_us": round(inv, 2), "distributed_us": round(dist, 2),
            "controller_inverse_us": round(ctrl_inv, 2),
            "controller_distributed_us": round(ctrl_dist, 2),
            "closed_ratio": round(inv / dist, 3),
            "controller_ratio": round(ctrl_inv / ctrl_dist, 3) if ctrl_dist > 0 else None,
            "controller_distributed_us_per_drone": round(ctrl_dist / n, 3),
            "controller_inverse_us_per_drone": round(ctrl_inv / n, 3),
            "status": status,
        }  # fmt: skip
        rows.append(row)
        if on_row is not None:
            on_row(row)
    return rows
