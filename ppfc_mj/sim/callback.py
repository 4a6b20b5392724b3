"""The callback engine (``controller.engine: callback``): the compiled step inside ``mj_step``.

MuJoCo calls its control callback (``mjcb_control``) inside every ``mj_step``, after collision
and the velocity stage, before actuation: where :mod:`ppfc_mj.sim.loop` calls the kernel, with
the contacts of the configuration the step starts from (those the loop reads after ``mj_step``).
One compiled callback serves the process while a run needs it (:func:`installed`: removed after,
also on Ctrl-C and errors). Every run has its own ``MjModel``; the callback finds the world of
the model it is given through the model's custom numbers (``numeric`` "ppfc_world" of
``models/arena.xml``: a marker and the address of the world's *record*: its buffers, its
``mjData``, status word, step and event buffer; ``mjData.userdata`` would not do: MuJoCo's
automatic reset of a diverging ``mjData`` clears it) and calls, for the world's own ``mjData``
only, through the record the step of that world's controller kind:
the loop's kernel (:func:`~ppfc_mj.sim.kernel.kernel_for`) and then what the loop does in Python
(the breach events, the first contact of each drone pair). It never raises: it sets the status
word, which the host reads between chunks. The host steps a world in chunks that end where the
loop needs Python (the next block of time-only inputs, a rotor fault), with ``mj_step`` called
from compiled code without the GIL (:func:`_fly`, so worlds run in threads: :mod:`.batch`), and
calls the last step's kernel itself, as the loop does (no ``mj_step`` after it). Once a world
stops (breach with ``on_breach: stop``, divergence), the callback does nothing more for it; the
physics of the chunk's remaining steps (at most one) is not part of the result.

The offsets the callback reads (``mjModel.nnumericdata`` and ``numeric_data``; ``mjData.ncon``
and ``contact``; ``mjContact``'s size and ``geom``) are found on a probe model and verified on a
second (:mod:`.callback_layout`); where they cannot be, runs fall back to the loop with a notice.
One difference is left, in theory: a state that only MuJoCo's position or velocity check finds
bad (NaN or beyond 1e10, yet within the kernel's runaway distance after the acceleration check
passed) is reset by ``mj_step`` before the callback sees it, where the loop's kernel sees it
first; the run stops as diverged on both, with another reason.
"""

from __future__ import annotations

import ctypes
import threading
import time
import traceback
import types as pytypes
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from enum import IntEnum
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numba import carray, cfunc, njit, types

from ppfc_mj.jitkit import (
    CompiledStep,
    address_of,
    call_at,
    ext_f64,
    ext_i32,
    f64_pointer,
    fv2,
    i32_pointer,
    i64_pointer,
    iv1,
    iv2,
    void_pointer,
)
from ppfc_mj.runspec import RunSpec
from ppfc_mj.sim import callback_layout
from ppfc_mj.sim.callback_layout import Offsets
from ppfc_mj.sim.compiled import CompiledBackend
from ppfc_mj.sim.events import (
    Code,
    breach_event,
    contact_event,
    diverged_end,
    fault_event,
    non_finite_thrust,
)
from ppfc_mj.sim.kernel import IntField
from ppfc_mj.sim.parts import LoopParts, make_parts
from ppfc_mj.sim.result import RunResult, SafetyEvent, assemble, logged_rows
from ppfc_mj.world.plant import DIVERGENCE_WARNINGS

__all__ = ["calibrate", "unsupported", "installed", "World", "fly_one", "fly_bare", "Offsets"]

R = IntEnum(  # the fields of a world's record (int64)
    "R", "STATUS K STOP CODE FN F NF IX NIX CF NCF CI NCI LOG ROWS COLS GEOMS NGEOM EVENTS VALUES "
    "CAP NEV IOTA SNAP NSNAP DATA", start=0)  # fmt: skip
