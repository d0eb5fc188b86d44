"""Compiled kernels of the GLR tests (numba): one step of :class:`~triplex.sensors.glrt.GLRDetector`
and :class:`~triplex.sensors.glrt.VarianceGLRDetector` for a batch of rows.

These are the only implementation of the two tests' window arithmetic: the detector classes,
the sensor monitor and the system all call them, so a run gives the same bits alone or in a
batch (every row is computed on its own, in the same order, whatever the batch size; no
``fastmath``, so no reassociation).

Window layout (a ring, as before compilation): the candidate jump time ``theta`` lives in slot
``theta % W``; the slot of the newest candidate is ``r = k % W``, and the age of slot ``s`` is
``(r - s) % W``. The per-age tables are stored **reversed** (index ``W - 1 - age``), so that in
each of the ring's two segments (slots ``0..r`` and ``r+1..W-1``) the table index increases with
the slot: every inner loop is unit-stride over candidates and vectorises. The mean test's sums
``d`` are stored component-major ``(rows, p, W)`` for the same reason.

Cost: the mean test needs ``p (p + 1) / 2`` products per candidate for ``l = d^T C^-1 d`` (the
symmetric form) and computes ``nu_hat = C^-1 d`` only for the winning candidate. The variance
test's logarithms are pruned exactly: ``n (lambda - 1 - ln lambda) <= (x - n)^2 / (x + n)`` for
``lambda = x / n >= 1`` (from ``ln y >= 2 (y - 1) / (y + 1)``, tight at ``lambda`` near 1 where
the statistics of a fault-free window are), so a candidate whose bound does not beat a value some
candidate has cannot win and needs no logarithm. That value is the best so far, or, from the
start of the loop, the exact statistic of the slot that won the step before (``hint``, kept per
row: a window's maximiser moves little from one step to the next): about 2.3 logarithms per
row-step in a fault-free run, 16-21 with the looser bound and no hint. The maximiser and the
statistic are those of the full evaluation whatever the hint (a stale or foreign hint costs
logarithms, never bits).
Ties go to the first slot, as ``numpy.argmax`` over slots.

Rows are split into chunks run in parallel (``prange``); each chunk allocates its scratch once.

The latch of eq. 11 (:func:`_latch_rows`: an alarm, its jump time, size and update latched until
a reset) is compiled too, row by row: :func:`latch_step` for the detector classes, and
inlined into the sensor monitor's step (:mod:`triplex.sensors._plane1_kernels`), which calls
the two row kernels through their inlined entry points :func:`_mean_rows_inline` and
:func:`_variance_rows_inline` (the same Python functions compiled into the caller: nothing is
added to this module's dispatchers when that step compiles, and one implementation serves
both).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["latch_step", "mean_glr_step", "variance_glr_step"]

_CHUNK = 64  # rows per parallel task
PARALLEL_ROWS = 2 * _CHUNK  # below this many rows one thread does it all (no launch cost)


@numba.njit(cache=True, inline="always")
def _axpy(y: np.ndarray, x: np.ndarray, a: float) -> None:
    for s in range(y.shape[0]):
        y[s] += x[s] * a


@numba.njit(cache=True, inline="always")
def _quad(q: np.ndarray, c: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
    for s in range(q.shape[0]):
        q[s] += c[s] * a[s] * b[s]


@numba.njit(cache=True, inline="always")
def _seg1(d: np.ndarray, g: np.ndarray, c: np.ndarray, q: np.ndarray, e: float) -> None:
    """p = 1, m = 1 over one ring segment: d += g e, q = c d^2."""
    for s in range(d.shape[0]):
        x = d[s] + g[s] * e
        d[s] = x
        q[s] = c[s] * x * x


@numba.njit(cache=True, inline="always")
def _seg5(
    dr: np.ndarray, g: np.ndarray, c: np.ndarray, q: np.ndarray, e: float, o: int, a: int, n: int
) -> None:
    """p = 5, m = 1 over one ring segment (slots ``o..o+n-1``, tables from ``a``), unrolled
    so that the loop over candidates vectorises: d += g e, q = d^T C^-1 d (packed upper
    triangle ``c``, off-diagonal terms doubled)."""
    d0, d1, d2, d3, d4 = (
        dr[0, o : o + n],
        dr[1, o : o + n],
        dr[2, o : o + n],
        dr[3, o : o + n],
        dr[4, o : o + n],
    )
    g0, g1, g2, g3, g4 = (
        g[0, a : a + n],
        g[1, a : a + n],
        g[2, a : a + n],
        g[3, a : a + n],
        g[4, a : a + n],
    )
    c00, c01, c02, c03, c04 = (
        c[0, a : a + n],
        c[1, a : a + n],
        c[2, a : a + n],
        c[3, a : a + n],
        c[4, a : a + n],
    )
    c11, c12, c13, c14 = c[5, a : a + n], c[6, a : a + n], c[7, a : a + n], c[8, a : a + n]
    c22, c23, c24 = c[9, a : a + n], c[10, a : a + n], c[11, a : a + n]
    c33, c34, c44 = c[12, a : a + n], c[13, a : a + n], c[14, a : a + n]
    # one array stored per loop: LLVM checks aliasing at run time and vectorises (q is a
    # fresh allocation, known not to alias the arguments)
    _axpy(d0, g0, e)
    _axpy(d1, g1, e)
    _axpy(d2, g2, e)
    _axpy(d3, g3, e)
    _axpy(d4, g4, e)
    qq = q[o : o + n]
    for s in range(n):
        x0, x1, x2, x3, x4 = d0[s], d1[s], d2[s], d3[s], d4[s]
        qq[s] = (
            x0 * (c00[s] * x0 + c01[s] * x1 + c02[s] * x2 + c03[s] * x3 + c04[s] * x4)
            + x1 * (c11[s] * x1 + c12[s] * x2 + c13[s] * x3 + c14[s] * x4)
            + x2 * (c22[s] * x2 + c23[s] * x3 + c24[s] * x4)
            + x3 * (c33[s] * x3 + c34[s] * x4)
            + x4 * c44[s] * x4
        )


@numba.njit(cache=True, nogil=True)
def _mean_rows(
    lo: int,
    hi: int,
    d: np.ndarray,  # (R, p, W) float64, updated in place
    e: np.ndarray,  # (R, m) float64
    gvr: np.ndarray,  # (m, p, W): G(a)^T V^-1 reversed over age
    cir: np.ndarray,  # (p, p, W): C(a)^+ reversed over age
    ctr: np.ndarray,  # (p (p + 1) / 2, W): its upper triangle, off-diagonal doubled
    identr: np.ndarray,  # (W,) bool: age identifiable, reversed
    start: np.ndarray,  # (R,) int64: update index of each row's (re)start
    k: int,
    stat: np.ndarray,  # (R,) out: l(t, theta_hat), 0 if no candidate
    theta: np.ndarray,  # (R,) out: theta_hat, -1 if no candidate
    nu: np.ndarray,  # (R, p) out: nu_hat, 0 if no candidate
) -> None:
    _, p, w = d.shape
    m = e.shape[1]
    slot0 = k % w
    q = np.empty(w)
    # Identifiable ages are min_age..W-1: C(a) is a sum of positive semi-definite terms, so
    # once non-zero it stays non-zero.
    min_age = w
    for a in range(w):
        if identr[w - 1 - a]:
            min_age = a
            break
    for row in range(lo, hi):
        dr = d[row]
        for j in range(p):
            dr[j, slot0] = 0.0
        # d(t; theta) += G(t - theta)^T V^-1 e(t), and q = d^T C^-1 d (symmetric form),
        # segment by segment (see the module docstring)
        a0, a1 = w - 1 - slot0, slot0 + 1  # table offset of segment A, its length
        if m == 1 and p == 5:
            ei = e[row, 0]
            _seg5(dr, gvr[0], ctr, q, ei, 0, a0, a1)
            _seg5(dr, gvr[0], ctr, q, ei, a1, 0, w - a1)
        elif m == 1 and p == 1:
            ei = e[row, 0]
            _seg1(dr[0, :a1], gvr[0, 0, a0:], ctr[0, a0:], q[:a1], ei)
            _seg1(dr[0, a1:], gvr[0, 0, : w - a1], ctr[0, : w - a1], q[a1:], ei)
        else:
            for j in range(p):
                for i in range(m):
                    ei = e[row, i]
                    _axpy(dr[j, :a1], gvr[i, j, a0:], ei)
                    _axpy(dr[j, a1:], gvr[i, j, : w - a1], ei)
            for s in range(w):
                q[s] = 0.0
            t = 0
            for j in range(p):
                for l_ in range(j, p):
                    _quad(q[:a1], ctr[t, a0:], dr[j, :a1], dr[l_, :a1])
                    _quad(q[a1:], ctr[t, : w - a1], dr[j, a1:], dr[l_, a1:])
                    t += 1
        # The candidates are the ages min_age..min(k - start, W - 1): one interval of slots in
        # each ring segment; the first maximum in slot order (numpy's argmax over slots).
        hi_age = min(k - start[row], w - 1)
        best = -np.inf
        best_s = -1
        for s in range(max(0, slot0 - hi_age), slot0 - min_age + 1):
            if q[s] > best:
                best = q[s]
                best_s = s
        for s in range(max(slot0 + 1, slot0 + w - hi_age), min(w, slot0 + w - min_age + 1)):
            if q[s] > best:
                best = q[s]
                best_s = s
        if best_s < 0:
            stat[row] = 0.0
            theta[row] = -1
            for j in range(p):
                nu[row, j] = 0.0
            continue
        age = slot0 - best_s if best_s <= slot0 else slot0 - best_s + w
        ia = w - 1 - age
        stat[row] = best
        theta[row] = k - age
        for j in range(p):
            acc = 0.0
            for l_ in range(p):
                acc += cir[j, l_, ia] * dr[l_, best_s]
            nu[row, j] = acc


@numba.njit(cache=True, inline="always")
def _variance_value(x: float, n: float) -> float:
    """``n (lambda - 1 - ln lambda)`` at ``lambda = x / n`` for ``x > n`` (the one formula)."""
    lm = x / n
    return n * (lm - 1.0 - np.log(lm))  # type: ignore[no-any-return]


@numba.njit(cache=True, nogil=True)
def _variance_rows(
    lo: int,
    hi: int,
    s_: np.ndarray,  # (R, W) float64: sum of e^T V^-1 e per slot, updated in place
    e: np.ndarray,  # (R, m)
    vinv: np.ndarray,  # (m, m)
    start: np.ndarray,  # (R,) int64
    k: int,
    hint: np.ndarray,  # (R,) int64: the slot that won the step before (-1: none), updated
    stat: np.ndarray,  # (R,) out
    theta: np.ndarray,  # (R,) out
    lam: np.ndarray,  # (R,) out: lambda_hat of the winner
) -> None:
    w = s_.shape[1]
    m = e.shape[1]
    slot0 = k % w
    for row in range(lo, hi):
        qv = 0.0
        for i in range(m):
            acc = 0.0
            for j in range(m):
                acc += vinv[i, j] * e[row, j]
            qv += e[row, i] * acc
        sr = s_[row]
        sr[slot0] = 0.0
        for s in range(w):
            sr[s] += qv
        hi_age = min(k - start[row], w - 1)
        # The pruning reference: the exact statistic of the slot that won the step before,
        # if it is still a candidate (a value some candidate has, so at most the maximum; the
        # result does not depend on it, only the number of logarithms does).
        ref = -np.inf
        hs = hint[row]
        if 0 <= hs < w:
            age_h = slot0 - hs if hs <= slot0 else slot0 - hs + w
            n_h = float(m * (age_h + 1))
            if age_h <= hi_age and s_[row, hs] > n_h:
                ref = _variance_value(s_[row, hs], n_h)
        # candidates: ages 0..min(k - start, W - 1), one slot interval per ring segment, in
        # slot order (ties to the first slot, as numpy's argmax)
        best = -np.inf
        best_s = -1
        best_lam = 0.0
        for seg in range(2):
            if seg == 0:
                s0, s1, top = max(0, slot0 - hi_age), slot0 + 1, slot0
            else:
                s0, s1, top = max(slot0 + 1, slot0 + w - hi_age), w, slot0 + w
            for s in range(s0, s1):
                n = float(m * (top - s + 1))  # samples of the candidate (age top - s)
                x = sr[s]
                if x > n:
                    # exact pruning without a division: ln y >= 2 (y - 1) / (y + 1) for y >= 1
                    # gives n (lam - 1 - ln lam) <= (x - n)^2 / (x + n), so a candidate
                    # whose bound, with margins far above the rounding of either side, is
                    # not above the reference cannot be the (first) maximum; a bound that
                    # overflows (|e| near the detector's magnitude limit) prunes nothing
                    r = best if best > ref else ref
                    dx = x - n
                    q = dx * dx * (1.0 + 1e-9) + 1e-9 * (x + n)
                    if q < np.inf and q <= r * (x + n):
                        continue
                    v = _variance_value(x, n)
                else:
                    v = 0.0
                if v > best:
                    best = v
                    best_s = s
                    best_lam = x / n
        hint[row] = best_s
        age = slot0 - best_s if best_s <= slot0 else slot0 - best_s + w
        stat[row] = best
        theta[row] = k - age
        lam[row] = best_lam


_mean_rows_inline = numba.njit(cache=True, nogil=True, inline="always")(_mean_rows.py_func)
_variance_rows_inline = numba.njit(cache=True, nogil=True, inline="always")(_variance_rows.py_func)


@numba.njit(cache=True, nogil=True, inline="always")
def _latch_rows(
    lo: int,
    hi: int,
    threshold: float,
    k: int,
    stat: np.ndarray,  # (R,) this step's statistic
    theta: np.ndarray,  # (R,) its jump time
    nu: np.ndarray,  # (R, p) its jump size
    alarm: np.ndarray,  # (R,) bool, latched, updated
    jump_time: np.ndarray,  # (R,) latched, updated
    jump_size: np.ndarray,  # (R, p) latched, updated
    alarm_time: np.ndarray,  # (R,) latched, updated
) -> None:
    """Eq. 11 for rows ``lo..hi-1``: a first ``l(t, theta_hat) >= epsilon`` latches the alarm,
    the jump's time and size and the update index ``k`` until a reset. (A loop over rows
    inside, not a function per row: a call that passes numba a dozen arrays costs tens of
    nanoseconds of reference counting, which was 65 ns per row here.)"""
    for row in range(lo, hi):
        if not alarm[row] and stat[row] >= threshold:
            alarm[row] = True
            jump_time[row] = theta[row]
            for j in range(nu.shape[1]):
                jump_size[row, j] = nu[row, j]
            alarm_time[row] = k


@numba.njit(cache=True, nogil=True)
def latch_step(
    threshold: float,
    k: int,
    stat: np.ndarray,
    theta: np.ndarray,
    nu: np.ndarray,
    alarm: np.ndarray,
    jump_time: np.ndarray,
    jump_size: np.ndarray,
    alarm_time: np.ndarray,
    out_jump_time: np.ndarray,  # (R,) out: the latched jump time once alarmed, else theta
    out_jump_size: np.ndarray,  # (R, p) out: likewise
) -> None:
    """:func:`_latch_rows` for every row, and the detector's reported jump (latched once
    alarmed, else this step's estimate)."""
    _latch_rows(0, stat.shape[0], threshold, k, stat, theta, nu, alarm, jump_time, jump_size,
                alarm_time)  # fmt: skip
    for row in range(stat.shape[0]):
        on = alarm[row]
        out_jump_time[row] = jump_time[row] if on else theta[row]
        for j in range(nu.shape[1]):
            out_jump_size[row, j] = jump_size[row, j] if on else nu[row, j]


