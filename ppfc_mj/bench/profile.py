"""``ppfc-mj bench --profile``: where a physics step of the compiled closed loop goes.

The kernel (:mod:`ppfc_mj.sim.kernel`) reads the CPU's cycle counter between its parts where
profiling is switched on (``Field.PROFILE[0]``; :func:`ppfc_mj.jitkit.lap`), and a controller
whose compiled step names its own parts (``CompiledController.parts``, the PPF law's) splits its
compute and commit the same way. A profiled run is the benchmark's generated grid flown on the
callback engine; every part is reported in microseconds per physics step, beside the run's wall
time per step and bare ``mj_step`` of the same scene. The counter costs about 10 ns a read (13
reads a step, more with the controller's parts): the profiled run is that much slower than an
unprofiled one, which the table says.

Beside the parts, what bounds them from below: bare ``mj_step`` called from compiled code, in
hover and from the flight's own last state (short bursts from the same state, alternately),
and the floor of the laws' elementary functions (:mod:`ppfc_mj.bench.floor`). With the
callback target (``TARGETS``) they say how much of a step the target leaves to the kernel and
whether the laws' scalar calls alone fit in it.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from ppfc_mj.bench.floor import floor_row
from ppfc_mj.bench.report import TARGETS

__all__ = ["profile_run", "format_profile", "nested_parts", "budget_lines"]

BURST = 250
"""Physics steps per bare burst: long enough to time, short enough that a flight's last state
with its commands held is still that flight."""
FLOOR_STEPS, FLOOR_SKIP = 1000, 100
"""Physics steps over which the elementary functions are counted, after the first ones (the
drones start at rest, where more of the laws' arguments coincide)."""

NESTED = {"controller compute": "compute", "applied wrench and commit": "commit"}
"""The kernel parts the controller's own parts split, by the prefix of their names."""


def nested_parts(row: dict) -> list[tuple[str, str | None]]:
    """``(kernel part, None)`` for every part of a profile row, each followed by
    ``(kernel part, controller part)`` for the controller's parts within it."""
    out: list[tuple[str, str | None]] = []
    for name in row["parts_us"]:
        out.append((name, None))
        prefix = NESTED.get(name)
        out += [(name, sub) for sub in row["controller_parts_us"] if prefix and
                sub.startswith(prefix)]  # fmt: skip
    return out


def profile_run(n: int, route: str, steps: int, controller: str = "ppfc",
                overrides: Sequence[str] = ()) -> dict:  # fmt: skip
    """Fly the ``n``-drone grid for ``steps`` physics steps on the callback engine with the
    profile on; us per physics step of every part, the wall time and bare ``mj_step``."""
    from ppfc_mj.api import build_checked
    from ppfc_mj.bench.measure import bare_step_us, closed_step_us, formation_scenario
    from ppfc_mj.jitkit import cycle_rate
    from ppfc_mj.sim.callback import World, installed
    from ppfc_mj.sim.kernel import PROFILE_PARTS, Field

    scenario = formation_scenario(n, route, steps, "numba", controller, engine="callback",
                                  overrides=overrides)  # fmt: skip
    spec = build_checked(scenario)
    world = World(spec, profiled=True)
    compiled = type(world.parts.controller).compiled()
    prof = world.backend.buffers.fv(Field.PROFILE)
    prof[0] = 1.0
    sub = None
    if compiled.profile is not None:
        sub = world.backend.controller_buffers.fv(compiled.profile)
        sub[0] = 1.0
    t0 = time.perf_counter()
    with installed():
        world.fly()
    wall = time.perf_counter() - t0
    flown = spec.timing.n_steps  # physics steps (the kernel runs once more, after the last)
    rate = cycle_rate()
    if rate <= 0:  # llvm.readcyclecounter reads 0 where the CPU offers no counter to it
        raise ValueError("this CPU offers no cycle counter to compiled code: nothing to profile")
    us = 1e6 / rate / flown
    parts = {name: float(prof[1 + k]) * us for k, name in enumerate(PROFILE_PARTS)}
    controller_parts = {}
    if sub is not None:
        controller_parts = {name: float(sub[1 + k]) * us for k, name in enumerate(compiled.parts)}
    bare_hover, bare_flight = _bare_hover_and_flight(scenario, world.parts.scene, steps)
    plain = closed_step_us(scenario)[0]
    skip = min(FLOOR_SKIP, steps // 2)
    floor = floor_row(scenario, min(steps, skip + FLOOR_STEPS), skip)
    return {
        "drones": n,
        "route": route,
        "controller": controller,
        "steps": flown,
        "parts_us": parts,
        "controller_parts_us": controller_parts,
        "profiled_us": wall / flown * 1e6,
        "closed_us": plain,
        "bare_us": bare_step_us(scenario, steps),
        "bare_compiled_us": bare_hover,
        "bare_flight_us": bare_flight,
        "floor": floor,
        "target": TARGETS.get(f"callback_ratio_n{n}"),
        "counter_hz": rate,
    }


def _bare_hover_and_flight(scenario, scene, steps: int, repeat: int = 5) -> tuple[float, float]:
    """Bare ``mj_step`` from compiled code, us per step, the fastest of ``repeat`` bursts of at
    most :data:`BURST` steps each: in hover (``bare_step_us(compiled=True)``) and from the
    flown ``scene``'s last state with its last commands held, both bursts alternately, each
    flight burst from the same state."""
    import mujoco

    from ppfc_mj.bench.measure import bare_step_us
    from ppfc_mj.sim.callback import fly_bare

    burst = min(steps, BURST)
    m, d = scene.model, scene.data
    start = mujoco.MjData(m)
    mujoco.mj_copyData(start, m, d)
    hover, flight = [], []
    for _ in range(repeat):
        hover.append(bare_step_us(scenario, burst, compiled=True))
        mujoco.mj_copyData(d, m, start)
        t0 = time.perf_counter()
        fly_bare(m, d, burst)
        flight.append((time.perf_counter() - t0) / burst * 1e6)
    return min(hover), min(flight)


def budget_lines(row: dict) -> list[str]:
    """The profile's last lines: bare ``mj_step`` in hover and from the flight, the laws'
    elementary functions and their floor, and (where the drone count has a callback target)
    what that target leaves beyond ``mj_step``."""
    floor, target = row["floor"], row.get("target")
    excess = row["bare_flight_us"] - row["bare_compiled_us"]
    calls = ", ".join(f"{k} {v['per_step']:.0f}" for k, v in sorted(
        floor["functions"].items(), key=lambda kv: -kv[1]["us"]))  # fmt: skip
    lines = [
        f"  mj_step from compiled code: {row['bare_compiled_us']:.3f} us in hover, "
        f"{row['bare_flight_us']:.3f} us from the flight's last state ({excess:+.3f} us)",
        f"  elementary functions: {floor['evaluations']:.0f} evaluations a step ({calls}), at "
        f"least {floor['floor_us']:.3f} us as scalar calls",
    ]
    if target is not None:
        budget = (target - 1.0) * row["bare_us"]
        lines.append(f"  the target {target:g}x bare leaves {budget:.3f} us a step beyond "
                     f"mj_step; the flight's extra physics and the floor take "
                     f"{excess + floor['floor_us']:.3f} us of it")  # fmt: skip
    return lines


def format_profile(row: dict) -> str:
    """The profile of one run as a table (``ppfc-mj bench --profile``)."""
    parts, sub = row["parts_us"], row["controller_parts_us"]
    total = sum(parts.values())
    lines = [f"profile: {row['controller']}, {row['drones']} drones, {row['route']} route, "
             f"callback engine, {row['steps']} physics steps"]  # fmt: skip
    lines.append(f"  {'part':<34} {'us/step':>8} {'share':>6}")
    for name, sub_name in nested_parts(row):
        if sub_name is None:
            value = parts[name]
            lines.append(f"  {name:<34} {value:>8.3f} {100 * value / total:>5.1f}%")
        else:
            lines.append(f"    {sub_name:<32} {sub[sub_name]:>8.3f}")
    lines.append(f"  {'sum of the parts':<34} {total:>8.3f}")
    lines.append(f"  wall time per step: profiled {row['profiled_us']:.3f} us, unprofiled "
                 f"{row['closed_us']:.3f} us; bare mj_step {row['bare_us']:.3f} us (a Python "
                 "loop)")  # fmt: skip
    return "\n".join(lines + budget_lines(row))