_RLEN = len(R)
RUNNING, STOPPED, MISALIGNED, OVERFLOW = range(4)  # R.STATUS
BREACH, CONTACT = 1, 2  # event kinds: (kind, step, drone or i, axis or j)
WORLD = 2  # the model's numeric "ppfc_world" (models/arena.xml): [marker, record] (int64 bits)
_MARKER = 0x7070_6663_6D6A_0017
_INPUTS, _NEW, _STOP = int(Code.INPUTS), int(Code.NEW_BREACH), int(Code.STOP)
_DIVERGED, _HALT = int(Code.DIVERGED), int(Code.DIVERGED | Code.BAD_THRUST)
_QPOS, _QVEL, _WARN = 0, 1, 6  # rows of IntField.EXT (ppfc_mj.sim.kernel)


def _mj_step_symbol() -> None:
    """Make ``mj_step`` of MuJoCo's library visible to compiled code (by name: cacheable)."""
    import llvmlite.binding as llvm

    lib = sorted(Path(mujoco.__file__).parent.glob("*mujoco*.[sd][oyl]*"))
    lib = [p for p in lib if p.name.startswith(("libmujoco", "mujoco.dll"))]
    if not lib:
        raise OSError("MuJoCo's shared library was not found beside the mujoco package")
    llvm.load_library_permanently(str(lib[0]))


_mj_step = types.ExternalFunction("mj_step", types.void(types.voidptr, types.voidptr))


@njit(nogil=True, cache=True)
def _fly(model, data, record, n):
    """``mj_step`` ``n`` times without the GIL; stops after the step in which the world stops."""
    r = carray(i64_pointer(record), _RLEN)
    for _ in range(n):
        _mj_step(void_pointer(model), void_pointer(data))
        if r[R.STATUS] != RUNNING:
            return


def fly_bare(model: mujoco.MjModel, data: mujoco.MjData, n: int) -> None:
    """``n`` plain ``mj_step`` from compiled code (no world: the benchmarks' bare limit)."""
    _ready()
    record = np.zeros(_RLEN, np.int64)
    record[R.STATUS] = RUNNING
    _fly(model._address, data._address, record.ctypes.data, n)


def _dispatcher(nnumericdata_at: int, numeric_at: int):
    def dispatch(model, data):
        """The control callback: the step of the world whose record the model names (its
        ``numeric`` data: untouched by MuJoCo's resets of mjData), for that world's data."""
        m, d = address_of(model), address_of(data)
        if carray(i64_pointer(m + nnumericdata_at), 1)[0] < WORLD:
            return
        mark = carray(i64_pointer(carray(i64_pointer(m + numeric_at), 1)[0]), WORLD)
        if mark[0] == _MARKER:
            r = carray(i64_pointer(mark[1]), _RLEN)
            if r[R.DATA] == d:
                call_at(r[R.FN], m, d, mark[1])

    return dispatch


@njit
def _event(r, kind, k, a, b, value):
    """Append an event; False (status OVERFLOW) when the buffer is full."""
    n = r[R.NEV]
    if n >= r[R.CAP]:
        r[R.STATUS] = OVERFLOW
        return False
    ev = carray(i64_pointer(r[R.EVENTS]), (r[R.CAP], 4))
    ev[n, 0], ev[n, 1], ev[n, 2], ev[n, 3] = kind, k, a, b
    carray(f64_pointer(r[R.VALUES]), r[R.CAP])[n] = value
    r[R.NEV] = n + 1
    return True


@njit
def _contacts(r, data, k, ncon_at, contact_at, size, geom_at):
    """The first contact of each drone pair at step ``k`` (Plant.drone_contacts)."""
    ncon = carray(i32_pointer(data + ncon_at), 1)[0]
    drone = carray(i64_pointer(r[R.GEOMS]), r[R.NGEOM])
    base, ng = carray(i64_pointer(data + contact_at), 1)[0], drone.shape[0]
    ev = carray(i64_pointer(r[R.EVENTS]), (r[R.CAP], 4))
    for q in range(ncon):
        g = carray(i32_pointer(base + q * size + geom_at), 2)
        if 0 <= g[0] < ng and 0 <= g[1] < ng and drone[g[0]] >= 0 and drone[g[1]] >= 0:
            a, b = min(drone[g[0]], drone[g[1]]), max(drone[g[0]], drone[g[1]])
            seen = a == b
            for e in range(r[R.NEV]):
                seen = seen or (ev[e, 0] == CONTACT and ev[e, 2] == a and ev[e, 3] == b)
            if not seen and not _event(r, CONTACT, k, a, b, 0.0):
                return


