"""Compiled steps of :mod:`triplex.loop.identification` (numba): the demodulator's update and
estimate and the identifier's update (:meth:`OnlineIdentifier.update`), row by row, the state
arrays updated in place.

Every floating-point operation is the one numpy did on the same numbers, in the same order:
numpy's complex multiply and ``abs`` are its SIMD loops, fused (:func:`triplex._kernels.cmul`,
:func:`~triplex._kernels.cabs`), the matrix product with the inverse Gram matrix is OpenBLAS's
(a fused sum in index order), ``einsum`` sums in index order (the window's sums) or, over the
``p <= 7`` coefficients of the misfit, in two lanes (:func:`_lane_dot`). So a row gives exactly
the bits of the numpy expressions these steps replace (``tests/test_identification_step.py``
runs both on random streams), alone or in any batch.

The Gram matrix of the fit and its inverse depend only on the sample index ``k`` (common to
every row, not periodic in their bits): :class:`~triplex.loop.identification.GinvTable`
computes them ahead with numpy (the bits the demodulator computed per sample), and the steps
read row ``k`` of that table.

:func:`identification_step` ``(lo, hi, k, state, params, tables, inputs, outputs)`` advances
rows ``lo .. hi - 1`` by one sample ``k``, completely: demodulation, the steady-window and the
caller's gates, the adaptation at an update (:func:`update_due`), the saturation. ``R`` rows,
``n <= 3`` harmonics, ``N`` the window, ``p = 2 n + 1`` the fit's coefficients, offset first,
``T`` the table's samples; every array C-contiguous:

- ``lo``, ``hi`` int: the rows ``lo .. hi - 1`` are processed;
- ``k`` int: the index of this sample since the reset (0 first; the next call ``k + 1``);
- ``state``, updated in place: ``(buf, sums, sq, start, g, ratio, hold)``: ``buf`` (R, N, 2)
  float64 the ring buffer of ``[F_t, Delta]``, ``sums`` (R, 2, p) float64 the window's data
  sums, ``sq`` (R, 2) float64 its sums of squares, ``start`` (R,) int64 the sample each row
  (re)started at, ``g`` (R, n) complex128 the gains ``K + j w C``, ``ratio`` (R, n) float64 the
  residual ratio, ``hold`` (R, n) int64 the converged count;
- ``params``: ``(dt, omegas, h, keep, mu, k_limits, c_limits, min_excitation, max_misfit,
  min_signal, converged_tol, converged_hold, update_every)``: ``dt`` float, ``omegas`` (n,)
  float64, ``h`` (n,) complex128 the secondary path model, ``keep`` float ``1 - leakage``,
  ``mu`` float, ``k_limits``, ``c_limits`` (n,) float64, ``min_excitation``, ``max_misfit``
  (inf: off), ``min_signal``, ``converged_tol`` float, ``converged_hold``, ``update_every``
  int;
- ``tables``: ``(ginv,)``: ``ginv`` (T, p, p) float64 the inverse Gram matrix after each sample
  (:attr:`GinvTable.inv`; row ``k`` read once ``k + 1 >= N``; ``k >= T`` there is an
  ``IndexError``);
- ``inputs``: ``(ft, delta, adapt, steady_only)``: ``ft``, ``delta`` (R,) float64, ``adapt``
  (R,) bool (all True: no hold), ``steady_only`` (R,) bool (all True: every row);
- ``outputs``, written for rows ``lo .. hi - 1``: ``(e, d, offsets, misfit_ratio, allowed,
  k_op, c_op, converged)``: ``e``, ``d`` (R, n) complex128 the phasors of ``F_t`` and ``Delta``
  (NaN until the row's window is full), ``offsets`` (R, 2) float64, ``misfit_ratio`` (R,)
  float64, ``allowed`` (R, n) bool, ``k_op``, ``c_op`` (R, n) float64 the gains after this
  sample, ``converged`` (R, n) bool.

The window is full (``ready``) at ``k + 1 >= N``; the gains updated at ``update_due(k, N,
update_every)``. :meth:`OnlineIdentifier._step_args` returns ``(k, state, params, tables)`` of
an identifier (its table covering the frames asked for); a frame kernel calls the step with
``k``, ``k + 1``, ... and then tells the identifier with :meth:`OnlineIdentifier._step_done`.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from triplex._kernels import cabs, cdiv, cmul, fma

__all__ = [
    "MAX_COEFFICIENTS",
    "demod_estimate",
    "demod_step",
    "identification_step",
    "update_due",
]

MAX_COEFFICIENTS = 7
"""Fit coefficients up to which :func:`_lane_dot` is numpy's ``einsum`` order (3 harmonics and
the offset); a larger fit keeps the numpy expressions."""


@numba.njit(cache=True, nogil=True)
def basis(k: int, dt: float, omegas: np.ndarray, offset: bool, out: np.ndarray) -> None:
    """The regressors ``[1, cos w_1 t, sin w_1 t, ...]`` at sample ``k`` into ``out`` (p,)."""
    j = 0
    if offset:
        out[0] = 1.0
        j = 1
    t = float(k) * dt
    for i in range(omegas.shape[0]):
        ph = t * omegas[i]
        out[j + 2 * i] = math.cos(ph)
        out[j + 2 * i + 1] = math.sin(ph)


@numba.njit(cache=True, nogil=True, inline="always")
def _lane_dot(x: np.ndarray, y: np.ndarray) -> float:
    """``einsum("...p,...p->...")`` of numpy's baseline loop for ``p <= 7``: two lanes, the even
    and the odd products, each summed in order, then added (and added to a zero output)."""
    l0 = 0.0
    l1 = 0.0
    q = 0
    p = x.shape[0]
    while q + 1 < p:
        l0 = l0 + x[q] * y[q]
        l1 = l1 + x[q + 1] * y[q + 1]
        q += 2
    if q < p:
        l0 = l0 + x[q] * y[q]
        l1 = l1 + 0.0
    return 0.0 + (l0 + l1)


@numba.njit(cache=True, nogil=True)
def _window_basis(k: int, n: int, dt: float, omegas: np.ndarray, offset: bool) -> np.ndarray:
    """Regressors (n, p) of the samples ``k - n + 1 .. k`` (the window at a re-sum)."""
    p = 2 * omegas.shape[0] + (1 if offset else 0)
    bw = np.empty((n, p))
    for j in range(n):
        basis(k - n + 1 + j, dt, omegas, offset, bw[j])
    return bw


@numba.njit(cache=True, nogil=True, inline="always")
def _add_sample(
    r: int, x: np.ndarray, k: int, b0: np.ndarray, b1: np.ndarray, bw: np.ndarray,
    buf: np.ndarray, sums: np.ndarray, sq: np.ndarray,
) -> None:  # fmt: skip
    """One sample ``x`` (C,) into row ``r``'s window (``b0``, ``b1`` the regressors of samples
    ``k`` and ``k - N``; ``bw`` the window's, used at a re-sum)."""
    n = buf.shape[1]
    nc = buf.shape[2]
    p = sums.shape[2]
    slot = k % n
    for c in range(nc):
        a = x[c]
        if k >= n:
            old = buf[r, slot, c]
            for q in range(p):
                sums[r, c, q] += a * b0[q] - old * b1[q]
            sq[r, c] += a * a - old * old
        else:
            for q in range(p):
                sums[r, c, q] += a * b0[q]
            sq[r, c] += a * a
        buf[r, slot, c] = a
    if slot == n - 1:
        # ring buffer full in index order: re-sum exactly (einsum: in order, from zero)
        for c in range(nc):
            for q in range(p):
                acc = 0.0
                for j in range(n):
                    acc += buf[r, j, c] * bw[j, q]
                sums[r, c, q] = acc
            acc = 0.0
            for j in range(n):
                acc += buf[r, j, c] * buf[r, j, c]
            sq[r, c] = acc


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _estimate_row(
    r: int, k_next: int, ginv: np.ndarray, offset: bool, sums: np.ndarray, sq: np.ndarray,
    start: np.ndarray, window: int, coef: np.ndarray, ro: int, phasors: np.ndarray,
    offsets: np.ndarray, misfit: np.ndarray,
) -> None:  # fmt: skip
    """Row ``r``'s fit after ``k_next`` samples (the window full) into row ``ro`` of
    ``phasors`` (., C, n), ``offsets`` (., C), ``misfit`` (., C): those of
    :meth:`HarmonicDemodulator.estimate`; ``coef`` (C, p) scratch."""
    nc = sums.shape[1]
    p = sums.shape[2]
    nh = phasors.shape[2]
    off = 1 if offset else 0
    fresh = k_next - start[r] < window
    for c in range(nc):
        for j in range(p):
            acc = 0.0
            for q in range(p):
                acc = fma(sums[r, c, q], ginv[q, j], acc)
            coef[c, j] = acc
        if fresh:
            for i in range(nh):
                phasors[ro, c, i] = complex(math.nan, 0.0)
            offsets[ro, c] = math.nan
            misfit[ro, c] = math.nan
            continue
        for i in range(nh):
            a = coef[c, off + 2 * i]
            b = coef[c, off + 2 * i + 1]
            jr, ji = cmul(0.0, 1.0, b, 0.0)  # 1j * b
            phasors[ro, c, i] = complex(a - jr, 0.0 - ji)
        offsets[ro, c] = coef[c, 0] if offset else 0.0
        left = sq[r, c] - _lane_dot(coef[c], sums[r, c])
        if not (math.isnan(left) or left >= 0.0):
            left = 0.0
        misfit[ro, c] = math.sqrt(left / window)


