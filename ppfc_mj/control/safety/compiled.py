"""The safety filter in a controller's compiled step: the views of its fields and one call of
the law the numpy step calls (:func:`~ppfc_mj.control.laws.barrier.filter_drone`).

A compiled controller layout holds the fields :data:`~ppfc_mj.control.safety.SAFETY_FIELDS`
consecutively from ``SAFE_PAR`` (:meth:`SafetyFilter.shapes
<ppfc_mj.control.safety.SafetyFilter.shapes>`); its per-drone loop calls :func:`safe_change`
with the flyable thrust vector of drone ``i`` and re-limits the changed one.
"""

from __future__ import annotations

from ppfc_mj.control.laws.barrier import ROW, filter_drone
from ppfc_mj.jitkit import fv1, fv2
from ppfc_mj.lawkit import compiled_part

__all__ = ["safe_change", "filter_on"]


@compiled_part
def filter_on(cf, ci, base):
    """Whether the run has the filter (``SAFE_PAR``'s last entry)."""
    par = fv1(cf, ci, base)
    return par[par.shape[0] - 1] != 0.0


@compiled_part
def safe_change(i, ux, uy, uz, mass, min_uz, max_tan, pos, vel, cf, ci, base):
    """The filter's change ``(du_x, du_y, du_z)`` (N) of drone ``i``'s flyable thrust vector
    (``base``: the layout's ``SAFE_PAR`` field); its telemetry written."""
    tel = (fv2(cf, ci, base + 6, 1), fv2(cf, ci, base + 7, 1), fv2(cf, ci, base + 8, 1),
           fv2(cf, ci, base + 9, 1), fv2(cf, ci, base + 10, 1))  # fmt: skip
    return filter_drone(i, ux, uy, uz, mass, min_uz, max_tan, pos, vel, fv1(cf, ci, base),
                        fv2(cf, ci, base + 1, 2), fv2(cf, ci, base + 2, 6),
                        fv2(cf, ci, base + 3, ROW), fv1(cf, ci, base + 4),
                        fv1(cf, ci, base + 5), tel)  # fmt: skip