@njit
def _stop(r, ix, k, code):
    """The world stops at step ``k``; a divergence keeps the state it was found in."""
    r[R.STATUS], r[R.STOP], r[R.CODE] = STOPPED, k, code
    if code & _DIVERGED:
        ext, snap = iv2(ix, IntField.EXT, 3), carray(f64_pointer(r[R.SNAP]), r[R.NSNAP])
        qpos, qvel, warnings = ext_f64(ext, _QPOS), ext_f64(ext, _QVEL), ext_i32(ext, _WARN)
        snap[: qpos.shape[0]] = qpos
        snap[qpos.shape[0] : qpos.shape[0] + qvel.shape[0]] = qvel
        ids, at = iv1(ix, IntField.WARN_IDS), qpos.shape[0] + qvel.shape[0]
        for w in range(ids.shape[0]):
            snap[at + w] = warnings[ids[w] * ext[_WARN, 2]]


_KERNEL = None  # in each world step's globals: its kernel (:func:`_step_for`)


def _world_step(version: int, ncon_at: int, contact_at: int, size: int, geom_at: int):
    def world_step(model, data, record):
        """One physics step of the world of ``record`` (``_KERNEL``: its kernel)."""
        if version < 0:
            return
        r = carray(i64_pointer(record), _RLEN)
        if r[R.STATUS] != RUNNING:
            return
        k, ix = r[R.K], carray(i64_pointer(r[R.IX]), r[R.NIX])
        cf, ci = carray(f64_pointer(r[R.CF]), r[R.NCF]), carray(i64_pointer(r[R.CI]), r[R.NCI])
        code = _KERNEL(k, carray(f64_pointer(r[R.F]), r[R.NF]), ix, cf, ci,
                       carray(f64_pointer(r[R.LOG]), (r[R.ROWS], r[R.COLS])))  # fmt: skip
        r[R.K] = k + 1
        if code & _INPUTS:  # the host's chunks end where a block does: never here
            r[R.STATUS] = MISALIGNED
        elif code & _HALT:
            _stop(r, ix, k, code)
        else:
            if code & _NEW:
                new, iota = iv2(ix, IntField.NEW_BREACH, 3), fv2(cf, ci, r[R.IOTA], 3)
                for i in range(new.shape[0]):
                    for c in range(3):
                        if new[i, c] and not _event(r, BREACH, k, i, c, abs(iota[i, c])):
                            return
                if code & _STOP:
                    _stop(r, ix, k, code)
                    return
            _contacts(r, data, k, ncon_at, contact_at, size, geom_at)

    return world_step


def _compile_cfunc(fn, signature, tag: str = "", **global_names):
    """``cfunc(signature, cache=True)`` of ``fn`` with extra module globals (a dispatcher is no
    closure variable: numba's cache key would differ in every process, see jitkit), named
    ``qualname__tag`` (one compiled name per kernel: see ``ppfc_mj.sim.kernel``)."""
    g = {**fn.__globals__, **global_names}
    made = pytypes.FunctionType(fn.__code__, g, fn.__name__, None, fn.__closure__)
    made.__qualname__ = f"{fn.__qualname__}__{tag}" if tag else fn.__qualname__
    made.__module__ = fn.__module__
    return cfunc(signature, cache=True)(made)


_STEPS: dict[tuple[int, str], object] = {}
_DISPATCH: list = []


def calibrate() -> tuple[Offsets | None, str]:
    """The struct offsets (:mod:`.callback_layout`), or ``None`` and why not."""
    return callback_layout.calibrate(_mj_step_symbol)


