"""The truth-effect interface and the sum of all effects that the plant applies.

An effect's wrench on drone ``i`` has the form::

    force_world_i  = c_f,i * X_dot_i  + f_exo,i(t)        (N, world frame)
    torque_body_i  = c_t,i * Xi_dot_i + t_exo,i(t)        (N m, body frame)

with ``c_f``, ``c_t`` ``(n, 3)`` coefficients (element-wise, per axis) and an exogenous part that
depends on time only, sampled in blocks of steps as a table ``(T, m, 6)`` (``m = 1``: the same
for every drone; ``m = n``: per drone). The torque is rotated to the world frame with the
true attitude before it enters ``xfrc_applied``.

An effect may also blow a wind (:meth:`TruthEffect.wind`, a time-only table ``(T, m, 3)`` m/s,
world frame) and give the drag of the airspeed ``v_a = X_dot - wind``
(:meth:`TruthEffect.airspeed_drag`): the force ``-(k_lin + k_quad |v_a|) v_a`` is added to
``force_world`` (:func:`~ppfc_mj.world.effects.wind.airspeed_drag`). At most one effect does.

:func:`effect_wrenches` is the compiled kernel's loop of ``Plant.apply_truth`` over the drones
(the wind's drag: :func:`~ppfc_mj.world.effects.wind.add_airspeed_drag`; the downwash:
:func:`~ppfc_mj.world.effects.downwash.add_downwash`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ppfc_mj.lawkit import compiled_part, law
from ppfc_mj.registry import Registry
from ppfc_mj.rotation import rotate

__all__ = [
    "TruthEffect",
    "Truth",
    "RunFacts",
    "truth_effect",
    "effect_kinds",
    "truth_wrench",
    "effect_wrenches",
    "truth_to_xfrc",
]


@law
def truth_wrench(coefficient, rate, exogenous):
    """One component of an effect wrench: ``c * rate + exogenous``."""
    return coefficient * rate + exogenous


@compiled_part
def effect_wrenches(exo, damp_f, damp_t, vel, rate, rot, force_world, torque_body, torque_world):
    """``Plant.apply_truth`` for the kernel, without the wind and the downwash: ``force_world =
    c_f X_dot + f_exo``, ``torque_body = c_t Xi_dot + t_exo`` and ``torque_world = R @
    torque_body``, ``(n, 3)`` each; ``exo`` ``(m, 6)`` the exogenous row of this step (``m``: 1
    or ``n``), ``damp_f``, ``damp_t`` the coefficients, ``vel``, ``rate`` the true velocity and
    Euler rates, ``rot`` ``(n, 3, 3)`` the true attitude."""
    m = exo.shape[0]
    for i in range(vel.shape[0]):
        e = i if m > 1 else 0
        for c in range(3):
            force_world[i, c] = truth_wrench(damp_f[i, c], vel[i, c], exo[e, c])
            torque_body[i, c] = truth_wrench(damp_t[i, c], rate[i, c], exo[e, 3 + c])
        tb = torque_body[i]
        torque_world[i, 0], torque_world[i, 1], torque_world[i, 2] = rotate(
            rot[i], tb[0], tb[1], tb[2]
        )


@compiled_part
def truth_to_xfrc(ids, force_world, torque_world, xfrc):
    """The end of ``Plant.apply_truth`` for the kernel: the truth wrench alone into the rows
    ``ids`` of ``xfrc`` (``xfrc_applied``; the wrench route adds the rotors' instead,
    :func:`~ppfc_mj.world.rotors.add_rotor_wrench`)."""
    for i in range(ids.shape[0]):
        for c in range(3):
            xfrc[ids[i], c], xfrc[ids[i], 3 + c] = force_world[i, c], torque_world[i, c]


@dataclass(frozen=True)
class RunFacts:
    """What an effect may need of its run beyond the ``truth`` block.

    Attributes:
        dt: the physics step, s. seed: the scenario's ``seed``.
        positions: ``(n, 3)`` the drones' initial positions, m.
    """

    dt: float
    seed: int
    positions: np.ndarray


class TruthEffect(ABC):
    """One truth effect (see the module docstring). Subclasses override what they have."""

    @classmethod
    @abstractmethod
    def from_truth(cls, truth: dict, mass: np.ndarray, inertia: np.ndarray) -> TruthEffect | None:
        """The effect configured by the scenario's ``truth`` mapping, or ``None`` when off.

        Args:
            truth: the ``truth`` block as a plain mapping.
            mass, inertia: the drones' true ``(n,)`` masses and ``(n, 3)`` inertias.
        """

    @classmethod
    def from_run(
        cls, truth: dict, mass: np.ndarray, inertia: np.ndarray, facts: RunFacts
    ) -> TruthEffect | None:
        """:meth:`from_truth` for a built run: an effect that needs the run's step, seed or
        initial positions (:class:`RunFacts`) overrides this one."""
        return cls.from_truth(truth, mass, inertia)

    def damping(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(c_f, c_t)``, ``(n, 3)`` each, or ``None``."""
        return None

    def exogenous(self, t: np.ndarray) -> np.ndarray | None:
        """``(T, m, 6)`` world force and body torque at the times ``t``, or ``None``."""
        return None

    def airspeed_drag(self) -> np.ndarray | None:
        """``(n, 2)`` per drone ``[k_lin, k_quad]`` (kg/s, kg/m) of the airspeed drag, or
        ``None`` (an effect that gives it gives :meth:`wind` too)."""
        return None

    def wind(self, t: np.ndarray, out: np.ndarray | None = None) -> np.ndarray | None:
        """``(T, m, 3)`` wind velocity at the times ``t`` (m/s, world frame), or ``None``."""
        return None


