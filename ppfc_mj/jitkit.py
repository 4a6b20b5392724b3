"""The numba side of :mod:`ppfc_mj.lawkit`: laws made jittable, a cache keyed on their sources,
and named fields in two flat buffers.

- :func:`register_laws` tells numba about every registered law (``register_jitable``), so the
  compiled step calls the functions the numpy path calls.
- :class:`CompiledStep` compiles a step function made by a factory, with numba's on-disk cache.
  numba keys its cache on the cached function's own bytecode and, for a closure, on its closure
  variables, but it never looks at the functions it calls (numba issues #1833, #9483). The
  factory therefore receives the *law version*, an integer digest of every law's source file and
  of every ppfc_mj file the compiled code can refer to (:func:`law_digest`), and must keep it as
  a closure variable: a changed law is a new cache key,
  so a stale kernel cannot be loaded. The step returns the version it was compiled with when
  called with ``k < 0``, and :class:`CompiledStep` checks it.
- :class:`Layout`: a float64 buffer ``f`` and an int64 buffer ``ix`` holding named fields back
  to back (numba's dispatch costs about 55 ns per argument, so a step takes a few buffers rather
  than dozens of arrays); :func:`fv1`/:func:`fv2`/:func:`fv3`/:func:`iv1`/:func:`iv2` make
  views from inside compiled code without reference counting; :func:`external` records an
  array owned elsewhere (``mjData``'s) by address, so a step needs no argument per array.
"""

from __future__ import annotations

import hashlib
import math
import sys
import time
from collections.abc import Callable
from enum import IntEnum
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
from llvmlite import ir
from numba import carray, njit, types
from numba.core import cgutils
from numba.core.registry import CPUDispatcher
from numba.extending import intrinsic, overload, register_jitable

from ppfc_mj import lawkit

__all__ = [
    "register_laws",
    "law_digest",
    "CompiledStep",
    "Layout",
    "fv1",
    "fv2",
    "fv3",
    "iv1",
    "iv2",
    "external",
    "ext_f64",
    "ext_i32",
    "f64_pointer",
    "i32_pointer",
    "i64_pointer",
    "address_of",
    "void_pointer",
    "call_at",
    "cycles",
    "lap",
    "cycle_rate",
]

_JITTED: set[Any] = set()


@overload(lawkit.where)
def _where_scalar(cond, a, b):
    return lambda cond, a, b: a if cond else b


def register_laws() -> None:
    """Make every registered law callable from compiled code (idempotent)."""
    for fn in lawkit.registered():
        if fn not in _JITTED:
            register_jitable(fn)
            _JITTED.add(fn)


def law_digest(*modules: ModuleType, step: Callable[..., Any] | None = None) -> str:
    """sha256 over the names and bytes of :func:`ppfc_mj.lawkit.source_files`: ``modules``, the
    globals and closure functions of ``step``, and what they refer to, transitively."""
    namespace = None
    if step is not None:  # its globals, and the functions it closes over (a controller's step)
        cells = {f"<cell {k}>": c.cell_contents for k, c in enumerate(step.__closure__ or ())}
        namespace = {**step.__globals__, **cells}
    h = hashlib.sha256()
    for path in lawkit.source_files(sys.modules[__name__], *modules, namespace=namespace):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