def unsupported(spec: RunSpec) -> str | None:
    """None when ``spec`` can fly on the callback engine, else the reason."""
    if spec.scenario.controller.backend != "numba":
        return "controller.backend is numpy (the callback engine drives the compiled step)"
    if spec.obstacles:  # the callback finds drone-drone contacts only
        return "obstacles: the loop finds the drones' contacts with them"
    off, why = calibrate()
    return None if off is not None else f"MuJoCo's struct layout: {why}"


def _step_for(kernel: CompiledStep):
    """The compiled world step of a kernel (one per controller kind and process)."""
    with _LOCK:
        if (kernel.version, kernel.name) not in _STEPS:
            off = calibrate()[0]
            sig = types.void(types.int64, types.int64, types.int64)
            fn = _world_step(kernel.version, off.ncon, off.contact, off.contact_size,
                             off.contact_geom)  # fmt: skip
            step = _compile_cfunc(fn, sig, str(kernel.version), _KERNEL=kernel.function)
            _STEPS[kernel.version, kernel.name] = step
        return _STEPS[kernel.version, kernel.name]


_LOCK = threading.Lock()
_USERS = [0, None]  # runs that need the callback now; the callback that was installed before


def _ready() -> None:
    """Compile (or load) the callback and the stepper, once per process."""
    with _LOCK:
        if not _DISPATCH:
            off = calibrate()[0]
            sig = types.void(types.voidptr, types.voidptr)
            dispatch = _compile_cfunc(_dispatcher(off.nnumericdata, off.numeric_data), sig)
            proto = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
            _DISPATCH.extend([dispatch, ctypes.cast(dispatch.address, proto)])
            _fly(0, 0, np.zeros(_RLEN, np.int64).ctypes.data, 0)


@contextmanager
def installed() -> Iterator[None]:
    """The callback installed while any run needs it; the previous one restored after."""
    _ready()
    with _LOCK:
        if _USERS[0] == 0:
            _USERS[1] = mujoco.get_mjcb_control()
            mujoco.set_mjcb_control(_DISPATCH[1])
        _USERS[0] += 1
    try:
        yield
    finally:
        with _LOCK:
            _USERS[0] -= 1
            if _USERS[0] == 0:
                mujoco.set_mjcb_control(_USERS[1])
                _USERS[1] = None


