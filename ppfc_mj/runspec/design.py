"""Design figures a baseline's default gains are sized from (not the plant's truth in the loop).

:func:`disturbance_bound` is the bound ``D`` a sliding-mode designer would write down from the
scenario's documented disturbance (``controller.smc.bound``, ``docs/baselines.md``)::

    D_k = (sum_j |A_jk| + c_lin v_max) / m_min        m/s^2, axis k

with ``A_jk`` the amplitudes of ``truth.force`` (N), ``c_lin`` the platform's ``truth.linear_drag``
(N s/m), ``v_max`` the reference's peak speed over the run and ``m_min`` the lightest drone. Wind
(``truth.wind``), downwash and rotor faults are not in it: a scenario with them names its own
``controller.smc.bound``.
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.reference.base import Reference
from ppfc_mj.scenario import Scenario

__all__ = ["disturbance_bound"]


def disturbance_bound(s: Scenario, ref: Reference, mass: np.ndarray) -> list[float]:
    """``D`` per axis (m/s^2) of the scenario ``s`` (module docstring)."""
    amplitude = np.zeros(3)
    for sine in s.truth.force:
        amplitude += np.abs(np.asarray(sine.amplitude, dtype=float))
    t = np.linspace(0.0, s.duration, max(2, int(s.duration * 100) + 1))
    speed = float(np.linalg.norm(ref.path(t)[1], axis=1).max())
    drag = abs(float(s.truth.linear_drag)) * speed
    return [float(v) for v in (amplitude + drag) / float(np.min(mass))]