@numba.njit(cache=True, nogil=True)
def demod_step(
    lo: int, hi: int, buf: np.ndarray, sums: np.ndarray, sq: np.ndarray, k: int, dt: float,
    omegas: np.ndarray, offset: bool, x: np.ndarray,
) -> None:  # fmt: skip
    """:meth:`HarmonicDemodulator.update`'s row work: sample ``k`` of ``x`` (R, C) into the
    windows ``buf`` (R, N, C), ``sums`` (R, C, p), ``sq`` (R, C) of rows ``lo .. hi - 1``."""
    n = buf.shape[1]
    p = sums.shape[2]
    b0 = np.empty(p)
    b1 = np.empty(p)
    basis(k, dt, omegas, offset, b0)
    basis(k - n, dt, omegas, offset, b1)
    bw = _window_basis(k, n, dt, omegas, offset) if k % n == n - 1 else np.empty((0, p))
    for r in range(lo, hi):
        _add_sample(r, x[r], k, b0, b1, bw, buf, sums, sq)


@numba.njit(cache=True, nogil=True)
def demod_estimate(
    lo: int, hi: int, sums: np.ndarray, sq: np.ndarray, start: np.ndarray, k_next: int,
    window: int, ginv: np.ndarray, offset: bool, phasors: np.ndarray, offsets: np.ndarray,
    misfit: np.ndarray,
) -> None:  # fmt: skip
    """:meth:`HarmonicDemodulator.estimate` for rows ``lo .. hi - 1`` (the window full):
    ``phasors`` (R, C, n) complex128, ``offsets``, ``misfit`` (R, C) float64."""
    coef = np.empty((sums.shape[1], sums.shape[2]))
    for r in range(lo, hi):
        _estimate_row(
            r, k_next, ginv, offset, sums, sq, start, window, coef, r, phasors, offsets, misfit
        )