class CompiledStep:
    """A compiled step function and the law version it was built for.

    Args:
        make: ``make(law_version) -> step``; ``step(k, ...)`` must return ``law_version`` for
            ``k < 0``. Its closure variables must be plain values or plain functions (numba
            pickles them into the cache key; a dispatcher would differ in every process).
        name: a label for messages (``"closed-loop kernel"``).
        modules: the modules the step is made in (their files and what they refer to count).
    """

    def __init__(
        self, make: Callable[[int], Callable[..., int]], name: str, *modules: ModuleType
    ) -> None:
        register_laws()
        reached = law_digest(*modules, step=make(0))  # what the step reaches, and its name:
        self.digest = hashlib.sha256(f"{reached} {name}".encode()).hexdigest()  # two variants
        # of one factory (a kernel and its profiled twin) are two versions, two cache keys
        self.version = int(self.digest[:15], 16)
        py_func = make(self.version)
        for cell in py_func.__closure__ or ():
            if isinstance(cell.cell_contents, CPUDispatcher):
                raise TypeError(f"{name}: a closure variable is a numba dispatcher (uncachable)")
        self.name = name
        self.function = njit(cache=True, error_model="numpy")(py_func)

    def prepare(self, *args: Any) -> None:
        """Compile (or load from the cache) for these argument types and check the version."""
        marker = self._marker()
        fresh = marker is None or not marker.exists()
        if fresh and not self.function.signatures:
            print(
                f"ppfc-mj: compiling the {self.name} (once per change of the laws, about 30 s; "
                "cached afterwards)",
                file=sys.stderr,
                flush=True,
            )
        t0 = time.perf_counter()
        got = self.function(-1, *args)
        self.load_s = time.perf_counter() - t0
        if got != self.version:
            raise RuntimeError(f"{self.name}: compiled for law version {got}, not {self.version}")
        if marker is not None and fresh:
            try:
                marker.touch()
            except OSError:
                pass

    def _marker(self) -> Path | None:
        path = getattr(getattr(self.function, "_cache", None), "_cache_path", None)
        return None if path is None else Path(path) / f"ppfc-{self.digest[:20]}.ready"


class Layout:
    """Named fields of a float64 buffer ``f`` and an int64 buffer ``ix``.

    ``ix`` starts with its header: ``ix[0]`` is where the int offset table starts, ``ix[1 :
    F + 2]`` are the float offsets, then come the ``I + 1`` int offsets and the int data.

    Args:
        floats: a shape for every member of one ``IntEnum`` (values ``0 .. F - 1``).
        ints: the same for the int fields (another ``IntEnum``).
    """

    def __init__(
        self, floats: dict[IntEnum, tuple[int, ...]], ints: dict[IntEnum, tuple[int, ...]]
    ) -> None:
        for table in (floats, ints):
            members = list(type(next(iter(table))))
            if sorted(table, key=int) != members or [int(m) for m in members] != list(
                range(len(members))
            ):
                raise ValueError(f"shapes needed for every member of {type(members[0]).__name__}")
        nf, ni = len(floats), len(ints)
        f_off = np.cumsum([0] + [math.prod(floats[k]) for k in sorted(floats, key=int)])
        head = 1 + (nf + 1) + (ni + 1)
        i_off = head + np.cumsum([0] + [math.prod(ints[k]) for k in sorted(ints, key=int)])
        self.f = np.zeros(int(f_off[-1]))
        self.ix = np.zeros(int(i_off[-1]), dtype=np.int64)
        self.ix[0] = nf + 2
        self.ix[1 : nf + 2] = f_off
        self.ix[nf + 2 : head] = i_off
        self._fshape, self._ishape = floats, ints
        self._f_off, self._i_off = f_off, i_off

    def fv(self, field: IntEnum) -> np.ndarray:
        """numpy view of a float field, in its declared shape."""
        k = int(field)
        return self.f[self._f_off[k] : self._f_off[k + 1]].reshape(self._fshape[field])

    def iv(self, field: IntEnum) -> np.ndarray:
        """numpy view of an int field, in its declared shape."""
        k = int(field)
        return self.ix[self._i_off[k] : self._i_off[k + 1]].reshape(self._ishape[field])


@intrinsic
def _address(typingctx, arr, offset):
    """Pointer to ``arr[offset]`` (for views that need no reference counting)."""
    sig = types.CPointer(arr.dtype)(arr, offset)

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        return builder.gep(ary.data, [args[1]])

    return sig, codegen


def _pointer(dtype):
    @intrinsic
    def pointer(typingctx, address):
        """The int64 ``address`` as a pointer to ``dtype``."""
        sig = types.CPointer(dtype)(types.int64)

        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

        return sig, codegen

    return pointer


