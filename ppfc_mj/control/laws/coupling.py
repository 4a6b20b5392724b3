"""The graph coupling of every controller: the formation error and the way back to each drone.

``controller.coupling`` (:class:`FormationCoupling`, used by every built-in controller):

- ``inverse`` (the paper): ``E = H X_tilde`` and ``E_dot = H X_tilde_dot`` over every drone's
  current state, and ``X_tilde_ddot = H^-1 E_ddot``;
- ``distributed``: drone ``i`` uses only its own state and what it received of its neighbours
  (``received_i = sum_j h_ij m_ij``, ``m_j = [X_tilde_j, X_tilde_dot_j, a_j]``, over the channel
  of :mod:`ppfc_mj.world.comm`): ``E_i = h_ii X_tilde_i + sum_j h_ij X_tilde_j`` (likewise
  ``E_dot_i``) and ``X_tilde_ddot_i = (E_ddot_i - sum_j h_ij a_j) / h_ii``, ``a_j`` the
  neighbour's coupled acceleration of its previous step (a Jacobi iteration towards ``H^-1``).
  With a perfect channel ``E`` is ``H X_tilde`` to rounding.

The readable controller multiplies by the dense ``H`` and ``H^-1``; the distributed formulas are
the laws :func:`own_error` and :func:`distributed_accel`, which the compiled step calls too
(:func:`distributed_errors3`, :func:`distributed_couple3`). For the inverse coupling the compiled
step uses two sparse algorithms instead, which give the same numbers up to rounding (tested
against the dense products): ``E = H X_tilde`` with ``H`` in CSR form, and ``H^-1 b`` as a
forward and back substitution with the LU factors of ``H`` (no pivoting; ``H`` is a nonsingular
M-matrix, whose LU factors exist with positive pivots). For the graphs of formations (chains,
nearest neighbours) the factors stay sparse, so the cost grows with the number of edges, not
``n^2``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ppfc_mj.lawkit import compiled_part, law

__all__ = [
    "FormationCoupling",
    "own_error",
    "distributed_accel",
    "distributed_errors3",
    "distributed_couple3",
    "csr",
    "lu_factors",
    "csr_matvec3",
    "lu_solve3",
    "SparseCoupling",
]

COUPLINGS = ("inverse", "distributed")


@law
def own_error(h_ii, own, received):
    """Drone ``i``'s formation error (or its rate) from its own tracking error and the sum it
    received: ``h_ii X_tilde_i + sum_j h_ij X_tilde_j``."""
    return h_ii * own + received


@law
def distributed_accel(e_ddot, received_accel, h_ii):
    """``X_tilde_ddot_i = (E_ddot_i - sum_j h_ij a_j) / h_ii``: the drone's own acceleration
    from its demand and its neighbours' last accelerations."""
    return (e_ddot - received_accel) / h_ii


