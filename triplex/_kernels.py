"""Small compiled kernels shared by the step functions (numba).

Each kernel computes every row on its own, in the same order whatever the batch size, so a run
gives the same bits alone or in a batch (no BLAS, whose kernels and summation orders change
with the batch size; no ``fastmath``).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np
from llvmlite import ir  # type: ignore[import-untyped]
from numba.core import cgutils, types
from numba.extending import intrinsic

__all__ = ["cabs", "cdiv", "cmul", "fma", "row_matmul"]


@intrinsic
def _fma(typingctx: object, a: object, b: object, c: object) -> object:  # pragma: no cover
    """``a * b + c`` rounded once (``llvm.fma.f64``), in compiled code only: what numpy's SIMD
    loops and OpenBLAS compute on this machine (x86-64-v3) where a kernel must give their
    bits."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context: object, builder: object, signature: object, args: object) -> object:
        d = ir.DoubleType()
        fn = cgutils.get_or_insert_function(  # type: ignore[no-untyped-call]
            builder.module,  # type: ignore[attr-defined]
            ir.FunctionType(d, [d, d, d]),
            "llvm.fma.f64",
        )
        return builder.call(fn, args)  # type: ignore[attr-defined]

    return sig, codegen


fma: Callable[[float, float, float], float] = _fma  # type: ignore[assignment]


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def cmul(ar: float, ai: float, br: float, bi: float) -> tuple[float, float]:
    """numpy's complex ``a * b`` (its SIMD loop, fused): ``(ar br - ai bi, ar bi + ai br)`` with
    the products ``ar br`` and ``ar bi`` fused into the sums. A real operand is ``(x, 0.0)``, as
    numpy casts it."""
    return fma(ar, br, -(ai * bi)), fma(ar, bi, ai * br)


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def cdiv(ar: float, ai: float, br: float, bi: float) -> tuple[float, float]:
    """numpy's complex ``a / b`` (Smith's method, multiplying by the reciprocal)."""
    abs_r = abs(br)
    abs_i = abs(bi)
    if abs_r >= abs_i:
        if abs_r == 0.0 and abs_i == 0.0:
            return ar / abs_r, ai / abs_r
        rat = bi / br
        scl = 1.0 / (br + bi * rat)
        return (ar + ai * rat) * scl, (ai - ar * rat) * scl
    rat = br / bi
    scl = 1.0 / (bi + br * rat)
    return (ar * rat + ai) * scl, (ai * rat - ar) * scl


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def cabs(re: float, im: float) -> float:
    """numpy's ``abs`` of a complex (its SIMD loop): ``larger * sqrt(ratio^2 + 1)`` fused, with
    infinity before NaN."""
    re = abs(re)
    im = abs(im)
    if math.isinf(re) or math.isinf(im):
        return math.inf
    if math.isnan(re) or math.isnan(im):
        return math.nan
    larger = max(re, im)
    smaller = min(re, im)
    ratio = 0.0 if larger == 0.0 else smaller / larger
    return math.sqrt(fma(ratio, ratio, 1.0)) * larger


@numba.njit(cache=True, nogil=True, inline="always")
def _row(x: np.ndarray, m: np.ndarray, out: np.ndarray, r: int) -> None:
    for i in range(m.shape[0]):
        acc = 0.0
        for j in range(m.shape[1]):
            acc += x[r, j] * m[i, j]
        out[r, i] = acc


@numba.njit(cache=True, nogil=True)
def _row_matmul(x: np.ndarray, m: np.ndarray) -> np.ndarray:
    out = np.empty((x.shape[0], m.shape[0]))
    for r in range(x.shape[0]):
        _row(x, m, out, r)
    return out


@numba.njit(cache=True, nogil=True, parallel=True)
def _row_matmul_par(x: np.ndarray, m: np.ndarray) -> np.ndarray:
    out = np.empty((x.shape[0], m.shape[0]))
    for r in numba.prange(x.shape[0]):
        _row(x, m, out, r)
    return out


PARALLEL_WORK = 1 << 16
"""Multiply-adds above which a kernel runs on every core (below, the thread launch costs more
than it saves); either way each row is computed by the same code."""


def row_matmul(x: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``x @ m.T`` for ``x`` (B, n) and ``m`` (p, n), each row summed in order ``j = 0..n-1``."""
    xa = np.ascontiguousarray(x, dtype=np.float64)
    ma = np.ascontiguousarray(m, dtype=np.float64)
    big = xa.shape[0] * ma.size > PARALLEL_WORK
    return (_row_matmul_par if big else _row_matmul)(xa, ma)


@numba.njit(cache=True, nogil=True)
def controller_rows(
    lo: int,
    hi: int,
    state: np.ndarray,  # (R, ns) in: x; out (new): A x + b delta
    delta: np.ndarray,  # (R,)
    gains: np.ndarray,  # (R, n, 2)
    cy: np.ndarray,  # (n, 2, ns)
    dy: np.ndarray,  # (n, 2)
    cb: np.ndarray,  # (ns,)
    db: float,
    a: np.ndarray,  # (ns, ns)
    b: np.ndarray,  # (ns,)
    new: np.ndarray,  # (R, ns) out (may not be ``state``)
    command: np.ndarray,  # (R,) out
) -> None:
    """One sample of :meth:`~triplex.loop.control.DiscreteController.step` for rows
    ``lo..hi-1``: ``y = Cy x + Dy delta``, the command ``cb x + db delta + sum(gains y)`` and
    the new state ``A x + b delta``, each sum in a fixed order (the one implementation: the
    frame kernel calls it on its chunk of runs)."""
    ns = state.shape[1]
    n = cy.shape[0]
    for r in range(lo, hi):
        d = delta[r]
        hdc = 0.0
        for i in range(n):
            for j in range(2):
                acc = 0.0
                for s in range(ns):
                    acc += state[r, s] * cy[i, j, s]
                hdc += gains[r, i, j] * (acc + d * dy[i, j])
        acc = 0.0
        for s in range(ns):
            acc += state[r, s] * cb[s]
        command[r] = acc + db * d + hdc
        for i in range(ns):
            acc = 0.0
            for s in range(ns):
                acc += state[r, s] * a[i, s]
            new[r, i] = acc + d * b[i]


@numba.njit(cache=True, nogil=True)
def controller_step(
    state: np.ndarray,  # (R, ns)
    delta: np.ndarray,  # (R,)
    gains: np.ndarray,  # (R, n, 2)
    cy: np.ndarray,  # (n, 2, ns)
    dy: np.ndarray,  # (n, 2)
    cb: np.ndarray,  # (ns,)
    db: float,
    a: np.ndarray,  # (ns, ns)
    b: np.ndarray,  # (ns,)
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`controller_rows` on every row, into new arrays ``(new state, command)``."""
    rows, ns = state.shape
    new = np.empty((rows, ns))
    command = np.empty(rows)
    controller_rows(0, rows, state, delta, gains, cy, dy, cb, db, a, b, new, command)
    return new, command
