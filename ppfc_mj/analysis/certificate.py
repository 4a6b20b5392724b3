"""The a-priori safety certificate: does the funnel alone guarantee the safety distance?

Two bounds, both evaluated for every pair before a run:

* **paper** (the paper's condition): ``d_ij < |X_id - X_jd| - sum_q (rho_iq + rho_jq)``. It
  treats the funnel on the *formation* error ``E`` as if it bounded each drone's own tracking
  error, which holds only when ``H = I``.
* **graph** (sound): a funnel on ``E = H X_tilde`` bounds the tracking errors through
  ``X_tilde = H^-1 E``, so per axis ``|x_i - x_j - (h_i - h_j)| <= sum_k |Hinv_ik - Hinv_jk| rho_k``
  and the distance stays above ``|h_i - h_j| - || that bound ||_2``. While every error stays in
  its funnel, ``d_ij`` below that distance for all ``t`` guarantees safety.

Funnels shrink monotonically, so each margin grows with time: the worst moment is ``t = 0`` and
the best is the steady state ``rho = rho_inf``. ``holds_from_s`` says from when on it holds.

Memory: a few numbers per pair, ``O(n^2)``. The ``(pairs, n)`` matrix ``|Hinv_i - Hinv_j|`` is
never formed: its products with the funnel terms are made one drone's pairs at a time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from ppfc_mj.runspec import RunSpec

__all__ = ["BoundReport", "Certificate", "certify", "model_mismatch"]


@dataclass(frozen=True)
class BoundReport:
    """One bound's verdict. Margins in m (positive = safe); pair names drones ``(i, j)``."""

    holds_initially: bool
    holds_steady: bool
    margin_initial_m: float
    margin_steady_m: float
    worst_pair: tuple[int, int]
    holds_from_s: float | None  # first time from which it holds for good; None = never


PREMISE = (
    "both bounds assume every true formation error stays inside its funnel for the whole run; "
    "the controller keeps the funnel on the errors it measures, at its control instants"
)


@dataclass(frozen=True)
class Certificate:
    """Both bounds, and what they rest on (:attr:`premise`)."""

    paper: BoundReport
    graph: BoundReport
    safety_distance_m: float
    duration_s: float
    caveats: tuple[str, ...] = ()  # where this scenario weakens the premise

    @property
    def premise(self) -> list[str]:
        """The premise of both bounds, then this scenario's caveats."""
        return [PREMISE, *self.caveats]

    @property
    def holds(self) -> bool:
        """The sound (graph) bound guarantees the safety distance over the whole run."""
        return self.graph.holds_initially

    @property
    def reason(self) -> str:
        g = self.graph
        i, j = g.worst_pair
        if self.holds:
            return f"graph bound holds for every pair (smallest margin {g.margin_initial_m:.3f} m)"
        if g.holds_from_s is None:
            when = "it never holds, even at the steady state"
        else:
            when = f"it holds only from t = {g.holds_from_s:.2f} s on"
        return (
            f"graph bound margin for drone{i}-drone{j} is {g.margin_initial_m:.3f} m at t = 0 "
            f"(steady state {g.margin_steady_m:.3f} m); {when}"
        )

    @property
    def in_words(self) -> str:
        """:attr:`reason` for readers who do not know the bound: what is guaranteed, from when."""
        g, d = self.graph, self.safety_distance_m
        i, j = g.worst_pair
        if self.holds:
            return (
                f"guaranteed before the flight: while every formation error stays inside its "
                f"funnel, no two drones can come closer than {d:g} m (the tightest pair, "
                f"drone{i}-drone{j}, keeps {g.margin_initial_m:.3f} m to spare)"
            )

        def worst(margin: float, who: str) -> str:
            closest = d + margin
            if closest <= 0:
                return f"lets {who} collide"
            return f"lets {who} come within {closest:.3f} m, closer than {d:g} m"

        measured = "safety rests on how the controller flies, which the run measures"
        if g.holds_from_s is not None:
            start = worst(g.margin_initial_m, f"drone{i} and drone{j}")
            return (
                f"not guaranteed at the start: the funnels are still wide, and the worst case "
                f"inside them {start}; from t = {g.holds_from_s:.2f} s on, once the funnels "
                f"have narrowed, they guarantee {d:g} m. Until then {measured}"
            )
        return (
            f"never guaranteed: even the narrowest funnels (rho_inf) allow a worst case that "
            f"{worst(g.margin_steady_m, 'two drones')}; {measured}"
        )

    def to_dict(self) -> dict:
        return {
            "holds": self.holds,
            "reason": self.reason,
            "in_words": self.in_words,
            "premise": self.premise,
            "paper_condition": asdict(self.paper),
            "graph_bound": asdict(self.graph),
        }


def _report(margin_at: Callable[[float], np.ndarray], pairs: list[tuple[int, int]]) -> BoundReport:
    """Verdict of one bound; ``margin_at(t)`` gives every pair's margin and grows with ``t``."""
    m0, m_inf = margin_at(0.0), margin_at(np.inf)
    k0 = int(np.argmin(m0))
    holds_from: float | None = None
    if m_inf.min() > 0:
        if m0.min() > 0:
            holds_from = 0.0
        else:  # the margins grow monotonically: bracket the crossing, then bisect (to ~1 ms)
            lo, hi = 0.0, 1.0
            while margin_at(hi).min() <= 0 and hi < 1e6:
                lo, hi = hi, 2.0 * hi
            while hi - lo > 1e-3:
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if margin_at(mid).min() > 0 else (mid, hi)
            holds_from = hi
    return BoundReport(
        holds_initially=bool(m0.min() > 0),
        holds_steady=bool(m_inf.min() > 0),
        margin_initial_m=float(m0[k0]),
        margin_steady_m=float(m_inf.min()),
        worst_pair=pairs[k0],
        holds_from_s=holds_from,
    )