class FormationCoupling:
    """``E``, ``E_dot`` and ``X_tilde_ddot`` for ``controller.coupling`` (module docstring).

    Args:
        h: ``H = Lap + B`` ``(n, n)``; h_inv: ``H^-1``.
        coupling: ``"inverse"`` or ``"distributed"``.
    """

    def __init__(self, h: np.ndarray, h_inv: np.ndarray, coupling: str) -> None:
        if coupling not in COUPLINGS:
            raise ValueError(f"coupling must be one of {COUPLINGS}, got {coupling!r}")
        self.h, self.h_inv = h, h_inv
        self.diag = np.diag(h)[:, None].copy()  # h_ii, (n, 1)
        self.distributed = coupling == "distributed"

    def _received(self, received: np.ndarray | None) -> np.ndarray:
        if received is None:
            raise ValueError(
                "distributed coupling needs what each drone received (Measurement.received, "
                "(n, 9)): the closed loop gives it; outside it use ppfc_mj.world.comm.Channel"
            )
        return received

    def errors(
        self, x_tilde: np.ndarray, x_tilde_dot: np.ndarray, received: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``E``, ``E_dot`` ``(n, 3)`` from the tracking errors ``X - X_d`` and their rates."""
        if not self.distributed:
            return self.h @ x_tilde, self.h @ x_tilde_dot
        r = self._received(received)
        return own_error(self.diag, x_tilde, r[:, 0:3]), own_error(
            self.diag, x_tilde_dot, r[:, 3:6]
        )

    def accel(self, e_ddot: np.ndarray, received: np.ndarray | None) -> np.ndarray:
        """``X_tilde_ddot`` ``(n, 3)`` of the demand ``E_ddot``."""
        if not self.distributed:
            return self.h_inv @ e_ddot
        return distributed_accel(e_ddot, self._received(received)[:, 6:9], self.diag)


@compiled_part
def distributed_errors3(diag, x_tilde, x_tilde_dot, received, err, err_dot):
    """:meth:`FormationCoupling.errors`, distributed, drone by drone: ``err``, ``err_dot``."""
    for i in range(err.shape[0]):
        for k in range(3):
            err[i, k] = own_error(diag[i], x_tilde[i, k], received[i, k])
            err_dot[i, k] = own_error(diag[i], x_tilde_dot[i, k], received[i, 3 + k])


@compiled_part
def distributed_couple3(diag, e_ddot, received, out):
    """:meth:`FormationCoupling.accel`, distributed, drone by drone, into ``out``."""
    for i in range(out.shape[0]):
        for k in range(3):
            out[i, k] = distributed_accel(e_ddot[i, k], received[i, 6 + k], diag[i])


def csr(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(ptr, idx, val)`` of the nonzero entries of a dense matrix, row by row."""
    rows, cols = np.nonzero(a)
    ptr = np.zeros(a.shape[0] + 1, dtype=np.int64)
    np.add.at(ptr, rows + 1, 1)
    return np.cumsum(ptr), cols.astype(np.int64), a[rows, cols].astype(float)


def lu_factors(h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Doolittle LU without pivoting: unit lower ``L`` (returned without its diagonal) and ``U``.

    Raises:
        ValueError: a pivot that is not positive (``h`` is then not a nonsingular M-matrix).
    """
    a = np.array(h, dtype=float)
    n = a.shape[0]
    for k in range(n):
        if not a[k, k] > 0:
            raise ValueError(f"LU without pivoting: pivot {k} is {a[k, k]}")
        if k + 1 < n:
            a[k + 1 :, k] /= a[k, k]
            a[k + 1 :, k + 1 :] -= np.outer(a[k + 1 :, k], a[k, k + 1 :])
    return np.tril(a, -1), np.triu(a)


@dataclass(frozen=True)
class SparseCoupling:
    """``H`` and its LU factors in CSR form, and the diagonal the compiled coupling divides by,
    as a compiled controller's buffers hold them (fields ``H_VAL``, ``L_VAL``, ``U_VAL``,
    ``DIAG`` and ``H_PTR``, ``H_IDX``, ``L_PTR``, ... of its float and int field enums).

    Attributes:
        csr: ``{"h": H, "l": L without its diagonal, "u": U without its diagonal}``, each
            ``(ptr, idx, val)``.
        diag: ``h_ii`` for the distributed coupling, ``U_ii`` for the LU solve of ``H^-1``.
    """

    csr: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
    diag: np.ndarray

    @classmethod
    def of(cls, h: np.ndarray, distributed: bool) -> SparseCoupling:
        lower, upper = lu_factors(h)
        sparse = {"h": csr(h), "l": csr(lower), "u": csr(np.triu(upper, 1))}
        return cls(sparse, np.diag(h) if distributed else np.diag(upper))

    def _fields(self, floats: Any, ints: Any) -> dict[str, tuple[Any, Any, Any]]:
        return {
            "h": (ints.H_PTR, ints.H_IDX, floats.H_VAL),
            "l": (ints.L_PTR, ints.L_IDX, floats.L_VAL),
            "u": (ints.U_PTR, ints.U_IDX, floats.U_VAL),
        }

    def shapes(self, floats: Any, ints: Any) -> tuple[dict[Any, tuple[int]], dict[Any, tuple[int]]]:
        """The float and int field shapes of the coupling's buffers."""
        n = self.diag.shape[0]
        float_shapes, int_shapes = {floats.DIAG: (n,)}, {}
        for name, (ptr_f, idx_f, val_f) in self._fields(floats, ints).items():
            nnz = len(self.csr[name][1])
            float_shapes[val_f] = (nnz,)
            int_shapes[ptr_f], int_shapes[idx_f] = (n + 1,), (nnz,)
        return float_shapes, int_shapes

    def fill(self, b: Any, floats: Any, ints: Any) -> None:
        """Write the coupling into the buffers ``b`` (a ``jitkit.Layout``)."""
        for name, (ptr_f, idx_f, val_f) in self._fields(floats, ints).items():
            ptr, idx, val = self.csr[name]
            b.iv(ptr_f)[:], b.iv(idx_f)[:], b.fv(val_f)[:] = ptr, idx, val
        b.fv(floats.DIAG)[:] = self.diag


@compiled_part
def csr_matvec3(ptr, idx, val, x, out):
    """``out = A @ x`` for a sparse ``A`` (CSR) and ``x`` of shape ``(n, 3)``."""
    for i in range(out.shape[0]):
        a0 = a1 = a2 = 0.0
        for q in range(ptr[i], ptr[i + 1]):
            j, v = idx[q], val[q]
            a0 += v * x[j, 0]
            a1 += v * x[j, 1]
            a2 += v * x[j, 2]
        out[i, 0], out[i, 1], out[i, 2] = a0, a1, a2


@compiled_part
def lu_solve3(l_ptr, l_idx, l_val, u_ptr, u_idx, u_val, diag, b, y, out):
    """``out = H^-1 b`` from ``H = L U`` (unit lower ``L`` and strictly upper ``U`` in CSR,
    ``diag`` the diagonal of ``U``): forward then back substitution, ``(n, 3)`` columns."""
    n = b.shape[0]
    for i in range(n):  # the three columns side by side: three independent chains of sums
        a0, a1, a2 = b[i, 0], b[i, 1], b[i, 2]
        for q in range(l_ptr[i], l_ptr[i + 1]):
            j, v = l_idx[q], l_val[q]
            a0 -= v * y[j, 0]
            a1 -= v * y[j, 1]
            a2 -= v * y[j, 2]
        y[i, 0], y[i, 1], y[i, 2] = a0, a1, a2
    for i in range(n - 1, -1, -1):
        a0, a1, a2 = y[i, 0], y[i, 1], y[i, 2]
        for q in range(u_ptr[i], u_ptr[i + 1]):
            j, v = u_idx[q], u_val[q]
            a0 -= v * out[j, 0]
            a1 -= v * out[j, 1]
            a2 -= v * out[j, 2]
        out[i, 0], out[i, 1], out[i, 2] = a0 / diag[i], a1 / diag[i], a2 / diag[i]
