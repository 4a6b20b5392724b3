"""Where the callback engine's C code finds MuJoCo's fields: byte offsets in ``mjModel``,
``mjData`` and ``mjContact``, found at start-up and verified (:mod:`ppfc_mj.sim.callback`).

Each is found on a probe model by searching the struct's bytes for what its numpy views report
(an address, a size, a value written into it) and checked on a second probe of another shape
(more contacts, actuators with activations: arrays that are empty in the first). A MuJoCo whose
layout differs fails the check, and runs fall back to the loop.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from typing import NamedTuple

import mujoco
import numpy as np

__all__ = ["Offsets", "calibrate", "verify"]


class Offsets(NamedTuple):
    """Byte offsets in MuJoCo's structs (found by :func:`calibrate`)."""

    nnumericdata: int  # mjModel.nnumericdata (int64)
    numeric_data: int  # mjModel.numeric_data (pointer)
    ncon: int  # mjData.ncon (int32)
    contact: int  # mjData.contact (pointer)
    contact_size: int  # sizeof(mjContact)
    contact_geom: int  # offsetof(mjContact, geom) (int32[2])


_CALIBRATION: tuple[Offsets | None, str] | None = None


def _probe(numeric: int, pairs: int) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """Boxes touching in pairs, ``numeric`` custom numbers; with ``pairs > 1`` also a motor with
    activation (``na > 0``) and user data: arrays that are empty in the other probe."""
    spec = mujoco.MjSpec()
    spec.add_numeric(name="probe", size=numeric)
    spec.nuserdata = 5 * (pairs - 1)
    for q in range(pairs):
        for z in (0.0, 0.15):
            body = spec.worldbody.add_body(pos=[q, 0.0, 1.0 + z])
            joint = body.add_freejoint(name=f"j{q}{z}")
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.1, 0.1])
            if pairs > 1:
                motor = spec.add_actuator(trntype=mujoco.mjtTrn.mjTRN_JOINT, target=joint.name)
                motor.dyntype, motor.dynprm[0] = mujoco.mjtDyn.mjDYN_FILTER, 0.1
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _words(address: int, start: int, stop: int, dtype) -> np.ndarray:
    return np.frombuffer(ctypes.string_at(address + start, stop - start), dtype=dtype)


def _find(address: int, start: int, value: int, dtype, limit: int = 1 << 16) -> int:
    """The offset (after ``start``) of the field holding ``value``, read 256 bytes at a time
    (never far past the struct's fields), or -1. Of consecutive pointer fields holding the same
    address (empty arrays before a non-empty one) the last is the one that owns it."""
    size = np.dtype(dtype).itemsize
    start -= start % size
    for at in range(start, start + limit, 256):
        hit = np.flatnonzero(_words(address, at, at + 256, dtype) == value)
        if hit.size:
            at += int(hit[0]) * size
            while _words(address, at + size, at + 2 * size, dtype)[0] == value:
                at += size
            return at
    return -1


def _locate(model: mujoco.MjModel, data: mujoco.MjData) -> Offsets:
    after = data.warning.number.ctypes.data - data._address - 4  # the solver stats come first
    base = data.contact.dist.ctypes.data  # mjContact's first member
    ncon, data.ncon = data.ncon, 6209758  # a value no other int of the struct holds
    try:
        ncon_at = _find(data._address, after, 6209758, np.int32)
    finally:
        data.ncon = ncon
    return Offsets(
        _find(model._address, 0, model.nnumericdata, np.int64, 4096),
        _find(model._address, 0, model.numeric_data.ctypes.data, np.int64),
        ncon_at,
        _find(data._address, after, base, np.int64),
        data.contact.geom.strides[0],
        data.contact.geom.ctypes.data - base,
    )


def verify(off: Offsets, model: mujoco.MjModel, data: mujoco.MjData) -> str:
    """What the offsets get wrong on this model and data ("" when they read it right)."""

    def word(address: int, at: int, dtype) -> int:
        return int(_words(address, at, at + np.dtype(dtype).itemsize, dtype)[0])

    if min(off) < 0:
        return "a field was not found"
    if word(model._address, off.nnumericdata, np.int64) != model.nnumericdata:
        return "mjModel.nnumericdata"
    if word(model._address, off.numeric_data, np.int64) != model.numeric_data.ctypes.data:
        return "mjModel.numeric_data"
    if word(data._address, off.ncon, np.int32) != data.ncon or data.ncon < 2:
        return "mjData.ncon"
    base = word(data._address, off.contact, np.int64)
    if base != data.contact.dist.ctypes.data or off.contact_size != data.contact.geom.strides[0]:
        return "mjData.contact"
    for q in range(data.ncon):
        got = _words(base, q * off.contact_size + off.contact_geom,
                     q * off.contact_size + off.contact_geom + 8, np.int32)  # fmt: skip
        if list(got) != list(data.contact.geom[q]):
            return "mjContact.geom"
    return ""


def calibrate(prepare: Callable[[], None]) -> tuple[Offsets | None, str]:
    """The offsets, found on one probe and verified on another (once per process; ``prepare``
    first), or ``None`` and why not."""
    global _CALIBRATION
    if _CALIBRATION is None:
        try:
            prepare()
            off = _locate(*_probe(3001, 1))
            wrong = verify(off, *_probe(4999, 2))
            _CALIBRATION = (None, f"{wrong} could not be verified") if wrong else (off, "")
        except Exception as exc:  # an unknown layout: the loop runs instead
            _CALIBRATION = (None, f"{type(exc).__name__}: {exc}")
    return _CALIBRATION
