"""Compiled steps of :class:`~triplex.sensors.analytical.AnalyticalSensor` (numba): the
analytical sensor's filters, row by row.

Each product is summed in index order, one row at a time (no BLAS): numpy handed these small
products to OpenBLAS, which picks a matrix-vector kernel for one run and a matrix-matrix one for
a batch, with their own summation orders and fused multiply-adds by CPU, so a run's residual
differed in its last bits alone and in a batch, and from one CPU to another (plane 1's step,
:mod:`triplex.sensors._plane1_kernels`, found it). Here every row gives the same bits in any
batch and on any CPU.

Per run ``r`` (state in place; ``(A, b, c, d)`` the discrete systems of
:meth:`~triplex.sensors.analytical.AnalyticalModel.matrices`):

- ``_estimate_row``: the command filter ``x_c <- A_c x_c + b_c u``, then ``B Delta_hat = c_f .
  x_f + d_f f - c_c . x_c``, then the force filter ``x_f <- A_f x_f + b_f f``;
- ``_filtered_row``: per sensor ``s``, ``B y_s = c . x_s + d y_s``, then ``x_s <- A x_s + b
  y_s``.

``residual_rows(lo, hi, xy (B, 3, n) , xf (B, nf), xc (B, nc), a, b, c, d, af, bf, cf, df,
ac, bc, cc, y (B, 3), f (B,), u (B,), out (B, 3))``: ``out = B y - B Delta_hat`` for rows
``lo..hi-1``; ``estimate_rows`` and ``filtered_rows`` are its two halves (the class's
:meth:`~triplex.sensors.analytical.AnalyticalSensor.estimate` and ``filtered``).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["estimate_rows", "filtered_rows", "residual_rows"]


@numba.njit(cache=True, nogil=True, inline="always")
def _advance(x: np.ndarray, a: np.ndarray, b: np.ndarray, v: float, tmp: np.ndarray) -> None:
    """``x <- A x + b v`` (in place; ``tmp`` scratch of x's length)."""
    n = x.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += x[j] * a[i, j]
        tmp[i] = acc + v * b[i]
    for i in range(n):
        x[i] = tmp[i]


@numba.njit(cache=True, nogil=True, inline="always")
def _dot(x: np.ndarray, c: np.ndarray) -> float:
    acc = 0.0
    for j in range(x.shape[0]):
        acc += x[j] * c[j]
    return acc


@numba.njit(cache=True, nogil=True, inline="always")
def _estimate_row(
    r: int, xf: np.ndarray, xc: np.ndarray, af: np.ndarray, bf: np.ndarray, cf: np.ndarray,
    df: float, ac: np.ndarray, bc: np.ndarray, cc: np.ndarray, f: float, u: float,
    tf: np.ndarray, tc: np.ndarray,
) -> float:  # fmt: skip
    _advance(xc[r], ac, bc, u, tc)
    est = _dot(xf[r], cf) + df * f - _dot(xc[r], cc)
    _advance(xf[r], af, bf, f, tf)
    return est


@numba.njit(cache=True, nogil=True, inline="always")
def _filtered_row(
    r: int, s: int, xy: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray, d: float,
    y: float, ty: np.ndarray,
) -> float:  # fmt: skip
    x = xy[r, s]
    out = _dot(x, c) + d * y
    _advance(x, a, b, y, ty)
    return out


@numba.njit(cache=True, nogil=True)
def estimate_rows(
    lo: int, hi: int, xf: np.ndarray, xc: np.ndarray, af: np.ndarray, bf: np.ndarray,
    cf: np.ndarray, df: float, ac: np.ndarray, bc: np.ndarray, cc: np.ndarray, f: np.ndarray,
    u: np.ndarray, out: np.ndarray,
) -> None:  # fmt: skip
    """``B Delta_hat`` (B,) of rows ``lo..hi-1`` into ``out``; advances the force and command
    filters."""
    tf, tc = np.empty(xf.shape[1]), np.empty(xc.shape[1])
    for r in range(lo, hi):
        out[r] = _estimate_row(r, xf, xc, af, bf, cf, df, ac, bc, cc, f[r], u[r], tf, tc)


@numba.njit(cache=True, nogil=True)
def filtered_rows(
    lo: int, hi: int, xy: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray, d: float,
    y: np.ndarray, out: np.ndarray,
) -> None:  # fmt: skip
    """``B y`` (B, 3) of rows ``lo..hi-1`` into ``out``; advances the readings' filters."""
    ty = np.empty(xy.shape[2])
    for r in range(lo, hi):
        for s in range(3):
            out[r, s] = _filtered_row(r, s, xy, a, b, c, d, y[r, s], ty)


@numba.njit(cache=True, nogil=True)
def residual_rows(
    lo: int, hi: int, xy: np.ndarray, xf: np.ndarray, xc: np.ndarray, a: np.ndarray,
    b: np.ndarray, c: np.ndarray, d: float, af: np.ndarray, bf: np.ndarray, cf: np.ndarray,
    df: float, ac: np.ndarray, bc: np.ndarray, cc: np.ndarray, y: np.ndarray, f: np.ndarray,
    u: np.ndarray, out: np.ndarray,
) -> None:  # fmt: skip
    """``B y_s - B Delta_hat`` (B, 3) of rows ``lo..hi-1`` into ``out`` (the estimate first,
    as :meth:`~triplex.sensors.analytical.AnalyticalSensor.update`)."""
    tf, tc, ty = np.empty(xf.shape[1]), np.empty(xc.shape[1]), np.empty(xy.shape[2])
    for r in range(lo, hi):
        est = _estimate_row(r, xf, xc, af, bf, cf, df, ac, bc, cc, f[r], u[r], tf, tc)
        for s in range(3):
            out[r, s] = _filtered_row(r, s, xy, a, b, c, d, y[r, s], ty) - est