@numba.njit(cache=True, parallel=True, nogil=True)
def _mean_par(d, e, gvr, cir, ctr, identr, start, k, stat, theta, nu):  # type: ignore[no-untyped-def]
    n_chunks = (d.shape[0] + _CHUNK - 1) // _CHUNK
    for c in numba.prange(n_chunks):
        hi = min(d.shape[0], (c + 1) * _CHUNK)
        _mean_rows(c * _CHUNK, hi, d, e, gvr, cir, ctr, identr, start, k, stat, theta, nu)


@numba.njit(cache=True, nogil=True)
def _mean_ser(d, e, gvr, cir, ctr, identr, start, k, stat, theta, nu):  # type: ignore[no-untyped-def]
    _mean_rows(0, d.shape[0], d, e, gvr, cir, ctr, identr, start, k, stat, theta, nu)


@numba.njit(cache=True, parallel=True, nogil=True)
def _variance_par(s_, e, vinv, start, k, hint, stat, theta, lam):  # type: ignore[no-untyped-def]
    n_chunks = (s_.shape[0] + _CHUNK - 1) // _CHUNK
    for c in numba.prange(n_chunks):
        hi = min(s_.shape[0], (c + 1) * _CHUNK)
        _variance_rows(c * _CHUNK, hi, s_, e, vinv, start, k, hint, stat, theta, lam)


