"""Small pure metrics of the isolation loop: harmonic fits, isolation in dB, settling times.

Windows are keyword-only and given in seconds; a metric that is undefined returns ``nan``.

Convention: a signal ``x(t) ~ offset + sum_n Re(A_n exp(j w_n t))``, so ``|A_n|`` is the
amplitude of the component at ``w_n`` (``a sin(w t)`` has ``A = -j a``).

>>> t = np.arange(4000) * 5e-4
>>> x = 2.0 + 3.0 * np.sin(135.72 * t) + 0.5 * np.cos(271.44 * t)
>>> a = fit_harmonics(x, t, [135.72, 271.44], t_start=0.5, t_stop=2.0)
>>> [(float(round(z.real, 9)) + 0.0, float(round(z.imag, 9)) + 0.0) for z in a]  # no signed 0
[(0.0, -3.0), (0.5, 0.0)]
>>> round(float(isolation_db(1000.0, 0.001)), 6)
120.0
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from triplex._arrays import FloatArray, as_array, check_positive
from triplex.errors import ConfigError, DimensionError

__all__ = [
    "fit_harmonic",
    "fit_harmonics",
    "isolation_db",
    "settle_time",
    "whole_periods",
]


def whole_periods(t_start: float, t_stop: float, omega: float) -> tuple[float, float]:
    """The window ``[t_start, t_start + k 2 pi / omega]`` with the most whole periods in it.

    >>> whole_periods(0.0, 1.0, 2 * np.pi * 10.5)
    (0.0, 0.9523809523809523)
    """
    w = check_positive(omega, "omega")
    if not t_stop > t_start:
        raise ConfigError(f"t_stop: expected > t_start = {t_start}, got {t_stop}")
    period = 2.0 * math.pi / w
    k = math.floor((t_stop - t_start) / period + 1e-9)
    if k < 1:
        raise ConfigError(
            f"t_start, t_stop: the window {t_stop - t_start:.6g} s is shorter than one period "
            f"{period:.6g} s"
        )
    return t_start, t_start + k * period


def fit_harmonics(
    signal: ArrayLike,
    t: ArrayLike,
    omegas: Sequence[float] | ArrayLike,
    *,
    t_start: float,
    t_stop: float,
    offset: bool = True,
) -> Any:
    """Least-squares complex amplitudes at ``omegas`` over ``t_start <= t < t_stop``.

    ``signal`` (..., T) sampled at ``t`` (T,); all frequencies (and an offset unless
    ``offset=False``) are fitted together, so none leaks into another. Returns complex
    ``(..., n)``. Use whole periods of the fundamental (:func:`whole_periods`) after transients.
    """
    x = as_array(signal, "signal", min_ndim=1)
    tt = as_array(t, "t", ndim=1)
    w = as_array(omegas, "omegas", min_ndim=0).reshape(-1)
    if x.shape[-1] != tt.shape[0]:
        raise DimensionError(
            f"signal: expected a last axis of len(t) = {tt.shape[0]}, got {x.shape}"
        )
    sel = (tt >= t_start) & (tt < t_stop)
    need = 2 * w.size + (1 if offset else 0)
    if int(sel.sum()) < need:
        raise ConfigError(
            f"t_start, t_stop: expected at least {need} samples in [{t_start}, {t_stop}), got "
            f"{int(sel.sum())}"
        )
    ts = tt[sel]
    ph = np.multiply.outer(ts, w)
    cols = [np.cos(ph), np.sin(ph)]
    basis = np.concatenate(cols, axis=1)
    if offset:
        basis = np.concatenate([basis, np.ones((ts.shape[0], 1))], axis=1)
    pinv = np.linalg.pinv(basis)  # (p, Tw)
    coef = x[..., sel] @ pinv.T
    n = w.size
    return coef[..., :n] - 1j * coef[..., n : 2 * n]


def fit_harmonic(
    signal: ArrayLike, t: ArrayLike, omega: float, *, t_start: float, t_stop: float
) -> Any:
    """Complex amplitude at one frequency (with an offset), shape ``(...)``."""
    return fit_harmonics(signal, t, [omega], t_start=t_start, t_stop=t_stop)[..., 0]


def isolation_db(excitation: ArrayLike, transmitted: ArrayLike) -> FloatArray:
    """``20 log10(|F_d| / |F_t|)`` at a harmonic (complex or real amplitudes; ``inf`` if 0)."""
    d = np.abs(np.asarray(excitation, dtype=np.complex128))
    f = np.abs(np.asarray(transmitted, dtype=np.complex128))
    with np.errstate(divide="ignore"):
        return np.asarray(20.0 * np.log10(d) - 20.0 * np.log10(f), dtype=np.float64)


def settle_time(
    signal: ArrayLike, t: ArrayLike, threshold: float, *, t_start: float = 0.0
) -> FloatArray:
    """Time (from ``t_start``) after which ``|signal|`` stays at or below ``threshold``.

    ``signal`` (..., T); the result has shape ``(...)``; ``nan`` where the last sample is above
    the threshold (never settled within the record). 0 if it never exceeds it.

    >>> t = np.arange(10) * 0.1
    >>> float(settle_time([5, 4, 3, 2, 1, 0.5, 0.2, 0.1, 0.0, 0.0], t, 1.0))
    0.4
    """
    x = np.abs(as_array(signal, "signal", min_ndim=1))
    tt = as_array(t, "t", ndim=1)
    thr = check_positive(threshold, "threshold")
    if x.shape[-1] != tt.shape[0]:
        raise DimensionError(
            f"signal: expected a last axis of len(t) = {tt.shape[0]}, got {x.shape}"
        )
    sel = tt >= t_start
    x = x[..., sel]
    ts = tt[sel]
    above = x > thr
    any_above = above.any(axis=-1)
    last = x.shape[-1] - 1 - np.argmax(above[..., ::-1], axis=-1)
    nxt = np.minimum(last + 1, x.shape[-1] - 1)
    out = np.where(any_above, ts[nxt] - t_start, 0.0)
    out = np.where(above[..., -1], np.nan, out)
    return np.asarray(out, dtype=np.float64)