def certify(spec: RunSpec) -> Certificate:
    """Evaluate both bounds for a built run (cheap: no simulation)."""
    s = spec.scenario
    topo, fun, h = spec.topology, spec.funnel, spec.offsets
    n = spec.n_drones
    d = s.safety.distance
    ii, jj = np.triu_indices(n, k=1)
    pairs = list(zip(ii.tolist(), jj.tolist(), strict=True))
    if not pairs:
        nothing = BoundReport(True, True, float("inf"), float("inf"), (0, 0), 0.0)
        return Certificate(nothing, nothing, d, s.duration, _caveats(spec))
    spacing = np.linalg.norm(h[ii] - h[jj], axis=1)
    hinv = topo.coupling_inv
    # rho(t) = rho_inf + sum_k span_k exp(-k t) over the distinct decay rates k (usually one), so
    # |Hinv_i - Hinv_j| @ rho(t) = A_inf + sum_k exp(-k t) A_k: products made once, by blocks.
    span = fun.rho0 - fun.rho_inf
    rates = np.unique(fun.decay)  # at most three from a scenario (one per axis)
    terms = [fun.rho_inf, *(np.where(fun.decay == k, span, 0.0) for k in rates)]
    products = np.split(_mix_products(hinv, np.concatenate(terms, axis=1)), len(terms), axis=1)

    def rho_at(t: float) -> np.ndarray:
        return fun.rho_inf if np.isinf(t) else fun.at(t).rho

    def paper_margin(t: float) -> np.ndarray:
        rho = rho_at(t)
        return spacing - rho[ii].sum(axis=1) - rho[jj].sum(axis=1) - d

    def graph_margin(t: float) -> np.ndarray:
        # (P, 3): per-axis bound on the relative tracking error of each pair
        bound = products[0].copy()
        for k, product in zip(rates, products[1:], strict=True):
            if not np.isinf(t):
                bound += np.exp(-k * t) * product
        return spacing - np.linalg.norm(bound, axis=1) - d

    return Certificate(
        paper=_report(paper_margin, pairs),
        graph=_report(graph_margin, pairs),
        safety_distance_m=d,
        duration_s=s.duration,
        caveats=_caveats(spec),
    )


def _mix_products(hinv: np.ndarray, right: np.ndarray) -> np.ndarray:
    """``|Hinv[i] - Hinv[j]| @ right`` for every pair ``i < j`` (``np.triu_indices`` order),
    ``(P, m)``, one drone's pairs at a time: memory ``O(P m + n^2)``."""
    n = hinv.shape[0]
    out = np.empty((n * (n - 1) // 2, right.shape[1]))
    start = 0
    for i in range(n - 1):
        block = np.abs(hinv[i] - hinv[i + 1 :])  # (n - 1 - i, n)
        out[start : start + n - 1 - i] = block @ right
        start += n - 1 - i
    return out


def _caveats(spec: RunSpec) -> tuple[str, ...]:
    """Where a scenario lets the true error leave its funnel although the controller holds it."""
    s, out = spec.scenario, []
    if spec.sensors.noisy:
        out.append(
            "the sensors are noisy: the funnel holds on measured errors, the true ones may lie "
            "outside it by the measurement error"
        )
    if spec.estimator is not None:
        out.append(
            f"the controller sees an estimate (estimator.kind {spec.estimator.kind}): the funnel "
            "holds on estimated errors, the true ones may lie outside it by the estimation error"
        )
    if s.controller.on_breach == "continue":
        out.append(
            "on_breach: continue: after a breach the errors are outside their funnels and the "
            "bounds say nothing from then on"
        )
    if s.communication is not None:
        out.append(
            "the drones hear their neighbours over a delayed, lossy channel (communication): "
            "the funnel holds on the formation error each drone computes from the messages it "
            "holds, the true one may differ by what the messages miss"
        )
    if spec.faults:
        out.append(
            f"{len(spec.faults)} rotor fault(s) (faults): the controller is not told, and its "
            "allocation may no longer produce the wrench it asks for"
        )
    mismatch = model_mismatch(spec)
    if mismatch:
        out.append(
            f"the controller's model of the airframe is not the true one ({mismatch}): the "
            "funnel holds only as far as the observers absorb the difference"
        )
    if spec.timing.every_ctrl > 1:
        out.append(
            f"the controller acts every {spec.timing.every_ctrl} physics steps: between its "
            "instants the error is not checked"
        )
    return tuple(out)


def model_mismatch(spec: RunSpec) -> str:
    """How the controller's model (``controller.model``) differs from the true airframes, in
    words (``"mass 0.8 kg believed, 1 kg true"``), or ``""`` when it is the truth."""
    ctx, out = spec.controller_context, []
    for name, unit, believed, true in (
        ("mass", "kg", ctx.mass, spec.mass),
        ("inertia", "kg m^2", ctx.inertia, spec.inertia),
    ):
        if not np.array_equal(believed, true):
            b = np.unique(believed, axis=0)
            t = np.unique(true, axis=0)
            words = [", ".join(f"{np.round(v, 6).tolist()}" for v in x) for x in (b, t)]
            out.append(f"{name} {words[0]} {unit} believed, {words[1]} {unit} true")
    return "; ".join(out)
