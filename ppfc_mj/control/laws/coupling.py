"""Graph coupling in sparse form, for the compiled step.

The readable controller multiplies by the dense ``H = Lap + B`` and ``H^-1``. The compiled step
uses two sparse algorithms instead, which give the same numbers up to rounding (tested against
the dense products): ``E = H X_tilde`` with ``H`` in CSR form, and ``H^-1 b`` as a forward and
back substitution with the LU factors of ``H`` (no pivoting; ``H`` is a nonsingular M-matrix,
whose LU factors exist with positive pivots). For the graphs of formations (chains, nearest
neighbours) the factors stay sparse, so the cost grows with the number of edges, not ``n^2``.
"""

from __future__ import annotations

import numpy as np

from ppfc_mj.lawkit import compiled_part

__all__ = ["csr", "lu_factors", "csr_matvec3", "lu_solve3"]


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