class World:
    """One run on the callback engine: its parts, the compiled backend's buffers, its record.

    :meth:`fly` steps it (inside :func:`installed`), :meth:`result` reads it out. ``parts``:
    the run's parts when the caller made them (:mod:`ppfc_mj.sim.vec`: a wrapped controller),
    their scene not yet reset; ``profiled``: the kernel that counts its parts' cycles.
    """

    def __init__(self, spec: RunSpec, parts: LoopParts | None = None, profiled: bool = False
                 ) -> None:  # fmt: skip
        self.spec = spec
        self.parts = parts = make_parts(spec) if parts is None else parts
        parts.scene.reset()
        self.backend = b = CompiledBackend(parts, np.random.default_rng(spec.scenario.seed),
                                           profiled)  # fmt: skip
        n, data = spec.n_drones, parts.scene.data
        cap = 3 * n + max(64, 4 * n)  # every breach, and first contacts
        self.events, self.values = np.zeros((cap, 4), np.int64), np.zeros(cap)
        self.snap = np.zeros(data.qpos.size + data.qvel.size + len(DIVERGENCE_WARNINGS))
        self.geoms = np.asarray(parts.scene.geom_drone, dtype=np.int64)
        r = self.record = np.zeros(_RLEN, np.int64)
        f, ix, cf, ci, log = b.args
        for field, array in ((R.F, f), (R.IX, ix), (R.CF, cf), (R.CI, ci), (R.LOG, log),
                             (R.GEOMS, self.geoms), (R.EVENTS, self.events),
                             (R.VALUES, self.values), (R.SNAP, self.snap)):  # fmt: skip
            r[field] = array.ctypes.data
        r[R.NF], r[R.NIX], r[R.NCF], r[R.NCI] = f.size, ix.size, cf.size, ci.size
        r[R.ROWS], r[R.COLS], r[R.NGEOM], r[R.CAP] = *log.shape, self.geoms.size, cap
        r[R.NSNAP], r[R.DATA] = self.snap.size, data._address
        r[R.IOTA] = int(type(parts.controller).compiled().telemetry["iota"])
        r[R.FN] = _step_for(b.kernel).address
        _ready()
        self.faults: list[tuple[int, SafetyEvent]] = []
        self.cancel = threading.Event()  # set: stop between chunks (status interrupted)
        self.interrupted_at = -1

    def fly(self, on_chunk: Callable[[int], None] | None = None) -> None:
        """Steps 0 .. n_steps in chunks (a block of inputs or up to a fault), the last one's
        kernel from here; stops where the record's status says, or when :attr:`cancel` is set."""
        b, r, scene, n_steps = self.backend, self.record, self.parts.scene, self.spec.timing.n_steps
        faults, k = list(self.spec.faults), 0
        addresses = (scene.model._address, scene.data._address, r.ctypes.data)
        mark = scene.model.numeric_data[:WORLD]  # the arena's first numeric (models/arena.xml)
        if scene.model.nnumeric < 1 or scene.model.numeric_size[0] != WORLD:
            raise RuntimeError("the scene has no numeric 'ppfc_world' for the callback engine")
        mark.view(np.int64)[:] = [_MARKER, r.ctypes.data]
        try:
            while r[R.STATUS] == RUNNING and k <= n_steps:
                if self.cancel.is_set():
                    self.interrupted_at = k
                    return
                while faults and faults[0].step == k:  # before the step's control (the loop)
                    self._fault(faults.pop(0), k)
                if not 0 <= k - b.inputs.start < b.inputs.block:
                    b.refill(k)
                if k == n_steps:  # the loop's last step: its kernel, no mj_step
                    self._last(b.step(k), k)
                    r[R.K] = k + 1
                    return
                end = min(b.inputs.start + b.inputs.block, n_steps)
                if faults:
                    end = min(end, faults[0].step)
                _fly(*addresses, end - k)
                if r[R.STATUS] == RUNNING and r[R.K] != end:  # never loop without progress
                    raise RuntimeError(f"the control callback ran {r[R.K] - k} of {end - k} steps")
                k = int(r[R.K])
                if on_chunk is not None:
                    on_chunk(k)
        finally:
            mark[:] = 0.0

    def last_step(self) -> None:
        """The run's last step ``n_steps`` (its kernel, no ``mj_step``), as :meth:`fly` ends."""
        b, k = self.backend, self.spec.timing.n_steps
        if not 0 <= k - b.inputs.start < b.inputs.block:
            b.refill(k)
        self._last(b.step(k), k)
        self.record[R.K] = k + 1

    def _fault(self, fault, k: int) -> None:
        self.backend.apply_fault(fault)
        self.faults.append((k, fault_event(fault, k * self.spec.timing.dt)))

    def _last(self, code: int, k: int) -> None:
        """What the callback does with a step's code, for the last step (run here)."""
        r, b, data = self.record, self.backend, self.parts.scene.data
        if code & _NEW and not code & _HALT:
            for i, c in zip(*np.nonzero(b.new_breach), strict=True):
                n = r[R.NEV]
                self.events[n], self.values[n] = (BREACH, k, i, c), abs(b.iota[i, c])
                r[R.NEV] = n + 1
        if code & (_HALT | _STOP):
            r[R.STATUS], r[R.STOP], r[R.CODE] = STOPPED, k, code
            nq, nv = data.qpos.size, data.qvel.size  # the state found now: as _stop keeps it
            self.snap[:nq], self.snap[nq : nq + nv] = data.qpos, data.qvel
            self.snap[nq + nv :] = [data.warning[w].number for w in DIVERGENCE_WARNINGS]

    def result(self, wall: float) -> RunResult:
        """The run's :class:`RunResult` (as :func:`ppfc_mj.sim.loop.run` makes it)."""
        r, dt, n_steps = self.record, self.spec.timing.dt, self.spec.timing.n_steps
        keyed = [((k, 0, 0, 0), e) for k, e in self.faults]
        for (kind, k, a, c), value in zip(self.events[: r[R.NEV]], self.values, strict=False):
            k, a, c = int(k), int(a), int(c)
            if kind == BREACH:
                keyed.append(((k, 1, 0, 0), breach_event(a, c, float(value), k * dt)))
            else:  # within a step, pairs in order (np.unique in the loop)
                keyed.append(((k, 2, a, c), contact_event(a, c, k * dt)))
        events = [e for _, e in sorted(keyed, key=lambda x: x[0])]
        status, reason, error, steps = "completed", "", "", n_steps
        if r[R.STATUS] == STOPPED:
            status, reason, steps = self._stopped(events)
        elif r[R.STATUS] == MISALIGNED:
            steps, status = int(r[R.K]) - 1, "error"
            reason = f"internal error at t = {steps * dt:.3f} s: the chunks missed a block"
        elif self.interrupted_at >= 0:
            steps, status = self.interrupted_at, "interrupted"
            reason = f"interrupted by the user at t = {steps * dt:.3f} s"
        return assemble(self.parts, self.backend, steps, status, reason, events, wall, error)

    def _stopped(self, events: list[SafetyEvent]) -> tuple[str, str, int]:
        r, b, dt = self.record, self.backend, self.spec.timing.dt
        k, code = int(r[R.STOP]), int(r[R.CODE])
        if code & _STOP and not code & _HALT:
            return "stopped_on_breach", events[-1].detail + f" at t = {k * dt:.3f} s", k
        if code & _DIVERGED:  # the state after the mj_step of step k - 1, as it was found
            k -= 1
            t = k * dt + dt
            plant, data = self.parts.plant, self.parts.scene.data
            nq, nv = data.qpos.size, data.qvel.size
            data.qpos[:], data.qvel[:] = self.snap[:nq], self.snap[nq : nq + nv]
            for w, number in zip(DIVERGENCE_WARNINGS, self.snap[nq + nv :], strict=True):
                data.warning[w].number = int(number)
            plant.read()
            why, who = plant.divergence()
        else:
            t = k * dt
            why, who = non_finite_thrust(b.thrusts)
        reason, event = diverged_end(why, who, t)
        events.append(event)
        return "diverged", reason, k

    @property
    def overflowed(self) -> bool:
        return self.record[R.STATUS] == OVERFLOW