@numba.njit(cache=True, nogil=True, inline="always")
def _clip(x: float, lo: float, hi: float) -> float:
    """``np.clip`` of one value (NaN stays NaN)."""
    if math.isnan(x):
        return x
    y = x if x > lo else lo
    return y if y < hi else hi


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _saturate(g: complex, w: float, k_lim: float, c_lim: float) -> complex:
    """``K + j w C`` with ``K``, ``C`` clipped to their limits (:meth:`OnlineIdentifier._saturate`:
    ``k + 1j * (c * w)`` as numpy computes it)."""
    kk = _clip(g.real, -k_lim, k_lim)
    cc = _clip(g.imag / w, -c_lim, c_lim)
    jr, ji = cmul(0.0, 1.0, cc * w, 0.0)
    return complex(kk + jr, 0.0 + ji)


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _adapt_row(
    r: int, e: np.ndarray, d: np.ndarray, allowed: np.ndarray, g: np.ndarray,
    ratio: np.ndarray, hold: np.ndarray, omegas: np.ndarray, h: np.ndarray, keep: float,
    mu: float, k_limits: np.ndarray, c_limits: np.ndarray, min_excitation: float,
    converged_tol: float,
) -> None:  # fmt: skip
    """:meth:`OnlineIdentifier._adapt` for row ``r``: the normalised LMS step of every active
    branch, ``g <- (1 - leakage) g - mu E conj(Hm D) / |Hm D|^2``, then the saturation of every
    branch."""
    for i in range(e.shape[1]):
        er, ei = e[r, i].real, e[r, i].imag
        dr, di = d[r, i].real, d[r, i].imag
        yr, yi = cmul(h[i].real, h[i].imag, dr, di)  # the force one unit of gain adds
        ay = cabs(yr, yi)
        power = ay * ay
        active = cabs(dr, di) > min_excitation and power > 0.0 and allowed[r, i]
        # residual ratio |E| / |E - Hm g D|: the relative gain error if the model is exact
        gr, gi = g[r, i].real, g[r, i].imag
        pr, pi = cmul(yr, yi, gr, gi)
        uncontrolled = cabs(er - pr, ei - pi)
        rt = cabs(er, ei) / uncontrolled if uncontrolled > 0.0 else math.inf
        ratio[r, i] = rt if active else math.nan
        hold[r, i] = hold[r, i] + 1 if active and rt <= converged_tol else 0
        if active:
            nr, ni = cmul(er, ei, yr, -yi)
            sr, si = cdiv(nr, ni, power, 0.0)
            lr, li = cmul(keep, 0.0, gr, gi)
            mr, mi = cmul(mu, 0.0, sr, si)
            gr, gi = lr - mr, li - mi
        g[r, i] = _saturate(complex(gr, gi), omegas[i], k_limits[i], c_limits[i])