_f64_pointer, _i32_pointer = _pointer(types.float64), _pointer(types.int32)
f64_pointer, i32_pointer, i64_pointer = _f64_pointer, _i32_pointer, _pointer(types.int64)


@intrinsic
def address_of(typingctx, pointer):
    """A ``voidptr`` (a C callback's argument) as its int64 address."""
    sig = types.int64(types.voidptr)

    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], context.get_value_type(types.int64))

    return sig, codegen


@intrinsic
def void_pointer(typingctx, address):
    """The int64 ``address`` as a ``voidptr`` (a C function's pointer argument)."""
    sig = types.voidptr(types.int64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.voidptr))

    return sig, codegen


@intrinsic
def call_at(typingctx, function, a, b, c):
    """Call the C function ``void f(int64, int64, int64)`` at address ``function`` (a cfunc's
    ``address``): how one control callback reaches the step of each world's controller kind."""
    sig = types.void(types.int64, types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        i64 = context.get_value_type(types.int64)
        fnty = ir.FunctionType(ir.VoidType(), [i64, i64, i64])
        builder.call(builder.inttoptr(args[0], fnty.as_pointer()), args[1:])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def cycles(typingctx):
    """The CPU's cycle counter (``llvm.readcyclecounter``: ``rdtsc`` on x86, about 10 ns)."""
    sig = types.int64()

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.IntType(64), [])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.readcyclecounter")
        return builder.call(fn, [])

    return sig, codegen


@njit
def lap(prof, part, t0):
    """Where ``prof[0]`` is nonzero (profiling on), add the cycles since ``t0`` to
    ``prof[1 + part]`` and return the counter; else 0 (nothing is read)."""
    if prof[0] == 0.0:
        return 0
    t = cycles()
    prof[1 + part] += t - t0
    return t


def cycle_rate(seconds: float = 0.05) -> float:
    """Counter ticks per second, measured against ``time.perf_counter`` over ``seconds``."""
    on = np.ones(2)
    lap(on, 0, 0)
    t0, c0 = time.perf_counter(), lap(on, 0, 0)
    time.sleep(seconds)
    t1, c1 = time.perf_counter(), lap(on, 0, 0)
    return (c1 - c0) / (t1 - t0)


def external(array: np.ndarray) -> list[int]:
    """``[address, size, stride]`` of an array owned elsewhere (MuJoCo's ``mjData``), for
    :func:`ext_f64` / :func:`ext_i32`; the owner must outlive every compiled call using it."""
    return [array.ctypes.data, array.size, array.strides[0] // array.itemsize if array.ndim else 1]


@njit
def ext_f64(table, k):
    """Contiguous float64 array ``k`` of an ``(m, 3)`` table of :func:`external` rows."""
    return carray(_f64_pointer(table[k, 0]), table[k, 1])


@njit
def ext_i32(table, k):
    """Int32 array ``k`` with its stride: ``(size * stride,)``, read ``a[i * stride]``."""
    return carray(_i32_pointer(table[k, 0]), table[k, 1] * table[k, 2])


@njit
def fv1(f, ix, field):
    """1-D view of float field ``field``."""
    return carray(_address(f, ix[1 + field]), ix[2 + field] - ix[1 + field])


@njit
def fv2(f, ix, field, cols):
    """``(rows, cols)`` view of a float field."""
    start = ix[1 + field]
    return carray(_address(f, start), ((ix[2 + field] - start) // cols, cols))


@njit
def fv3(f, ix, field, mid, cols):
    """``(rows, mid, cols)`` view of a float field."""
    start = ix[1 + field]
    return carray(_address(f, start), ((ix[2 + field] - start) // (mid * cols), mid, cols))


@njit
def iv1(ix, field):
    """1-D view of int field ``field``."""
    start = ix[ix[0] + field]
    return carray(_address(ix, start), ix[ix[0] + field + 1] - start)


@njit
def iv2(ix, field, cols):
    """``(rows, cols)`` view of an int field."""
    start = ix[ix[0] + field]
    return carray(_address(ix, start), ((ix[ix[0] + field + 1] - start) // cols, cols))
