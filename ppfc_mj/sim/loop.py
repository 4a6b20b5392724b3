"""The closed loop: one skeleton for both backends, from a built run to its result arrays.

:func:`run` makes the parts of a :class:`~ppfc_mj.runspec.RunSpec`, picks the backend
(``controller.backend``: ``numba`` the compiled kernel, ``numpy`` the readable reference) and
steps it: each physics step the backend does everything around ``mj_step`` and returns
:class:`~ppfc_mj.sim.events.Code` bits; this loop turns them into events, stops where the
scenario says, calls ``mj_step`` and records contacts. A rotor fault (``RunSpec.faults``) takes
effect at its step, before the backend's work of that step, on either backend through its
``apply_fault``, and is an event of the run. The backends only write arrays; the
metrics and the recording are made from the :class:`~ppfc_mj.sim.result.RunResult` afterwards.
Failures never lose what was computed: a funnel breach (when the scenario says stop), a diverging
simulation, Ctrl-C and an unexpected exception (status ``error``, its traceback in
``RunResult.traceback``) all return the rows logged so far with a status and a reason.
The loop's state lives in a :class:`ClosedLoop`, which ``run`` steps to the end in one call and
``ppfc_mj.env`` a control period at a time (the same steps, in the same order).
"""

from __future__ import annotations

import sys
import time
import traceback
from collections.abc import Callable
from typing import Any

import numpy as np
from mujoco import MjData

from ppfc_mj.runspec import RunSpec
from ppfc_mj.sim.events import (
    Code,
    breach_events,
    contact_events,
    diverged_end,
    fault_event,
    non_finite_thrust,
    obstacle_events,
)
from ppfc_mj.sim.parts import LoopParts, make_parts
from ppfc_mj.sim.result import RunResult, SafetyEvent, assemble, logged_rows
from ppfc_mj.world.faults import RotorFault
from ppfc_mj.world.obstacles import obstacle_contacts

__all__ = ["run", "ClosedLoop", "with_rows", "RowsHook"]

RowsHook = Callable[[np.ndarray, dict[str, np.ndarray]], None]


def with_rows(
    on_block: Callable[[int, int], None] | None,
    on_rows: RowsHook | None,
    spec: RunSpec,
    backend: Any,
) -> Callable[[int, int], None] | None:
    """``on_block`` that also hands ``on_rows`` the rows logged so far (both engines)."""
    if on_rows is None:
        return on_block

    def block(step: int, total: int) -> None:
        if on_block is not None:
            on_block(step, total)
        on_rows(*logged_rows(spec, backend))

    return block


def run(
    spec: RunSpec,
    *,
    progress: bool = False,
    on_block: Callable[[int, int], None] | None = None,
    on_step: Callable[[int, MjData], None] | None = None,
    on_rows: RowsHook | None = None,
) -> RunResult:
    """Fly a built run headless and return its arrays (no summary: see ``ppfc_mj.simulate``).

    Args:
        spec: the built run.
        progress: show a progress bar on stderr.
        on_block: called as ``on_block(steps_done, steps_total)`` about every 1 % of the run.
        on_step: a probe, called as ``on_step(k, data)`` with the ``MjData`` of time ``k dt``
            after the closed loop's work of step ``k`` (also the step a run stops at) and
            before its ``mj_step``: for checks that need every step, such as a brute-force
            minimum distance. Read, don't write.
        on_rows: called as ``on_rows(t, series)`` with the rows logged so far
            (:func:`~ppfc_mj.sim.result.logged_rows`: views of the buffers), with ``on_block``,
            on either engine: for a live view (``ppfc_mj.record.live``). Read, don't write.
    """
    if _engine(spec, on_step) == "callback":
        from ppfc_mj.sim.callback import fly_one

        bar = _progress_bar(spec.timing.n_steps, spec.scenario.name) if progress else None
        try:
            result = fly_one(spec, bar=bar, on_block=on_block, on_rows=on_rows)
        finally:
            if bar is not None:
                bar.close()
        if result is not None:
            return result
        _notice("its event buffer overflowed")
    parts = make_parts(spec)
    parts.scene.reset()
    rng = np.random.default_rng(spec.scenario.seed)
    if spec.scenario.controller.backend == "numba" and spec.estimator is not None:
        _estimator_notice(spec.estimator.kind)
    if spec.scenario.controller.backend == "numba" and spec.estimator is None:
        from ppfc_mj.sim.compiled import CompiledBackend  # loads numba only when asked

        backend = CompiledBackend(parts, rng)  # compiles the kernel, or loads it from the cache
    else:
        from ppfc_mj.sim.numpy_step import NumpyStep

        backend = NumpyStep(parts, rng)
    bar = _progress_bar(spec.timing.n_steps, spec.scenario.name) if progress else None
    on_block = with_rows(on_block, on_rows, spec, backend)
    loop = ClosedLoop(parts, backend, on_block=on_block, on_step=on_step, bar=bar)
    try:
        loop.run_to(spec.timing.n_steps + 1)
    finally:
        if bar is not None:
            bar.close()
    return loop.result()


