"""Compiled kernels of the GLR tests (numba): one step of :class:`~triplex.sensors.glrt.GLRDetector`
and :class:`~triplex.sensors.glrt.VarianceGLRDetector` for a batch of rows.

These are the only implementation of the two tests' window arithmetic: the detector classes,
the sensor monitor and the system all call them, so a run gives the same bits alone or in a
batch (every row is computed on its own, in the same order, whatever the batch size; no
``fastmath``, so no reassociation).

Window layout (a ring, as before compilation): the candidate jump time ``theta`` lives in slot
``theta % W``; the slot of the newest candidate is ``r = k % W``, and the age of slot ``s`` is
``(r - s) % W``. The per-age tables are stored **reversed** (index ``W - 1 - age``), and the
mean test's update tables (``gvr`` (m, p, 2 W), ``ctr`` (p (p + 1) / 2, 2 W)) twice over, so
that slot ``s`` reads table ``W - 1 - r + s`` for every slot of the ring: the update and the
quadratic form are one unit-stride loop over the ``W`` slots each, and vectorise (the ring's
two segments as two loops left a scalar remainder of up to 15 slots to each). The mean test's
sums ``d`` are stored component-major ``(rows, p, W)`` for the same reason; each row's sums are
updated (one loop per component: one array stored per loop, which LLVM can check for aliasing
and vectorise; the five in one loop stay scalar, measured twice as slow), then its quadratic
forms and their first maximum computed while the row is in the L1 cache.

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
With a ``floor`` (:func:`_variance_core`; the sensor monitor's pairs, whose variance statistic
only decides whether it reaches their threshold) a first pass, branch free, counts the
candidates whose bound reaches the floor; with none, the row takes no logarithm and reports 0
(the statistic is exact wherever it is at or above the floor: the floor is one more pruning
reference, below the maximum there).
Ties go to the first slot, as ``numpy.argmax`` over slots.

Rows are split into chunks run in parallel (``prange``); each chunk allocates its scratch once.

The latch of eq. 11 (:func:`_latch_rows`: an alarm, its jump time, size and update latched until
a reset) is compiled too, row by row: :func:`latch_step` for the detector classes, and
inlined into the sensor monitor's step (:mod:`triplex.sensors._plane1_kernels`), which calls
the two row kernels through their inlined entry points :func:`_mean_rows_inline`,
:func:`_variance_rows_inline` and (the pairs, with their threshold as the floor)
:func:`_variance_floor_inline` (the same Python functions compiled into the caller: nothing is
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
def _u(i: int) -> np.uint64:
    """An index known non-negative, as unsigned: numba then adds no wrap-around of negative
    indices, whose select per element keeps LLVM from vectorising an offset loop."""
    return np.uint64(i)


@numba.njit(cache=True, inline="always")
def _update5(d: np.ndarray, row: int, g: np.ndarray, e: float, a: int) -> None:
    """p = 5, m = 1: ``d += G^T V^-1 e`` over the ring (slot ``s``: table ``a + s``), one
    component per loop: one array stored per loop, so LLVM checks aliasing at run time and
    vectorises (the five components stored in one loop are too many pairs to check: the loop
    stays scalar, measured twice as slow)."""
    for j in range(5):
        for s in range(d.shape[2]):
            d[row, j, s] += g[0, j, _u(a + s)] * e


@numba.njit(cache=True, inline="always")
def _quad5(d: np.ndarray, row: int, c: np.ndarray, q: np.ndarray, a: int) -> None:
    """p = 5: ``q[s] = d^T C^-1 d`` over the ring (packed upper triangle ``c``, off-diagonal
    terms doubled, table ``a + s``); ``q`` is scratch that aliases none of the arguments
    (a fresh allocation, or the sensor monitor's preallocated row): the loop over candidates
    vectorises (LLVM checks the aliasing at run time when it cannot prove it)."""
    for s in range(d.shape[2]):
        t = _u(a + s)
        x0, x1, x2, x3, x4 = d[row, 0, s], d[row, 1, s], d[row, 2, s], d[row, 3, s], d[row, 4, s]
        q[s] = (
            x0 * (c[0, t] * x0 + c[1, t] * x1 + c[2, t] * x2 + c[3, t] * x3 + c[4, t] * x4)
            + x1 * (c[5, t] * x1 + c[6, t] * x2 + c[7, t] * x3 + c[8, t] * x4)
            + x2 * (c[9, t] * x2 + c[10, t] * x3 + c[11, t] * x4)
            + x3 * (c[12, t] * x3 + c[13, t] * x4)
            + x4 * c[14, t] * x4
        )


@numba.njit(cache=True, inline="always")
def _ring1(d: np.ndarray, row: int, g: np.ndarray, c: np.ndarray, q: np.ndarray, e: float,
           a: int) -> None:  # fmt: skip
    """p = 1, m = 1 over the ring (table ``a + s``): d += g e, q = c d^2, in one loop (one
    array of the arguments stored)."""
    for s in range(d.shape[2]):
        t = _u(a + s)
        x = d[row, 0, s] + g[0, 0, t] * e
        d[row, 0, s] = x
        q[s] = c[0, t] * x * x


@numba.njit(cache=True, inline="always")
def _mean_generic(dr: np.ndarray, er: np.ndarray, gvr: np.ndarray, ctr: np.ndarray,
                  q: np.ndarray, a: int) -> None:  # fmt: skip
    """Any ``m``, ``p``: one row's ``d += G^T V^-1 e`` and ``q = d^T C^-1 d`` over the ring."""
    p, w = dr.shape
    for j in range(p):
        for i in range(er.shape[0]):
            _axpy(dr[j], gvr[i, j, a : a + w], er[i])
    q[:] = 0.0
    t = 0
    for j in range(p):
        for l_ in range(j, p):
            _quad(q, ctr[t, a : a + w], dr[j], dr[l_])
            t += 1


@numba.njit(cache=True, nogil=True)
def _mean_rows(
    lo: int,
    hi: int,
    d: np.ndarray,  # (R, p, W) float64, updated in place
    e: np.ndarray,  # (R, m) float64
    gvr: np.ndarray,  # (m, p, 2 W): G(a)^T V^-1 reversed over age, twice over
    cir: np.ndarray,  # (p, p, W): C(a)^+ reversed over age
    ctr: np.ndarray,  # (p (p + 1) / 2, 2 W): its upper triangle, off-diagonal doubled, twice
    identr: np.ndarray,  # (W,) bool: age identifiable, reversed
    start: np.ndarray,  # (R,) int64: update index of each row's (re)start
    k: int,
    stat: np.ndarray,  # (R,) out: l(t, theta_hat), 0 if no candidate
    theta: np.ndarray,  # (R,) out: theta_hat, -1 if no candidate
    nu: np.ndarray,  # (R, p) out: nu_hat, 0 if no candidate
) -> None:
    _mean_core(lo, hi, d, e, gvr, cir, ctr, identr, start, k, stat, theta, nu,
               np.empty(d.shape[2]))  # fmt: skip


@numba.njit(cache=True, nogil=True, inline="always")
def _mean_core(
    lo: int, hi: int, d: np.ndarray, e: np.ndarray, gvr: np.ndarray, cir: np.ndarray,
    ctr: np.ndarray, identr: np.ndarray, start: np.ndarray, k: int, stat: np.ndarray,
    theta: np.ndarray, nu: np.ndarray,
    q: np.ndarray,  # (W,) scratch: l of each slot
) -> None:  # fmt: skip
    """:func:`_mean_rows` with its scratch ``q`` passed in (the sensor monitor's step passes
    a preallocated row: no allocation per call)."""
    _, p, w = d.shape
    m = e.shape[1]
    slot0 = k % w
    # Identifiable ages are min_age..W-1: C(a) is a sum of positive semi-definite terms, so
    # once non-zero it stays non-zero.
    min_age = w
    for a in range(w):
        if identr[w - 1 - a]:
            min_age = a
            break
    a0 = w - 1 - slot0  # slot s reads table a0 + s (age slot0 - s, mod W, reversed)
    for row in range(lo, hi):
        for j in range(p):
            d[row, j, slot0] = 0.0
        # The candidates are the ages min_age..min(k - start, W - 1): one interval of slots in
        # each ring segment, s0..s1-1 in A and s2..s3-1 in B
        hi_age = min(k - start[row], w - 1)
        s0, s1 = max(0, slot0 - hi_age), slot0 - min_age + 1
        s2, s3 = max(slot0 + 1, slot0 + w - hi_age), min(w, slot0 + w - min_age + 1)
        # d(t; theta) += G(t - theta)^T V^-1 e(t), and q = d^T C^-1 d (symmetric form), in
        # one loop over the ring each (the doubled tables, see the module docstring)
        if m == 1 and p == 5:
            _update5(d, row, gvr, e[row, 0], a0)
            _quad5(d, row, ctr, q, a0)
        elif m == 1 and p == 1:
            _ring1(d, row, gvr, ctr, q, e[row, 0], a0)
        else:
            _mean_generic(d[row], e[row], gvr, ctr, q, a0)
        # the first maximum in slot order (numpy's argmax over slots)
        best = -np.inf
        best_s = -1
        for s in range(s0, s1):
            if q[s] > best:
                best = q[s]
                best_s = s
        for s in range(s2, s3):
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
                acc += cir[j, l_, ia] * d[row, l_, best_s]
            nu[row, j] = acc


@numba.njit(cache=True, inline="always")
def _variance_value(x: float, n: float) -> float:
    """``n (lambda - 1 - ln lambda)`` at ``lambda = x / n`` for ``x > n`` (the one formula)."""
    lm = x / n
    return n * (lm - 1.0 - np.log(lm))  # type: ignore[no-any-return]


@numba.njit(cache=True, inline="always")
def _reaches(sr: np.ndarray, s0: int, s1: int, top: int, m: int, floor: float) -> int:
    """How many candidates of slots ``s0..s1-1`` (``m (top - s + 1)`` samples each) the
    pruning test of :func:`_variance_core` lets through with the reference ``floor`` (branch
    free: the loop vectorises). None: every candidate's value is below ``floor``."""
    cnt = 0
    for s in range(s0, s1):
        n = float(m * (top - s + 1))
        x = sr[s]
        dx = x - n
        q = dx * dx * (1.0 + 1e-9) + 1e-9 * (x + n)
        pruned = (q < np.inf) & (q <= floor * (x + n))
        cnt += int(np.int64(x > n) > np.int64(pruned))  # x > n and not pruned
    return cnt


@numba.njit(cache=True, nogil=True, inline="always")
def _variance_core(
    lo: int,
    hi: int,
    s_: np.ndarray,  # (R, W) float64: sum of e^T V^-1 e per slot, updated in place
    e: np.ndarray,  # (R, m)
    vinv: np.ndarray,  # (m, m)
    start: np.ndarray,  # (R,) int64
    k: int,
    hint: np.ndarray,  # (R,) int64: the slot that won the step before (-1: none), updated
    floor: float,  # -inf (exact), or > 0: a statistic below it need not be exact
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
        # candidates: ages 0..min(k - start, W - 1), one slot interval per ring segment, in
        # slot order (ties to the first slot, as numpy's argmax)
        sa, sb = max(0, slot0 - hi_age), max(slot0 + 1, slot0 + w - hi_age)
        if floor > -np.inf and (
            _reaches(sr, sa, slot0 + 1, slot0, m, floor) + _reaches(sr, sb, w, slot0 + w, m, floor)
            == 0
        ):
            # every candidate below the floor (no logarithm): reported as 0 at age 0
            hint[row] = -1
            stat[row] = 0.0
            theta[row] = k
            lam[row] = 0.0
            continue
        # The pruning reference: the exact statistic of the slot that won the step before,
        # if it is still a candidate (a value some candidate has, so at most the maximum; the
        # result does not depend on it, only the number of logarithms does), and the floor.
        ref = floor
        hs = hint[row]
        if 0 <= hs < w:
            age_h = slot0 - hs if hs <= slot0 else slot0 - hs + w
            n_h = float(m * (age_h + 1))
            if age_h <= hi_age and s_[row, hs] > n_h:
                ref = max(floor, _variance_value(s_[row, hs], n_h))
        best = -np.inf
        best_s = -1
        best_lam = 0.0
        for seg in range(2):
            if seg == 0:
                s0, s1, top = sa, slot0 + 1, slot0
            else:
                s0, s1, top = sb, w, slot0 + w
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


@numba.njit(cache=True, nogil=True)
def _variance_rows(
    lo: int,
    hi: int,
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
    """:func:`_variance_core` exact (no floor): the detector class's and the analytical
    check's step, whose statistic is reported."""
    _variance_core(lo, hi, s_, e, vinv, start, k, hint, -np.inf, stat, theta, lam)


_mean_rows_inline = _mean_core  # the sensor monitor's step: q preallocated
_variance_rows_inline = numba.njit(cache=True, nogil=True, inline="always")(_variance_rows.py_func)
_variance_floor_inline = _variance_core  # the monitor's pairs: only ">= the threshold" is used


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
