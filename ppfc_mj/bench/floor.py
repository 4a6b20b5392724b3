"""The least a step's elementary functions cost (``ppfc-mj bench --profile``'s floor).

The laws call elementary functions (``np.exp``, ``np.tanh``, ``np.arctan2``...) on every drone
at every step, and the compiled kernel evaluates each one as a scalar call, exactly as the numpy
reference does. Two measurements bound what that costs:

- :func:`elementary_counts`: how many evaluations of each function one physics step makes,
  counted on the numpy twin of the step (:class:`~ppfc_mj.sim.numpy_step.NumpyStep`, the same
  laws on whole arrays) by wrapping the numpy functions while, and only while, a step runs.
  Within a step, a function of an argument it has already been given that step for the same
  drone counts once (compiled code may share such calls: a law's sine of an angle another law
  has taken), and a sine and a cosine of the same argument count once, as one ``sincos`` call;
  the funnel's exponential counts once for all drones, as the compiled step shares it between
  drones with equal funnels. Rows of an array whose first axis is the drones are the drones';
  other values are shared. The input blocks that both backends fill in numpy between steps are
  not counted.
- :func:`elementary_ns`: what one evaluation of each costs in compiled code, in a loop of
  independent calls on arguments of the size the laws see (throughput, not latency: the least
  a call can cost).

Their product is a floor under the kernel for these laws as scalar calls. It is a floor, not
an estimate: every distinct value is paid once, at its best throughput, and the kernel also
does its arithmetic, its memory traffic and its bookkeeping.
"""

from __future__ import annotations

import sys
import time
from collections import Counter

import numpy as np

__all__ = ["FUNCTIONS", "elementary_counts", "elementary_ns", "floor_row"]

FUNCTIONS: dict[str, tuple[float, float]] = {
    "exp": (-10.0, 0.0),
    "expm1": (-1.0, 0.0),
    "log": (0.5, 2.0),
    "log1p": (-0.5, 1.0),
    "tanh": (-3.0, 3.0),
    "arctanh": (-0.9, 0.9),
    "sin": (-1.0, 1.0),
    "cos": (-1.0, 1.0),
    "sincos": (-1.0, 1.0),
    "tan": (-1.0, 1.0),
    "arctan": (-2.0, 2.0),
    "arctan2": (-1.0, 1.0),
    "arcsin": (-0.5, 0.5),
    "arccos": (-0.5, 0.5),
    "sqrt": (0.0, 10.0),
    "hypot": (-1.0, 1.0),
}
"""The functions counted, each with the range its timing arguments are drawn from. ``sincos``
is a sine and a cosine of the same argument, which compiled code takes in one call (glibc's
``sincos``): counted once, priced as one."""

_BINARY = {"arctan2", "hypot"}
_WRAPPED = [name for name in FUNCTIONS if name != "sincos"]
SHARED = {"funnel_value"}
"""Laws whose values the compiled step shares between drones (the funnel, between drones with
equal funnels): their evaluations are counted once for all drones, not once per drone."""