class ClosedLoop:
    """The closed loop of one run between calls: :meth:`run_to` steps it on, :meth:`result`
    returns its arrays. :func:`run` makes one and runs it to the end in one call;
    ``ppfc_mj.env`` runs it a control period at a time.

    Args:
        parts: the run's parts (their scene reset); backend: its backend over them.
        on_block, on_step: as for :func:`run`; bar: a progress bar to update (or ``None``).

    Attributes:
        next: the next physics step to run; step: the last one run (``RunResult.steps``).
        done: the run has ended (its last step, a stop, divergence, an error, Ctrl-C).
        stop_on_breach: stop at a new funnel breach (``controller.on_breach: stop``).
        stop_on_contact: stop at a new contact (status ``stopped_on_contact``; ``run`` never).
    """

    def __init__(
        self,
        parts: LoopParts,
        backend: Any,
        *,
        on_block: Callable[[int, int], None] | None = None,
        on_step: Callable[[int, MjData], None] | None = None,
        bar: Any = None,
    ) -> None:
        self.parts, self.backend, self.spec = parts, backend, parts.spec
        self.on_block, self.on_step, self.bar = on_block, on_step, bar
        self.stop_on_breach = self.spec.scenario.controller.on_breach == "stop"
        self.stop_on_contact = False
        self.events: list[SafetyEvent] = []
        self.in_contact: set[tuple[int, int]] = set()
        self.touching: set[tuple[int, int]] = set()  # (drone, obstacle)
        self.status, self.reason, self.error = "completed", "", ""
        self.faults = list(self.spec.faults)  # sorted by step
        self.next_fault = self.faults[0].step if self.faults else -1
        self.next = self.step = 0
        self.done = False
        self.wall = 0.0

    def run_to(self, stop: int) -> bool:
        """Run the steps ``next .. stop - 1`` (``stop`` at most ``n_steps + 1``: the last step
        has no ``mj_step``); ``False`` once the run has ended."""
        if self.done:
            return False
        if stop <= self.next:
            return True
        backend, data, plant = self.backend, self.parts.scene.data, self.parts.plant
        tm = self.spec.timing
        dt, n_steps = tm.dt, tm.n_steps
        stop_on_breach, stop_on_contact = self.stop_on_breach, self.stop_on_contact
        events, in_contact, on_step = self.events, self.in_contact, self.on_step
        scene, touching = self.parts.scene, self.touching
        obstacles = scene.geom_obstacle if self.spec.obstacles else None
        bar, on_block = self.bar, self.on_block
        block = max(1, n_steps // 100)
        step_fn, advance, refill = backend.step, backend.advance, backend.refill
        track = bar is not None or on_block is not None
        inputs_bit, stopped_bits = int(Code.INPUTS), int(Code.DIVERGED | Code.BAD_THRUST)
        faults, next_fault = self.faults, self.next_fault
        status, reason, error = self.status, self.reason, self.error
        step = self.next
        ended = True
        wall0 = time.perf_counter()
        try:
            for step in range(self.next, min(stop, n_steps + 1)):
                if step == next_fault:  # before the step's control: its command meets the fault
                    next_fault = _apply_faults(backend.apply_fault, faults, step, dt, events)
                code = step_fn(step)
                if code:  # (Code members are looked up only here: 85 ns each)
                    if code & inputs_bit:  # the next block of time-only inputs
                        refill(step)
                        code = step_fn(step)
                if on_step is not None:
                    on_step(step, data)
                if code:
                    t = step * dt
                    if code & stopped_bits:
                        if code & Code.DIVERGED:  # the state after the mj_step of step - 1
                            step -= 1
                            t = step * dt + dt
                            plant.read()
                            why, who = plant.divergence()
                        else:
                            why, who = non_finite_thrust(backend.thrusts)
                        reason, event = diverged_end(why, who, t)
                        status = "diverged"
                        events.append(event)
                        break
                    if code & Code.NEW_BREACH:
                        events.extend(breach_events(backend.new_breach, backend.iota, t))
                        if stop_on_breach:
                            status = "stopped_on_breach"
                            reason = events[-1].detail + f" at t = {t:.3f} s"
                            break
                if step == n_steps:
                    break
                advance()
                if data.ncon:  # found by this mj_step on the configuration it started from: time t
                    new = contact_events(plant.drone_contacts(), in_contact, step * dt)
                    if obstacles is not None:
                        pairs = obstacle_contacts(data, scene.geom_drone, obstacles)
                        new += obstacle_events(pairs, touching, step * dt)
                    events.extend(new)
                    if new and stop_on_contact:
                        status = "stopped_on_contact"
                        reason = new[-1].detail + f" at t = {step * dt:.3f} s"
                        break
                if track and step % block == 0:
                    if bar is not None:
                        bar.update(block)
                    if on_block is not None:
                        on_block(step, n_steps)
            else:
                ended = stop > n_steps
        except KeyboardInterrupt:
            status, reason = "interrupted", f"interrupted by the user at t = {step * dt:.3f} s"
        except Exception as exc:  # a bug, not a verdict: keep what was computed and say so
            status, error = "error", traceback.format_exc()
            reason = f"internal error at t = {step * dt:.3f} s: {type(exc).__name__}: {exc}"
        self.wall += time.perf_counter() - wall0
        self.status, self.reason, self.error = status, reason, error
        self.next_fault, self.step, self.done = next_fault, step, ended
        self.next = step + 1
        return not ended

    def result(self) -> RunResult:
        """The arrays of the steps run so far, with the run's status."""
        return assemble(self.parts, self.backend, self.step, self.status, self.reason,
                        list(self.events), self.wall, self.error)  # fmt: skip


_NOTICES: set[str] = set()


def _notice(why: str) -> None:
    """One line on stderr (once per process and reason): the loop runs instead."""
    if why not in _NOTICES:
        _NOTICES.add(why)
        print(f"ppfc-mj: the callback engine cannot run this ({why}): the loop runs it",
              file=sys.stderr, flush=True)  # fmt: skip


def _estimator_notice(kind: str) -> None:
    """One line on stderr (once per process): the compiled kernel has no estimator yet."""
    why = f"estimator.kind {kind}"
    if why not in _NOTICES:
        _NOTICES.add(why)
        print(f"ppfc-mj: the compiled kernel has no estimator ({why}): the numpy loop flies the "
              "controller, the filter runs compiled", file=sys.stderr, flush=True)  # fmt: skip


def _engine(spec: RunSpec, on_step: Callable | None) -> str:
    """``controller.engine`` resolved: ``auto`` is the callback engine for the compiled backend
    where it can run (no per-step probe, MuJoCo's layout verified), else the loop."""
    ctrl = spec.scenario.controller
    if spec.estimator is not None:  # the numpy loop flies the estimator (_estimator_notice)
        return "loop"
    if ctrl.engine == "loop" or ctrl.backend != "numba":
        if ctrl.engine == "callback":
            _notice("controller.backend is numpy")
        return "loop"
    if on_step is not None:
        if ctrl.engine == "callback":
            _notice("an on_step probe needs Python at every step")
        return "loop"
    from ppfc_mj.sim.callback import unsupported

    why = unsupported(spec)
    if why is not None:  # auto: said only where MuJoCo's layout is not the one verified
        if ctrl.engine == "callback" or why.startswith("MuJoCo"):
            _notice(why)
        return "loop"
    return "callback"


def _apply_faults(
    apply: Callable[[RotorFault], None],
    faults: list[RotorFault],
    step: int,
    dt: float,
    events: list[SafetyEvent],
) -> int:
    """Apply the faults of ``step`` (taken off the front of ``faults``), one event each; the
    step of the next fault, or -1."""
    while faults and faults[0].step == step:
        f = faults.pop(0)
        apply(f)
        events.append(fault_event(f, step * dt))
    return faults[0].step if faults else -1


def _progress_bar(total: int, name: str):
    from tqdm import tqdm

    return tqdm(total=total, desc=name, unit="step", unit_scale=True, leave=False, file=sys.stderr)