def fly_one(spec: RunSpec, *, bar: Any = None, on_block: Callable[[int, int], None] | None = None,
            on_rows: Callable | None = None) -> RunResult | None:  # fmt: skip
    """One run on the callback engine (``None``: its event buffer overflowed; run the loop).
    ``bar``: a progress bar to update per chunk (the caller's: it closes it); ``on_block``,
    ``on_rows``: as for :func:`ppfc_mj.sim.loop.run`, per chunk."""
    world = World(spec)
    n_steps = spec.timing.n_steps
    done = [0]

    def on_chunk(k: int) -> None:
        if bar is not None:
            bar.update(k - done[0])
        if on_block is not None:
            on_block(k, n_steps)
        if on_rows is not None:
            on_rows(*logged_rows(spec, world.backend))
        done[0] = k

    error = ""
    wall0 = time.perf_counter()
    try:
        with installed():
            hooked = any(h is not None for h in (bar, on_block, on_rows))
            world.fly(on_chunk if hooked else None)
    except KeyboardInterrupt:
        world.interrupted_at = int(world.record[R.K])
    except Exception as exc:  # a bug, not a verdict: keep what was computed and say so
        error = traceback.format_exc()
        world.interrupted_at = -1
        k = int(world.record[R.K])
        result = world.result(time.perf_counter() - wall0)
        result.status, result.traceback = "error", error
        t = k * spec.timing.dt
        result.reason = f"internal error at t = {t:.3f} s: {type(exc).__name__}: {exc}"
        return result
    if world.overflowed:
        return None
    return world.result(time.perf_counter() - wall0)
