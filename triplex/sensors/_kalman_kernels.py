"""Compiled kernels of :class:`~triplex.sensors.kalman.KalmanFilter` (numba): one ``predict``
and one ``update`` for a batch of filters, row by row (the same bits alone or in a batch; no
``fastmath``).

Model matrices arrive with a leading axis of 1 (shared by every run) or ``B`` (per run). The
update is filterpy's: ``y = z - H x``, ``S = H P H' + R``, ``K = P H' S^-1``, ``x += K y`` and the
Joseph form ``P = (I - K H) P (I - K H)' + K R K'``. ``S^-1`` and ``log det S`` come from a
Cholesky factor of ``S`` (symmetric positive definite), where numpy's ``inv`` and ``slogdet`` use
LU: the two agree to rounding.

:func:`scalar_predict` and :func:`scalar_update` are one scalar filter's step (inlined: the
kernels here and the sensor monitor's compiled step, :mod:`triplex.sensors._plane1_kernels`,
use them).
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["kalman_predict", "kalman_update", "scalar_predict", "scalar_update"]


@numba.njit(cache=True, nogil=True, inline="always")
def scalar_predict(x: float, p: float, f: float, q: float) -> tuple[float, float]:
    """One scalar filter's predict (n = 1, no input): ``x = F x``, ``P = F P F + Q``."""
    return f * x, f * p * f + q


@numba.njit(cache=True, nogil=True, inline="always")
def scalar_update(
    x: float, pp: float, z: float, hh: float, rv: float
) -> tuple[float, float, float, float, float, float]:
    """One scalar filter's update (n = m = 1), filterpy's equations with the Joseph form:
    ``(x_post, P_post, y, S, S^-1, K)`` from the prior ``x``, ``pp``, the measurement ``z``,
    ``H = hh`` and ``R = rv``. ``S`` is not checked here (the caller does, or knows it is
    positive: ``R > 0`` and ``P >= 0``)."""
    y = z - hh * x
    pht = pp * hh
    sv = hh * pht + rv
    si = 1.0 / sv
    kg = pht * si
    ikh = 1.0 - kg * hh
    return x + kg * y, ikh * pp * ikh + kg * rv * kg, y, sv, si, kg