@numba.njit(cache=True, nogil=True)
def _variance_ser(s_, e, vinv, start, k, hint, stat, theta, lam):  # type: ignore[no-untyped-def]
    _variance_rows(0, s_.shape[0], s_, e, vinv, start, k, hint, stat, theta, lam)


def mean_glr_step(
    d: np.ndarray,
    e: np.ndarray,
    gvr: np.ndarray,
    cir: np.ndarray,
    ctr: np.ndarray,
    identr: np.ndarray,
    start: np.ndarray,
    k: int,
    stat: np.ndarray,
    theta: np.ndarray,
    nu: np.ndarray,
) -> None:
    """One step of the mean GLR for every row (see :func:`_mean_rows` for the arguments); in
    parallel over chunks of rows when there are more than one chunk's worth (the same bits)."""
    run = _mean_par if d.shape[0] > PARALLEL_ROWS else _mean_ser
    run(d, e, gvr, cir, ctr, identr, start, k, stat, theta, nu)


def variance_glr_step(
    s_: np.ndarray,
    e: np.ndarray,
    vinv: np.ndarray,
    start: np.ndarray,
    k: int,
    hint: np.ndarray,
    stat: np.ndarray,
    theta: np.ndarray,
    lam: np.ndarray,
) -> None:
    """One step of the variance GLR for every row (see :func:`_variance_rows`)."""
    run = _variance_par if s_.shape[0] > PARALLEL_ROWS else _variance_ser
    run(s_, e, vinv, start, k, hint, stat, theta, lam)