EFFECTS: Registry[TruthEffect] = Registry("truth effect")
"""The truth effects, applied in registration order."""


def truth_effect(name: str) -> Callable[[type[TruthEffect]], type[TruthEffect]]:
    """Class decorator: register an effect."""
    return EFFECTS.register(name)


def effect_kinds() -> dict[str, type[TruthEffect]]:
    return EFFECTS.entries()


class Truth:
    """The sum of the effects of a run, in the form both backends apply.

    Attributes:
        damping_force, damping_torque: ``(n, 3)`` summed coefficients ``c_f``, ``c_t``.
        per_drone: whether the exogenous table has one row per drone (else one for all).
        windy: whether an effect blows a wind (then ``air_drag``, ``(n, 2)`` its ``[k_lin,
            k_quad]``, and ``wind_width``, the rows of its table per time: ``n`` or 1).
    """

    def __init__(self, effects: Sequence[TruthEffect], n: int) -> None:
        self.effects = tuple(effects)
        self.n = n
        self.damping_force = np.zeros((n, 3))
        self.damping_torque = np.zeros((n, 3))
        for e in self.effects:
            d = e.damping()
            if d is not None:
                self.damping_force = self.damping_force + d[0]
                self.damping_torque = self.damping_torque + d[1]
        probe = [e.exogenous(np.zeros(1)) for e in self.effects]
        self.per_drone = any(p is not None and p.shape[1] > 1 for p in probe)
        blowing = [e for e in self.effects if e.airspeed_drag() is not None]
        if len(blowing) > 1:
            raise ValueError("at most one truth effect may blow a wind")
        self._wind = blowing[0] if blowing else None
        self.windy = self._wind is not None
        self.air_drag = np.zeros((n, 2)) if self._wind is None else self._wind.airspeed_drag()
        self.wind_width = 1 if self._wind is None else self._wind.wind(np.zeros(1)).shape[1]

    @property
    def width(self) -> int:
        """Rows of the exogenous table per time: ``n`` or 1."""
        return self.n if self.per_drone else 1

    def exogenous(self, t: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """``(T, width, 6)``: the summed exogenous force and torque at the times ``t``."""
        t = np.asarray(t, dtype=float).reshape(-1)
        if out is None:
            out = np.zeros((t.size, self.width, 6))
        else:
            out[...] = 0.0
        for e in self.effects:
            table = e.exogenous(t)
            if table is not None:
                out += table
        return out

    def wind(self, t: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """``(T, wind_width, 3)``: the wind at the times ``t`` (zero in still air)."""
        t = np.asarray(t, dtype=float).reshape(-1)
        if self._wind is None:
            if out is None:
                return np.zeros((t.size, 1, 3))
            out[...] = 0.0
            return out
        return self._wind.wind(t, out)
