"""Small compiled kernels shared by the step functions (numba).

Each kernel computes every row on its own, in the same order whatever the batch size, so a run
gives the same bits alone or in a batch (no BLAS, whose kernels and summation orders change
with the batch size; no ``fastmath``).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["row_matmul"]


@numba.njit(cache=True, nogil=True)
def _row_matmul(x: np.ndarray, m: np.ndarray) -> np.ndarray:
    b, n = x.shape
    p = m.shape[0]
    out = np.empty((b, p))
    for r in range(b):
        for i in range(p):
            acc = 0.0
            for j in range(n):
                acc += x[r, j] * m[i, j]
            out[r, i] = acc
    return out


def row_matmul(x: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``x @ m.T`` for ``x`` (B, n) and ``m`` (p, n), each row summed in order ``j = 0..n-1``."""
    return _row_matmul(
        np.ascontiguousarray(x, dtype=np.float64), np.ascontiguousarray(m, dtype=np.float64)
    )