def elementary_counts(scenario, steps: int, start: int = 0) -> dict[str, float]:
    """Distinct evaluations of each of :data:`FUNCTIONS` per physics step of ``scenario`` (any
    backend: it is flown on the numpy one) over its steps ``start .. steps - 1``: within a step,
    the same function of the same argument on the same drone counts once (compiled code may
    share such calls; :data:`SHARED` laws' values are shared between drones), and a sine and a
    cosine of it once as ``sincos``; functions never called are left out."""
    from ppfc_mj.runspec import build
    from ppfc_mj.sim.loop import ClosedLoop
    from ppfc_mj.sim.numpy_step import NumpyStep
    from ppfc_mj.sim.parts import make_parts

    controller = scenario.controller.model_copy(update={"backend": "numpy"})
    spec = build(scenario.model_copy(update={"controller": controller}))
    parts = make_parts(spec)
    parts.scene.reset()
    stepper = NumpyStep(parts, np.random.default_rng(spec.scenario.seed))
    counts: Counter[str] = Counter()
    seen: dict[str, set] = {name: set() for name in _WRAPPED}
    inside = [False]
    originals = {name: getattr(np, name) for name in _WRAPPED}
    n = spec.n_drones

    def counted(name, fn):
        def call(*args, **kwargs):
            out = fn(*args, **kwargs)
            if inside[0]:
                shape = np.shape(out)
                flat = [np.broadcast_to(a, shape).ravel().tolist() for a in args]
                drone = np.broadcast_to(-1, shape)  # shared, unless its rows are the drones'
                if shape[:1] == (n,) and sys._getframe(1).f_code.co_name not in SHARED:
                    drone = np.broadcast_to(np.arange(n).reshape((n,) + (1,) * (len(shape) - 1)),
                                            shape)  # fmt: skip
                seen[name].update(zip(drone.ravel().tolist(), *flat, strict=True))
            return out

        return call

    plain_step = stepper.step

    def step(k: int) -> int:
        inside[0] = k >= start
        try:
            return plain_step(k)
        finally:
            inside[0] = False
            both = len(seen["sin"] & seen["cos"])
            counts["sincos"] += both
            for name, values in seen.items():
                counts[name] += len(values) - (both if name in ("sin", "cos") else 0)
                values.clear()

    stepper.step = step
    loop = ClosedLoop(parts, stepper)
    for name, fn in originals.items():
        setattr(np, name, counted(name, fn))
    try:
        loop.run_to(min(steps, spec.timing.n_steps))
    finally:
        for name, fn in originals.items():
            setattr(np, name, fn)
    counted_steps = max(1, loop.step + 1 - start)
    return {name: counts[name] / counted_steps for name in FUNCTIONS if counts[name]}


def _timer(name: str):
    """A compiled loop of ``repeats`` passes of ``out[i] = name(x[i])`` (``name(x[i], y[i])``
    for the binary functions; a sine plus a cosine of ``x[i]`` for ``sincos``)."""
    from numba import njit

    fn = None if name == "sincos" else getattr(np, name)
    if name == "sincos":
        call = njit(lambda a, b: np.sin(a) + np.cos(a))
    elif name in _BINARY:
        call = njit(lambda a, b: fn(a, b))
    else:
        call = njit(lambda a, b: fn(a))

    @njit(cache=False)
    def run(x, y, out, repeats):
        for _ in range(repeats):
            for i in range(x.size):
                out[i] = call(x[i], y[i])

    return run


def elementary_ns(names, size: int = 4096, repeats: int = 200, rounds: int = 5) -> dict:
    """ns per compiled evaluation of each function in ``names`` (the fastest of ``rounds``)."""
    rng = np.random.default_rng(0)
    out: dict[str, float] = {}
    for name in names:
        lo, hi = FUNCTIONS[name]
        x, y = rng.uniform(lo, hi, size), rng.uniform(lo, hi, size)
        if name == "arctan2":
            y = rng.uniform(0.5, 1.5, size)
        buf = np.empty(size)
        run = _timer(name)
        run(x, y, buf, 1)
        best = float("inf")
        for _ in range(rounds):
            t0 = time.perf_counter()
            run(x, y, buf, repeats)
            best = min(best, time.perf_counter() - t0)
        out[name] = best / (size * repeats) * 1e9
    return out


def floor_row(scenario, steps: int, start: int = 0) -> dict:
    """Counts per step (steps ``start .. steps - 1``), ns per evaluation and their product
    summed, us per physics step."""
    counts = elementary_counts(scenario, steps, start)
    ns = elementary_ns(counts)
    per_function = {
        name: {"per_step": counts[name], "ns": ns[name], "us": counts[name] * ns[name] * 1e-3}
        for name in counts
    }
    return {
        "functions": per_function,
        "evaluations": sum(counts.values()),
        "floor_us": sum(v["us"] for v in per_function.values()),
    }
