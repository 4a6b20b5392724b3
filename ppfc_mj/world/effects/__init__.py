"""Truth effects: what the plant applies beyond the rigid body and the rotors.

Each effect is one module here with a :class:`~ppfc_mj.world.effects.base.TruthEffect` subclass
registered under a name (:func:`~ppfc_mj.world.effects.base.truth_effect`); it builds itself
from the scenario's ``truth`` block and contributes a wrench linear in the drone's rates
(velocity, Euler rates) and/or an exogenous part that depends on time only. Both backends apply
the sum of all effects the same way (:class:`~ppfc_mj.world.effects.base.Truth`); a new effect
of this form is one module plus its schema entry. An effect of another form is applied by the
plant itself: :mod:`~ppfc_mj.world.effects.downwash` (a force that depends on where the other
drones are and on their rotor forces) is built into ``RunSpec.downwash`` and registers no
:class:`TruthEffect`.
"""

from __future__ import annotations

import importlib
import pkgutil

from ppfc_mj.world.effects.base import RunFacts, Truth, TruthEffect, effect_kinds, truth_effect

__all__ = ["Truth", "TruthEffect", "RunFacts", "truth_effect", "effect_kinds", "build_effects"]

for _info in pkgutil.iter_modules(__path__):  # every effect module registers itself
    if _info.name != "base":
        importlib.import_module(f"{__name__}.{_info.name}")


def build_effects(
    truth: dict, mass, inertia, facts: RunFacts | None = None
) -> tuple[TruthEffect, ...]:
    """Every registered effect that the ``truth`` mapping configures, in registry order (given
    the run's ``facts``, through ``from_run``)."""
    out = []
    for cls in effect_kinds().values():
        if facts is None:
            effect = cls.from_truth(truth, mass, inertia)
        else:
            effect = cls.from_run(truth, mass, inertia, facts)
        if effect is not None:
            out.append(effect)
    return tuple(out)
