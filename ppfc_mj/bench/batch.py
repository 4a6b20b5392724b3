"""``ppfc-mj bench --batch W``: many worlds at once against the cores' limit.

:func:`~ppfc_mj.sim.batch.run_batch` flies ``W`` worlds of ``scenarios/paper_safe.yaml`` (each
its own seed) on ``threads`` threads; the row gives world-steps per second and its fraction of
the *bare limit*: ``threads`` cores each stepping bare ``mj_step`` of the same scene from
compiled code (no Python in between, hover thrust), measured in the same run. The specs are
built before the clock starts; what each world does in Python (its buffers, the input blocks
between its chunks, its result) is inside the clock, and the row measures it apart on one world
(``python_share``, the fastest of three): the part of one world's wall time that holds the GIL.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from ppfc_mj.bench.measure import ROOT, bare_step_us

__all__ = ["batch_row"]

SCENE = ROOT / "scenarios" / "paper_safe.yaml"


def _specs(worlds: int, duration: float | None, overrides: Sequence[str]) -> list:
    from ppfc_mj.api import build_checked, load_scenario

    base = [*([f"duration={duration}"] if duration is not None else []),
            "controller.on_breach=continue", *overrides]  # fmt: skip
    return [build_checked(load_scenario(SCENE, [*base, f"seed={k}"])) for k in range(worlds)]


def _python_share(spec) -> dict:
    """One world alone: seconds to build its buffers, to fly it (of which in Python: the input
    blocks between chunks) and to read its result."""
    from ppfc_mj.sim import callback

    t0 = time.perf_counter()
    world = callback.World(spec)
    t1 = time.perf_counter()
    refill, inner = [0.0], world.backend.refill

    def timed(start: int) -> None:
        t = time.perf_counter()
        inner(start)
        refill[0] += time.perf_counter() - t

    world.backend.refill = timed
    with callback.installed():
        world.fly()
    t2 = time.perf_counter()
    world.result(t2 - t1)
    t3 = time.perf_counter()
    python = (t1 - t0) + refill[0] + (t3 - t2)
    return {"build_s": t1 - t0, "fly_s": t2 - t1, "refill_s": refill[0], "result_s": t3 - t2,
            "python_share": python / (t3 - t0)}  # fmt: skip


def batch_row(worlds: int, threads: int, duration: float | None = None,
              overrides: Sequence[str] = ()) -> dict:  # fmt: skip
    """``worlds`` paper_safe worlds of ``duration`` s (None: the file's, 40 s) on ``threads``
    threads: world-steps/s and their fraction of ``threads`` x bare compiled ``mj_step`` of the
    same scene."""
    from ppfc_mj.api import load_scenario
    from ppfc_mj.sim.batch import run_batch

    specs = _specs(worlds, duration, overrides)
    threads = min(threads, worlds)  # run_batch uses no more threads than worlds
    run_batch(specs[:1], threads=1, keep=False)  # the kernel and the callback, compiled or loaded
    t0 = time.perf_counter()
    run_batch(specs, threads=threads, keep=False)
    wall = time.perf_counter() - t0
    steps = sum(s.timing.n_steps for s in specs)
    scene = load_scenario(SCENE, list(overrides))
    bare = min(bare_step_us(scene, 5000, compiled=True) for _ in range(3))
    rate = steps / wall
    limit = threads * 1e6 / bare
    shares = [_python_share(specs[0]) for _ in range(3)]
    one = min(shares, key=lambda r: r["build_s"] + r["fly_s"] + r["result_s"])
    return {
        "worlds": worlds,
        "threads": threads,
        "duration_s": specs[0].scenario.duration,
        "world_steps": steps,
        "wall_s": round(wall, 6),
        "world_steps_per_s": round(rate),
        "bare_compiled_us": round(bare, 3),
        "bare_limit_world_steps_per_s": round(limit),
        "fraction_of_limit": round(rate / limit, 3),
        "one_world": {k: round(v, 4) for k, v in one.items()},
    }
