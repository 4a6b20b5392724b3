"""The default reward of an agent, and the shape of one of your own.

A reward is any callable ``reward(observation) -> float`` of one agent's observation (the dict
of :mod:`ppfc_mj.env.observe`), called once per agent and control step, after the step. The
default, :class:`FormationReward`, is formation tracking plus a safety margin::

    r_i = -|E_i|^2 - w_safety max(0, 1 - (d_i - d_s) / margin)^2

``E_i`` the formation error (m), ``d_i`` the distance to the nearest other drone (m), ``d_s``
the scenario's ``safety.distance``: the safety term is 0 from ``d_s + margin`` on, ``-w_safety``
at ``d_s`` and ``-4 w_safety`` at ``d_s - margin``. Defaults: ``margin = d_s``,
``w_safety = 1`` (per m^2 of formation error).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

__all__ = ["FormationReward", "RewardFn"]

RewardFn = Callable[[Mapping[str, np.ndarray]], float]


class FormationReward:
    """``-|E|^2 - w_safety max(0, 1 - (d - d_s) / margin)^2`` (the module docstring)."""

    def __init__(
        self, safety_distance: float, margin: float | None = None, w_safety: float = 1.0
    ) -> None:
        self.safety_distance = float(safety_distance)
        self.margin = float(safety_distance if margin is None else margin)
        if not self.margin > 0:
            raise ValueError(f"the safety margin must be > 0 m, got {self.margin}")
        self.w_safety = float(w_safety)

    def __call__(self, obs: Mapping[str, np.ndarray]) -> float:
        e = np.asarray(obs["formation_error"], dtype=float)
        d = np.asarray(obs["nearest_distance"], dtype=float).reshape(-1)[:1]
        return float(self.batch(e.reshape(1, 3), d)[0])

    def batch(self, formation_error: np.ndarray, nearest: np.ndarray) -> np.ndarray:
        """The reward of many agents at once: ``formation_error`` ``(..., 3)`` m, ``nearest``
        ``(...)`` m (``inf``: no other drone); ``(...)``."""
        e = np.asarray(formation_error, dtype=float)
        d = np.asarray(nearest, dtype=float)
        finite = np.isfinite(d)
        short = np.where(finite, 1.0 - (np.where(finite, d, 0.0) - self.safety_distance)
                         / self.margin, 0.0)  # fmt: skip
        return -(e * e).sum(-1) - self.w_safety * np.maximum(0.0, short) ** 2
