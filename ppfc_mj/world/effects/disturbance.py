"""The paper's disturbances: sums of sinusoids on each axis, the same for every drone.

``force = sum_j a_j sin(w_j t + p_j)`` (N, world frame) and the same form for the torque (N m,
body frame); scenario keys ``truth.force`` and ``truth.torque`` (lists of ``{amplitude,
frequency, phase}``, per axis). The paper: ``0.1 sin t`` on every axis of both.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ppfc_mj.world.effects.base import TruthEffect, truth_effect

__all__ = ["Sinusoids"]


def _terms(items: Sequence[dict]) -> np.ndarray:
    """``(j, 3, 3)``: ``[amplitude, frequency, phase]`` per axis of each term."""
    rows = [[t["amplitude"], t.get("frequency", (1.0,) * 3), t.get("phase", (0.0,) * 3)]
            for t in items]  # fmt: skip
    return np.asarray(rows, dtype=float).reshape(-1, 3, 3)


@truth_effect("disturbance")
class Sinusoids(TruthEffect):
    def __init__(self, force: Sequence[dict], torque: Sequence[dict]) -> None:
        self.force, self.torque = _terms(force), _terms(torque)

    @classmethod
    def from_truth(cls, truth: dict, mass: np.ndarray, inertia: np.ndarray) -> Sinusoids | None:
        force, torque = truth.get("force", ()), truth.get("torque", ())
        return cls(force, torque) if (force or torque) else None

    def exogenous(self, t: np.ndarray) -> np.ndarray:
        out = np.zeros((t.size, 1, 6))
        for col, terms in ((0, self.force), (3, self.torque)):
            for a, w, p in terms:  # (3,) each
                out[:, 0, col : col + 3] += a * np.sin(w * t[:, None] + p)
        return out