@numba.njit(cache=True, nogil=True)
def update_due(k: int, window: int, update_every: int) -> bool:
    """Whether the gains update at sample ``k`` (0 first since the reset): the window is full
    (``k + 1 >= window``) and ``update_every`` samples have passed since the last update, the
    first one at ``k + 1 = max(window, update_every)``. A function of ``k`` alone (a partial
    reset does not move it), common to every row."""
    first = max(window, update_every)
    return k + 1 >= first and (k + 1 - first) % update_every == 0


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _phasors_row(
    r: int, k: int, ready: bool, ginv: np.ndarray, ft: np.ndarray, delta: np.ndarray,
    b0: np.ndarray, b1: np.ndarray, bw: np.ndarray, buf: np.ndarray, sums: np.ndarray,
    sq: np.ndarray, start: np.ndarray, x: np.ndarray, coef: np.ndarray, ph: np.ndarray,
    off: np.ndarray, mis: np.ndarray, e: np.ndarray, d: np.ndarray, offsets: np.ndarray,
    misfit_ratio: np.ndarray,
) -> None:  # fmt: skip
    """Row ``r``'s sample ``k`` into its window and its fit (NaN until ``ready``): ``e``,
    ``d``, ``offsets``, ``misfit_ratio`` (the ``Delta`` misfit over its largest harmonic);
    ``mis`` (1, 2) keeps the misfits, ``x``, ``coef``, ``ph``, ``off`` are scratch."""
    n = buf.shape[1]
    nh = e.shape[1]
    x[0] = ft[r]
    x[1] = delta[r]
    _add_sample(r, x, k, b0, b1, bw, buf, sums, sq)
    if ready:
        _estimate_row(r, k + 1, ginv, True, sums, sq, start, n, coef, 0, ph, off, mis)
    else:
        for c in range(2):
            for i in range(nh):
                ph[0, c, i] = complex(math.nan, 0.0)
            off[0, c] = math.nan
            mis[0, c] = math.nan
    offsets[r, 0] = off[0, 0]
    offsets[r, 1] = off[0, 1]
    largest = math.nan
    for i in range(nh):
        e[r, i] = ph[0, 0, i]
        d[r, i] = ph[0, 1, i]
        v = cabs(d[r, i].real, d[r, i].imag)
        if i == 0 or (not math.isnan(largest) and (math.isnan(v) or v > largest)):
            largest = v  # np.max: NaN wins
    misfit_ratio[r] = mis[0, 1] / largest


