"""Compiled kernels of :mod:`triplex.rare.signature` (numba): the signature tilt applied to
whole runs of draws, and each run's log likelihood ratio under the sphere mixture.

As in :mod:`triplex.rare._kernels`: each row (run) on its own, in one order, no ``fastmath``,
serial: a run's weight is the same bits alone or in any batch.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["log_phi", "signature_log_weight_rows", "signature_runs"]

_SKIP = 30.0
"""A term this far below the largest (log) adds less than ``e^-30`` of it: skipped. Over the
reference run's 166,458 components the skipped terms raise a weight by at most 1.6e-8 of it
(never lower it: an upper bound stays one). With 40 the weights took 4.5 ms a run on one core,
with 30 2.5 ms: a quarter of the terms had to be evaluated, not about 1 %."""


@numba.njit(cache=True, nogil=True)
def log_phi(rank, x):  # type: ignore[no-untyped-def]
    """``log E[exp(x u_1)]`` for ``u`` uniform on the unit sphere of R^rank, rank 1, 3 or 5:
    ``cosh x``, ``sinh x / x``, ``3 (x cosh x - sinh x) / x^3``; below ``x = 1`` the last two
    by their series (``sum_m t_m``, ``t_m+1 / t_m = x^2 / ((2m + 2)(2m + 3))``, resp.
    ``x^2 / (2 (m + 1)(2m + 5))``, to ``m = 12``: past the double's precision at ``x = 1``)."""
    if rank == 1:
        return x + math.log1p(math.exp(-2.0 * x)) - math.log(2.0)
    y = x * x
    if x < 1.0:
        term, total = 1.0, 0.0
        for m in range(12):
            if rank == 3:
                term *= y / ((2.0 * m + 2.0) * (2.0 * m + 3.0))
            else:
                term *= y / (2.0 * (m + 1.0) * (2.0 * m + 5.0))
            total += term
        return math.log1p(total)
    e = math.exp(-2.0 * x)
    if rank == 3:
        return x + math.log((1.0 - e) / (2.0 * x))
    return x + math.log(3.0 * (x * (1.0 + e) - (1.0 - e)) / (2.0 * x * y))


@numba.njit(cache=True, nogil=True)
def _coordinates(z, c, sig, basis, r, lo, hi, v):  # type: ignore[no-untyped-def]
    """``v[:r] = M' sum_{t = lo..hi-1} sig[t - lo] (c . z[t])``: the coordinates of the
    pattern's series on the orthonormal basis ``Q = S_a M`` of its span."""
    p = sig.shape[1]
    d = np.zeros(p)
    for t in range(lo, hi):
        s = 0.0
        for i in range(z.shape[1]):
            s += c[i] * z[t, i]
        for m in range(p):
            d[m] += sig[t - lo, m] * s
    a = hi - 1 - lo
    for q in range(r):
        s = 0.0
        for m in range(p):
            s += basis[a, m, q] * d[m]
        v[q] = s


@numba.njit(cache=True, nogil=True)
def signature_runs(z, pattern, start, stop, target, patterns, sig, basis, rank, move_cross):  # type: ignore[no-untyped-def]
    """Every tilted run's draws (``z`` (B, n, 3), whole runs) moved in place so that their
    coordinates on its component's spans become its targets: for each of the component's two
    patterns ``c = patterns[pattern[b], h]`` (h = 0: the sensor's, 1: its cross pattern),
    ``z += c (x) Q (w_h - v_h)`` on steps ``start[b] .. stop[b] - 1``, ``v_h`` the coordinates
    before, ``w_h = target[b, h]``, ``Q = S_a M`` (the component's age ``a``). The two
    patterns are orthogonal, so moving one leaves the other's coordinates; the cross pattern
    only if ``move_cross`` (its spread is not 1). Runs with ``pattern[b] < 0`` are left as
    drawn."""
    p = sig.shape[1]
    v = np.empty(basis.shape[2])
    beta = np.empty(p)
    for b in range(z.shape[0]):
        if pattern[b] < 0:
            continue
        lo, hi = start[b], stop[b]
        a = hi - 1 - lo
        r = rank[a]
        for h in range(2 if move_cross else 1):
            c = patterns[pattern[b], h]
            _coordinates(z[b], c, sig, basis, r, lo, hi, v)
            for m in range(p):
                s = 0.0
                for q in range(r):
                    s += basis[a, m, q] * (target[b, h, q] - v[q])
                beta[m] = s
            for t in range(lo, hi):
                s = 0.0
                for m in range(p):
                    s += sig[t - lo, m] * beta[m]
                for i in range(z.shape[2]):
                    z[b, t, i] += c[i] * s


@numba.njit(cache=True, nogil=True, inline="always")
def _log_ratio(rank, x2, y2, radius, spread, cross):  # type: ignore[no-untyped-def]
    """``log q_j / p`` but for ``log prob_j``, of sensor coordinates of squared norm ``x2`` and
    cross coordinates of squared norm ``y2``: the average over the sphere's directions of
    ``N(r u, s^2 I) / N(0, I)``, times ``N(0, s_x^2 I) / N(0, I)`` (``rank`` dims each)."""
    s2 = spread * spread
    x = math.sqrt(x2)
    return (
        -rank * math.log(spread) + 0.5 * x2 * (1.0 - 1.0 / s2) - 0.5 * radius * radius / s2
        + log_phi(rank, radius * x / s2)
        - rank * math.log(cross) + 0.5 * y2 * (1.0 - 1.0 / (cross * cross))
    )  # fmt: skip


@numba.njit(cache=True, nogil=True, inline="always")
def _log_bound(rank, x2, y2, radius, spread, cross):  # type: ignore[no-untyped-def]
    """An upper bound of :func:`_log_ratio` (``Phi(x) <= e^x``)."""
    s2 = spread * spread
    return (
        -rank * math.log(spread) + 0.5 * x2 * (1.0 - 1.0 / s2) - 0.5 * radius * radius / s2
        + radius * math.sqrt(x2) / s2
        - rank * math.log(cross) + 0.5 * y2 * (1.0 - 1.0 / (cross * cross))
    )  # fmt: skip


@numba.njit(cache=True, nogil=True)
def _own_term(z, c, sig, basis, rank, lo, hi, radius, spread, cross, log_prob):  # type: ignore[no-untyped-def]
    """The log term of one component (patterns ``c`` (2, 3), steps ``lo .. hi - 1``)."""
    a = hi - 1 - lo
    v = np.empty(basis.shape[2])
    n2 = np.zeros(2)
    for h in range(2):
        _coordinates(z, c[h], sig, basis, rank[a], lo, hi, v)
        for q in range(rank[a]):
            n2[h] += v[q] * v[q]
    return log_prob[hi - 1] + _log_ratio(rank[a], n2[0], n2[1], radius, spread, cross)


@numba.njit(cache=True, nogil=True)
def signature_log_weight_rows(  # type: ignore[no-untyped-def]
    zt,
    patterns,
    sig,
    gram,
    basis,
    rank,
    use_age,
    first,
    radius,
    spread,
    cross,
    log_defensive,
    log_prob,
    own,
    out,
):
    """``out[b] = log p(zt[b]) - log q(zt[b])`` under the sphere mixture of
    :class:`~triplex.rare.signature.SignatureTilt`: ``q / p = lambda + sum_j prob_j
    exp(_log_ratio(|v_j|^2, |x_j|^2))``, the sum over every pattern pair ``patterns[c]`` (2, 3),
    onset ``theta`` and age ``a`` (``use_age[a]``) whose end ``theta + a >= first``; ``v_j``
    (``x_j``) the coordinates ``M_a' sum_{i <= a} sig[i] y[theta + i]`` of the sensor (cross)
    pattern's series ``y = zt[b] . c`` (accumulated age by age for every onset at once, so that
    the loops over onsets are the inner ones; ``|v_j|^2 = d' G_a d`` with ``gram[a] = M_a
    M_a'``), ``prob_j = exp(log_prob[theta + a])``, ``lambda = exp(log_defensive)`` (``-inf``:
    none). Log-sum-exp with a running largest term; a term whose bound (:func:`_log_bound`)
    lies :data:`_SKIP` below it, or below the term of the run's own component ``own[b] =
    (pattern, start, stop)`` (pattern -1: none), computed first, is not evaluated."""
    rows, steps, width = zt.shape
    w, p = sig.shape
    y = np.empty((2, steps + w))
    dd = np.empty((2, p, steps))
    n2 = np.empty((2, steps))
    hs = 1 if cross == 1.0 else 2  # a cross spread of 1 leaves its coordinates as p has them
    plain = spread == 1.0 and cross == 1.0  # the bound is then -r^2/2 + r x: tested squared
    half = 0.5 * radius * radius
    for b in range(rows):
        top = log_defensive
        total = 1.0 if log_defensive > -np.inf else 0.0
        ref = top
        if own[b, 0] >= 0:
            ref = max(ref, _own_term(zt[b], patterns[own[b, 0]], sig, basis, rank, own[b, 1],
                                     own[b, 2], radius, spread, cross, log_prob))  # fmt: skip
        for c in range(patterns.shape[0]):
            for h in range(hs):
                for k in range(steps):
                    s = 0.0
                    for i in range(width):
                        s += patterns[c, h, i] * zt[b, k, i]
                    y[h, k] = s
                y[h, steps:] = 0.0
                dd[h] = 0.0
            # age by age, every onset at once: dd[h, :, theta] = sum_{i <= a} sig[i] y[theta + i]
            for a in range(min(w, steps)):
                n_on = steps - a  # onsets whose candidate of age a ends within the run
                for h in range(hs):
                    for m in range(p):
                        g = sig[a, m]
                        for th in range(n_on):
                            dd[h, m, th] += g * y[h, th + a]
                if not use_age[a] or a + n_on <= first:
                    continue
                for h in range(hs):  # |M_a' d|^2 = d' G_a d, G_a = M_a M_a' symmetric
                    n2[h, :n_on] = 0.0
                    for m in range(p):
                        for n in range(m, p):
                            coef = gram[a, m, n] * (1.0 if n == m else 2.0)
                            for th in range(n_on):
                                n2[h, th] += coef * dd[h, m, th] * dd[h, n, th]
                for th in range(max(0, first - a), n_on):
                    t = th + a
                    x2 = n2[0, th]
                    y2 = n2[1, th] if hs == 2 else 0.0
                    lim = max(top, ref) - _SKIP - log_prob[t]
                    if plain:
                        lim += half
                        if lim > 0.0 and x2 * radius * radius < lim * lim:
                            continue
                    elif _log_bound(rank[a], x2, y2, radius, spread, cross) < lim:
                        continue
                    term = log_prob[t] + _log_ratio(rank[a], x2, y2, radius, spread, cross)
                    if term > top:
                        total = total * math.exp(top - term) + 1.0
                        top = term
                    else:
                        total += math.exp(term - top)
        out[b] = -(top + math.log(total))