@numba.njit(cache=True, nogil=True)
def kalman_predict(
    x: np.ndarray, p: np.ndarray, f: np.ndarray, q: np.ndarray, bu: np.ndarray, u: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``x = F x + Bu u`` (``Bu`` (1 or B, n, k), ``u`` (1 or B, k); ``k = 0`` for none) and
    ``P = F P F' + Q``: new arrays (B, n) and (B, n, n)."""
    b, n = x.shape
    kk = u.shape[1]
    x_out = np.empty((b, n))
    p_out = np.empty((b, n, n))
    # Indices, not per-row views: a view costs a reference count each (no views in the loop).
    fs, qs, bs, us = f.shape[0] > 1, q.shape[0] > 1, bu.shape[0] > 1, u.shape[0] > 1
    if n == 1 and kk == 0:  # a scalar filter (the sensor monitor's pair filters)
        for r in range(b):
            x_out[r, 0], p_out[r, 0, 0] = scalar_predict(
                x[r, 0], p[r, 0, 0], f[r if fs else 0, 0, 0], q[r if qs else 0, 0, 0]
            )
        return x_out, p_out
    fp = np.empty((n, n))
    for r in range(b):
        fi, qi = (r if fs else 0), (r if qs else 0)
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += f[fi, i, j] * x[r, j]
            for j in range(kk):
                acc += bu[r if bs else 0, i, j] * u[r if us else 0, j]
            x_out[r, i] = acc
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for m in range(n):
                    acc += f[fi, i, m] * p[r, m, j]
                fp[i, j] = acc
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for m in range(n):
                    acc += fp[i, m] * f[fi, j, m]
                p_out[r, i, j] = acc + q[qi, i, j]
    return x_out, p_out


@numba.njit(cache=True, nogil=True)
def _update_scalar(
    x: np.ndarray,
    p: np.ndarray,
    z: np.ndarray,
    h: np.ndarray,
    rr: np.ndarray,
    x_out: np.ndarray,
    p_out: np.ndarray,
    y_out: np.ndarray,
    s_out: np.ndarray,
    si_out: np.ndarray,
    k_out: np.ndarray,
    ll_out: np.ndarray,
) -> None:
    """The update of a scalar filter (n = m = 1), written out: no branch and no call in its
    first loop, so that it vectorises; the logs and the check come after."""
    b = x.shape[0]
    log2pi = math.log(2.0 * math.pi)
    hs, rs = h.shape[0] > 1, rr.shape[0] > 1
    for r in range(b):
        hh, rv, pp = h[r if hs else 0, 0, 0], rr[r if rs else 0, 0, 0], p[r, 0, 0]
        xn, pn, y, sv, si, kg = scalar_update(x[r, 0], pp, z[r, 0], hh, rv)
        x_out[r, 0], p_out[r, 0, 0] = xn, pn
        y_out[r, 0], s_out[r, 0, 0], si_out[r, 0, 0], k_out[r, 0, 0] = y, sv, si, kg
    for r in range(b):
        sv = s_out[r, 0, 0]
        if not sv > 0.0:
            raise ValueError("S: innovation covariance not positive definite")
        y = y_out[r, 0]
        ll_out[r] = -0.5 * (y * si_out[r, 0, 0] * y + math.log(sv) + log2pi)


@numba.njit(cache=True, nogil=True)
def _update_general(
    x: np.ndarray,
    p: np.ndarray,
    z: np.ndarray,
    h: np.ndarray,
    rr: np.ndarray,
    x_out: np.ndarray,
    p_out: np.ndarray,
    y_out: np.ndarray,
    s_out: np.ndarray,
    si_out: np.ndarray,
    k_out: np.ndarray,
    ll_out: np.ndarray,
) -> None:
    """The update for any n and m: Cholesky factor of S, Joseph form."""
    b, n = x.shape
    m = z.shape[1]
    log2pi = math.log(2.0 * math.pi)
    hs, rs = h.shape[0] > 1, rr.shape[0] > 1
    pht = np.empty((n, m))
    lo = np.empty((m, m))
    linv = np.empty((m, m))
    ikh = np.empty((n, n))
    t1 = np.empty((n, n))
    kr = np.empty((n, m))
    for r in range(b):
        hi, ri = (r if hs else 0), (r if rs else 0)
        for i in range(m):
            acc = 0.0
            for j in range(n):
                acc += h[hi, i, j] * x[r, j]
            y_out[r, i] = z[r, i] - acc
        for i in range(n):
            for j in range(m):
                acc = 0.0
                for a in range(n):
                    acc += p[r, i, a] * h[hi, j, a]
                pht[i, j] = acc
        for i in range(m):
            for j in range(m):
                acc = 0.0
                for a in range(n):
                    acc += h[hi, i, a] * pht[a, j]
                s_out[r, i, j] = acc + rr[ri, i, j]
        # Cholesky S = L L', then S^-1 = L^-T L^-1 and log det S = 2 sum log L_ii (for m = 1
        # simply 1 / S and log S, exact where the factor's square root is not)
        logdet = 0.0
        if m == 1:
            if not s_out[r, 0, 0] > 0.0:
                raise ValueError("S: innovation covariance not positive definite")
            si_out[r, 0, 0] = 1.0 / s_out[r, 0, 0]
            logdet = math.log(s_out[r, 0, 0])
        for i in range(m if m > 1 else 0):
            for j in range(i + 1):
                acc = s_out[r, i, j]
                for a in range(j):
                    acc -= lo[i, a] * lo[j, a]
                if i == j:
                    if not acc > 0.0:
                        raise ValueError("S: innovation covariance not positive definite")
                    lo[i, i] = math.sqrt(acc)
                    logdet += 2.0 * math.log(lo[i, i])
                else:
                    lo[i, j] = acc / lo[j, j]
            for j in range(i + 1, m):
                lo[i, j] = 0.0
        for j in range(m if m > 1 else 0):
            for i in range(m):
                if i < j:
                    linv[i, j] = 0.0
                    continue
                acc = 1.0 if i == j else 0.0
                for a in range(j, i):
                    acc -= lo[i, a] * linv[a, j]
                linv[i, j] = acc / lo[i, i]
        for i in range(m if m > 1 else 0):
            for j in range(m):
                acc = 0.0
                for a in range(max(i, j), m):
                    acc += linv[a, i] * linv[a, j]
                si_out[r, i, j] = acc
        for i in range(n):
            for j in range(m):
                acc = 0.0
                for a in range(m):
                    acc += pht[i, a] * si_out[r, a, j]
                k_out[r, i, j] = acc
        for i in range(n):
            acc = 0.0
            for j in range(m):
                acc += k_out[r, i, j] * y_out[r, j]
            x_out[r, i] = x[r, i] + acc
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for a in range(m):
                    acc += k_out[r, i, a] * h[hi, a, j]
                ikh[i, j] = (1.0 if i == j else 0.0) - acc
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for a in range(n):
                    acc += ikh[i, a] * p[r, a, j]
                t1[i, j] = acc
        for i in range(n):
            for j in range(m):
                acc = 0.0
                for a in range(m):
                    acc += k_out[r, i, a] * rr[ri, a, j]
                kr[i, j] = acc
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for a in range(n):
                    acc += t1[i, a] * ikh[j, a]
                acc2 = 0.0
                for a in range(m):
                    acc2 += kr[i, a] * k_out[r, j, a]
                p_out[r, i, j] = acc + acc2
        maha = 0.0
        for i in range(m):
            for j in range(m):
                maha += y_out[r, i] * si_out[r, i, j] * y_out[r, j]
        ll_out[r] = -0.5 * (maha + logdet + m * log2pi)


@numba.njit(cache=True, nogil=True)
def kalman_update(
    x: np.ndarray, p: np.ndarray, z: np.ndarray, h: np.ndarray, rr: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """filterpy's update for every row: new ``x, P, y, S, SI, K, log_likelihood``.

    Raises ``ValueError`` when an ``S`` is not positive definite."""
    b, n = x.shape
    m = z.shape[1]
    out = (np.empty((b, n)), np.empty((b, n, n)), np.empty((b, m)), np.empty((b, m, m)),
           np.empty((b, m, m)), np.empty((b, n, m)), np.empty(b))  # fmt: skip
    if n == 1 and m == 1:
        _update_scalar(x, p, z, h, rr, *out)
    else:
        _update_general(x, p, z, h, rr, *out)
    return out