@numba.njit(cache=True, nogil=True, error_model="numpy")
def identification_step(
    lo: int, hi: int, k: int, state: tuple[Any, ...], params: tuple[Any, ...],
    tables: tuple[Any, ...], inputs: tuple[Any, ...], outputs: tuple[Any, ...],
) -> None:  # fmt: skip
    """One sample ``k`` of :meth:`OnlineIdentifier.update` for rows ``lo .. hi - 1`` (arguments
    in the module docstring): demodulate, gate (``max_misfit``, ``min_signal``, the caller's
    ``adapt``) at an update (:func:`update_due`), adapt the gains of the active branches and
    saturate them. An ``IndexError`` if ``k`` is beyond the table of inverse Gram matrices."""
    buf, sums, sq, start, g, ratio, hold = state
    (dt, omegas, h, keep, mu, k_limits, c_limits, min_excitation, max_misfit, min_signal,
     converged_tol, converged_hold, update_every) = params  # fmt: skip
    ginvs = tables[0]
    ft, delta, adapt, steady_only = inputs
    e, d, offsets, misfit_ratio, allowed, k_op, c_op, converged = outputs
    n = buf.shape[1]
    p = sums.shape[2]
    nh = omegas.shape[0]
    ready = k + 1 >= n
    if ready and not 0 <= k < ginvs.shape[0]:
        raise IndexError("identification_step: sample k beyond the inverse Gram table")
    ginv = ginvs[k] if ready else ginvs[0]  # row 0: never read before the window is full
    updated = update_due(k, n, update_every)
    b0 = np.empty(p)
    b1 = np.empty(p)
    basis(k, dt, omegas, True, b0)
    basis(k - n, dt, omegas, True, b1)
    bw = _window_basis(k, n, dt, omegas, True) if k % n == n - 1 else np.empty((0, p))
    x = np.empty(2)
    coef = np.empty((2, p))
    ph = np.empty((1, 2, nh), dtype=np.complex128)
    off = np.empty((1, 2))
    mis = np.empty((1, 2))
    steady_on = math.isfinite(max_misfit)
    for r in range(lo, hi):
        _phasors_row(
            r, k, ready, ginv, ft, delta, b0, b1, bw, buf, sums, sq, start, x, coef, ph, off,
            mis, e, d, offsets, misfit_ratio,
        )  # fmt: skip
        for i in range(nh):
            gate = False
            if updated:
                gate = adapt[r]
                if steady_on:
                    st = misfit_ratio[r] <= max_misfit  # NaN: not steady
                    if min_signal > 0.0:
                        st = st and cabs(d[r, i].real, d[r, i].imag) >= min_signal * mis[0, 1]
                    gate = gate and (st or not steady_only[r])
            allowed[r, i] = gate
        if updated:
            _adapt_row(
                r, e, d, allowed, g, ratio, hold, omegas, h, keep, mu, k_limits, c_limits,
                min_excitation, converged_tol,
            )  # fmt: skip
        for i in range(nh):
            k_op[r, i] = g[r, i].real
            c_op[r, i] = g[r, i].imag / omegas[i]
            converged[r, i] = hold[r, i] >= converged_hold
