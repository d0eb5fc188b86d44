"""On-line identification of the harmonic disturbance compensator gains (paper fig. 3, fig. 12).

The HDC of eq. 3, ``G_HDC(s) = K_op + C_op s``, cancels the transmitted force at each harmonic
``omega_n = n omega_b`` when its gains make the numerator of eq. 2 vanish. The paper computes the
optimum from the model and notes that "in practice these parameters can be estimated on line with
an identification algorithm" (section 4, fig. 3, convergence in fig. 12). This module is that
estimator, for a batch of runs at once.

Model (one harmonic, steady state, complex phasors ``x(t) = Re(X exp(j omega t))``)::

    F_t,n = (A_n + H_n g_n) Delta_n,      g_n = K_op,n + j omega_n C_op,n,

with ``H_n`` the secondary path from the HDC gain to the measured transmitted force (actuator
``G21``, band-pass filter, zero-order hold, and any filter on the measured ``F_t``) and ``A_n``
everything else. The optimum is ``g_n* = -A_n / H_n``: ``F_t,n = 0`` (the numerator of eq. 2 at
``j omega_n``).

Algorithm:

1. **Demodulation** (:class:`HarmonicDemodulator`): a sliding-window least-squares fit of an
   offset plus ``cos``/``sin`` at every ``omega_n`` to the last ``window`` samples of ``F_t`` and
   ``Delta``. The data sums are updated recursively (O(1) per sample, ring buffer, re-summed
   exactly once per window so rounding cannot drift); the inverse of the small Gram matrix,
   common to all runs and a function of the sample index alone, is computed ahead into a table
   (:class:`GinvTable`), so that a sample is one compiled call. Unlike a plain moving average
   of ``x exp(-j omega t)``, the fit is exact for any offset plus harmonics although one period
   (92.59 samples at 2 kHz) is not a whole number of samples: a manoeuvre load (offset) or the
   other harmonic does not leak into the phasor.
2. **Normalised complex LMS** at every ``update_every`` samples, per harmonic::

       g <- (1 - leakage) g - mu * conj(Hm D) E / |Hm D|^2  =  (1 - leakage) g - mu E / (Hm D)

   then ``K_op`` and ``C_op`` are clipped to ``[-k_limit, k_limit]``, ``[-c_limit, c_limit]``.

Stability (quasi-static plant, ``update_every >= window``, so each fit sees only data taken with
the current gains): with ``r = H_true / H_model = rho exp(j phi)`` the relative gain error obeys
``x_{k+1} = (1 - mu r) x_k``, hence it converges if and only if

    ``0 < mu < 2 cos(phi) / rho``        (|phi| < 90 degrees),

i.e. ``0 < mu < 2`` with an exact model, and it converges at the rate ``|1 - mu r|`` per update.
At the default ``mu = 0.5`` this tolerates a phase error of 45 degrees (limit 1.41) and
magnitude errors of +/-30 % (limit 1.54 at ``rho = 1.3``) but not 80 degrees (limit 0.35); no
step converges at 90 degrees. A plant lag or ``update_every < window`` lowers the limit:
:func:`step_size_limit` computes it from the exact periodic map of that model. Every number in
this paragraph is checked in ``tests/test_identification.py``.

Example: identify the gain of a static harmonic "plant" ``E = (A + H g) D`` with an exact model.

>>> import numpy as np
>>> w = 135.72
>>> A, H, D = 2.0e5 + 3.0e4j, 0.8 * np.exp(-0.6j), 1.0e-3
>>> ident = OnlineIdentifier(IdentificationConfig(secondary_path=(H,), omegas=(w,)))
>>> ident.reset(1)
>>> g = ident.gains
>>> for k in range(2000):
...     t = k * ident.config.dt
...     delta = np.real(D * np.exp(1j * w * t))
...     ft = np.real((A + H * g[0, 0]) * D * np.exp(1j * w * t))
...     res = ident.update(np.array([ft]), np.array([delta]))
...     g = res.gains
>>> bool(abs(g[0, 0] - (-A / H)) < 1e-6 * abs(A / H)), bool(res.converged[0, 0])
(True, True)
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from triplex._arrays import (
    BoolArray,
    FloatArray,
    as_array,
    as_flags,
    as_input,
    check_int,
    check_positive,
)
from triplex.errors import ConfigError, DimensionError, NonFiniteError
from triplex.loop._identification_kernels import (
    MAX_COEFFICIENTS,
    demod_estimate,
    demod_step,
    identification_step,
    update_due,
)
from triplex.loop.config import OMEGA_B

__all__ = [
    "OMEGA_B",
    "HarmonicDemodulator",
    "IdentificationConfig",
    "IdentificationResult",
    "OnlineIdentifier",
    "PhasorEstimate",
    "step_size_limit",
    "zoh_response",
]

ComplexArray = NDArray[np.complex128]


def zoh_response(omega: ArrayLike, dt: float) -> ComplexArray:
    """Frequency response of a zero-order hold of period ``dt`` (normalised to unit DC gain).

    ``ZOH(j w) = (1 - exp(-j w dt)) / (j w dt) = exp(-j w dt / 2) sinc(w dt / 2 pi)``: a half-sample
    delay and a small droop. Part of the secondary path ``H_n`` of a sampled controller.

    >>> z = zoh_response(OMEGA_B, 5e-4)
    >>> round(float(np.angle(z, deg=True)), 3), round(float(abs(z)), 6)
    (-1.944, 0.999808)
    """
    dt = check_positive(dt, "dt")
    w = as_array(omega, "omega")
    x = w * dt
    return np.asarray(np.exp(-0.5j * x) * np.sinc(x / (2.0 * np.pi)), dtype=np.complex128)


# --------------------------------------------------------------------------------------------
# Demodulation
# --------------------------------------------------------------------------------------------


def _check_harmonics(dt: float, omegas: Sequence[float], name: str) -> tuple[float, ...]:
    """Validate harmonic frequencies: finite, > 0, strictly increasing, below Nyquist."""
    w = as_array(omegas, name, ndim=1)
    if w.size == 0:
        raise ConfigError(f"{name}: expected at least one frequency, got none")
    if np.any(w <= 0.0):
        raise ConfigError(f"{name}: expected frequencies > 0 rad/s, got {w.tolist()}")
    if w.size > 1 and np.any(np.diff(w) <= 0.0):
        raise ConfigError(f"{name}: expected strictly increasing frequencies, got {w.tolist()}")
    nyquist = math.pi / dt
    if w[-1] >= nyquist:
        raise ConfigError(
            f"{name}: expected frequencies below the Nyquist frequency pi/dt = {nyquist:.6g} "
            f"rad/s, got {w[-1]:.6g}"
        )
    return tuple(float(v) for v in w)


def _min_window(dt: float, omegas: tuple[float, ...]) -> int:
    """Samples in one period of the smallest frequency separation (offset counts as 0 rad/s)."""
    sep = min([omegas[0], *np.diff(omegas).tolist()])
    return math.ceil(2.0 * math.pi / (float(sep) * dt) - 1e-9)


def _basis(idx: NDArray[np.int64], dt: float, omegas: FloatArray, offset: bool) -> FloatArray:
    """Regressors ``[1, cos w_1 t, sin w_1 t, cos w_2 t, ...]`` at sample indices ``idx``."""
    ph = np.multiply.outer(idx.astype(np.float64) * dt, omegas)  # (len, n)
    cols = np.empty((idx.shape[0], omegas.shape[0], 2))
    cols[:, :, 0] = np.cos(ph)
    cols[:, :, 1] = np.sin(ph)
    flat = cols.reshape(idx.shape[0], -1)
    if offset:
        flat = np.concatenate([np.ones((idx.shape[0], 1)), flat], axis=1)
    return flat


TABLE_BLOCK = 4096
"""Samples of inverse Gram matrices a table computes at least at once (2.05 s at 2 kHz, about
5 ms and 0.8 MB for two harmonics); it grows by doubling beyond."""


class GinvTable:
    """The inverse Gram matrices of a fit by sample index since the reset (``k = 0`` first):
    ``inv[k]`` (p, p) is the inverse after sample ``k`` (zeros while ``k + 1 < window``: never
    read). The Gram matrix is common to every run and a function of ``k`` alone, but not
    periodic in its bits (``cos(k dt w)`` at ``k`` and ``k + period`` differ in the last bits),
    so the table is indexed by ``k`` itself; it grows ahead (:meth:`cover`). One table serves
    every demodulator of the same ``dt``, ``omegas``, window and offset (:func:`ginv_table`).

    The numbers are those the demodulator computed per sample (``tests/test_identification_
    step.py`` pins them bit for bit): after the sample ``k`` that fills the ring buffer in index
    order (``k % N == N - 1``) the Gram matrix is re-summed, ``bw.T @ bw`` of the window's
    regressors ``bw`` (N, p), so rounding cannot accumulate; after each other sample it is the
    previous one plus the newest sample's outer product minus the one of the sample leaving the
    window (elementwise, in sample order: ``np.add.accumulate``); then ``np.linalg.inv`` of each.
    """

    def __init__(self, dt: float, omegas: tuple[float, ...], window: int, fit_offset: bool) -> None:
        self._key = (dt, omegas, window, fit_offset)
        self._dt, self._n, self._offset = dt, window, fit_offset
        self._w = np.asarray(omegas, dtype=np.float64)
        p = 2 * len(omegas) + (1 if fit_offset else 0)
        self.inv: FloatArray = np.zeros((0, p, p))
        self._gram: FloatArray = np.zeros((p, p))  # after the last sample tabulated
        self._lock = threading.Lock()

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled as its settings: unpickled, the receiving process's shared table."""
        return (ginv_table, self._key)

    def cover(self, upto: int) -> FloatArray:
        """The table, grown (by at least :data:`TABLE_BLOCK` samples, or doubled) to hold at
        least samples ``0 .. upto - 1``."""
        if upto <= self.inv.shape[0]:
            return self.inv
        with self._lock:
            have = self.inv.shape[0]
            if upto <= have:
                return self.inv
            new = max(upto, 2 * have, TABLE_BLOCK)
            grams = self._grams(have, new)
            inv = np.zeros_like(grams)
            ready = np.arange(have, new) + 1 >= self._n
            inv[ready] = np.linalg.inv(grams[ready])  # each matrix alone: numpy's gesv loop
            self.inv = np.concatenate([self.inv, inv])
            return self.inv

    def _grams(self, have: int, new: int) -> FloatArray:
        """The Gram matrices after samples ``have .. new - 1`` (zeros before the window is
        full), continuing from :attr:`_gram`."""
        n = self._n
        grams = np.zeros((new - have, *self._gram.shape))
        k = max(have, n - 1)  # before, every sample's matrix is replaced by the first re-sum
        start = max(k - n, 0)
        full = _basis(np.arange(start, new, dtype=np.int64), self._dt, self._w, True)
        cols = full if self._offset else full[:, 1:]
        outer = cols[:, :, None] * cols[:, None, :]  # np.outer of each sample's regressors
        gram = self._gram
        while k < new:
            if k % n == n - 1:
                bw = full[k + 1 - n - start : k + 1 - start]
                if not self._offset:
                    bw = bw[:, 1:]
                gram = bw.T @ bw
                grams[k - have] = gram
                k += 1
            end = min(new, k + n - 1 - k % n)  # up to the next re-sum
            if end > k:
                inc = outer[k - start : end - start] - outer[k - n - start : end - n - start]
                acc = np.add.accumulate(np.concatenate([gram[None], inc]), axis=0)
                grams[k - have : end - have] = acc[1:]
                gram = acc[-1].copy()
                k = end
        self._gram = gram
        return grams


_TABLES: dict[tuple[float, tuple[float, ...], int, bool], GinvTable] = {}
_TABLES_LOCK = threading.Lock()
MAX_TABLES = 16
"""Tables :func:`ginv_table` keeps (the oldest is dropped beyond: its users keep their own)."""


def ginv_table(dt: float, omegas: tuple[float, ...], window: int, fit_offset: bool) -> GinvTable:
    """The shared :class:`GinvTable` of a fit (created on first use)."""
    key = (dt, omegas, window, fit_offset)
    with _TABLES_LOCK:
        table = _TABLES.get(key)
        if table is None:
            if len(_TABLES) >= MAX_TABLES:
                del _TABLES[next(iter(_TABLES))]
            table = GinvTable(dt, omegas, window, fit_offset)
            _TABLES[key] = table
    return table


@dataclass(frozen=True, slots=True)
class PhasorEstimate:
    """Least-squares phasors over the last window (``x ~ offset + sum Re(X_n exp(j w_n t))``).

    ``phasors`` has shape ``(B, C, n)`` (complex), ``offsets`` ``(B, C)``; both are NaN until the
    window is full (``ready`` False). ``t`` is the time of the newest sample, ``n_samples * dt``
    minus ``dt``; the phase reference is ``t = 0`` at the first sample after :meth:`reset`.
    ``misfit`` ``(B, C)`` is the root mean square of what the fit leaves unexplained over the
    window (NaN until ready): a transient in the window (a decaying mode at another frequency)
    shows there, a steady offset plus the listed harmonics does not.
    """

    phasors: ComplexArray
    offsets: FloatArray
    ready: bool
    misfit: FloatArray


class HarmonicDemodulator:
    """Streaming sliding-window least-squares phasor estimator, batched over runs and channels.

    Fits ``offset + sum_n (a_n cos w_n t + b_n sin w_n t)`` to the last ``window`` samples of each
    channel and returns ``X_n = a_n - j b_n``. Exact for any offset plus the listed harmonics,
    whatever the window's length relative to the period (a plain moving average of
    ``x exp(-j w t)`` over 93 samples at 2 kHz leaks 0.4 % of the ``2 w`` image and of an offset).
    Cost per sample is O(B C n); the ``(2n+1)``-square Gram matrix of the fit, common to every
    run and a function of the sample index alone, is inverted ahead into a table
    (:class:`GinvTable`, shared by every demodulator of the same settings); the running sums are
    recomputed exactly from the ring buffer once per window.

    >>> dem = HarmonicDemodulator(5e-4, (OMEGA_B, 2 * OMEGA_B), window=93)
    >>> dem.reset(1, 1)
    >>> t = np.arange(200) * 5e-4
    >>> x = 3.0 + np.real(2.0j * np.exp(1j * OMEGA_B * t)) + np.cos(2 * OMEGA_B * t)
    >>> for xk in x:
    ...     est = dem.update(np.array([[xk]]))
    >>> bool(np.allclose(est.phasors[0, 0], [2j, 1.0])), bool(np.isclose(est.offsets[0, 0], 3.0))
    (True, True)
    """

    def __init__(
        self, dt: float, omegas: Sequence[float], window: int, *, fit_offset: bool = True
    ) -> None:
        self.dt = check_positive(dt, "dt")
        self.omegas = _check_harmonics(self.dt, omegas, "omegas")
        need = _min_window(self.dt, self.omegas)
        self.window = check_int(window, "window", need)
        self.fit_offset = bool(fit_offset)
        self._w = np.asarray(self.omegas, dtype=np.float64)
        self._p = 2 * len(self.omegas) + (1 if self.fit_offset else 0)
        # The Gram matrix depends on the window's start phase: check its conditioning over a
        # spread of start samples once, so a fit can never be silently ill-posed.
        for start in np.linspace(0, 4 * self.window, 9).astype(np.int64):
            b = _basis(start + np.arange(self.window), self.dt, self._w, self.fit_offset)
            cond = float(np.linalg.cond(b.T @ b))
            if not np.isfinite(cond) or cond > 1e8:
                raise ConfigError(
                    f"window: {self.window} samples give an ill-conditioned fit at omegas "
                    f"{list(self.omegas)} (condition number {cond:.3g}); use a longer window"
                )
        self._table = ginv_table(self.dt, self.omegas, self.window, self.fit_offset)
        self._table.cover(TABLE_BLOCK)
        self._buf: FloatArray = np.zeros((0, self.window, 0))  # (B, window, C), ring buffer
        self._sums: FloatArray = np.zeros((0, 0, self._p))
        self._sq: FloatArray = np.zeros((0, 0))  # running sum of squares, per run and channel
        self._ginv: FloatArray = np.zeros((self._p, self._p))  # the inverse Gram, once ready
        self._start: NDArray[np.int64] = np.zeros(0, dtype=np.int64)  # per run, since reset
        self._k = 0

    @property
    def n_samples(self) -> int:
        """Samples seen since the last :meth:`reset`."""
        return self._k

    @property
    def shape(self) -> tuple[int, int]:
        """``(batch, channels)`` of the current state."""
        return (self._buf.shape[0], self._buf.shape[2])

    def reset(
        self, batch: int | None = None, channels: int = 1, *, mask: ArrayLike | None = None
    ) -> None:
        """Forget all samples and size the state for ``batch`` runs of ``channels`` signals;
        or, with ``mask`` (B,) bool, forget only the samples of those runs: their estimate is
        NaN until they have ``window`` samples again, while the other runs go on."""
        if mask is not None:
            m = as_flags(mask, "mask", ndim=1)
            if m.shape[0] != self.shape[0]:
                raise DimensionError(f"mask: expected shape ({self.shape[0]},), got {m.shape}")
            self._buf[m] = 0.0
            self._sums[m] = 0.0
            self._sq[m] = 0.0
            self._start[m] = self._k
            return
        if batch is None:
            raise ConfigError("batch: expected the number of runs (or mask= to restart some)")
        b = check_int(batch, "batch", 1)
        c = check_int(channels, "channels", 1)
        self._buf = np.zeros((b, self.window, c))
        self._sums = np.zeros((b, c, self._p))
        self._sq = np.zeros((b, c))
        self._ginv = np.zeros((self._p, self._p))
        self._start = np.zeros(b, dtype=np.int64)
        self._k = 0

    def update(self, x: ArrayLike) -> PhasorEstimate:
        """Add one sample per run and channel, ``x`` of shape ``(B, C)``; return the estimate."""
        a = as_array(x, "x", ndim=2)
        if a.shape != self.shape:
            if self._k == 0:
                self.reset(a.shape[0], a.shape[1])
            else:
                raise DimensionError(f"x: expected shape {self.shape}, got {a.shape}")
        k = self._advance()
        demod_step(
            0, a.shape[0], self._buf, self._sums, self._sq, k, self.dt, self._w,
            self.fit_offset, np.ascontiguousarray(a),
        )  # fmt: skip
        return self.estimate()

    def _advance(self, frames: int = 1) -> int:
        """The shared part of ``frames`` samples: the sample count, and the inverse Gram
        matrix of the fit after the last (:class:`GinvTable`) once the window is full. Returns
        the index of the first sample."""
        k = self._k
        self._k = k + frames
        if self._k >= self.window:
            self._ginv = self._table.cover(self._k)[self._k - 1]
        return k

    def estimate(self) -> PhasorEstimate:
        """The current fit (NaN until ``window`` samples have been seen)."""
        b, c = self.shape
        nh = len(self.omegas)
        if self._k < self.window:
            return PhasorEstimate(
                phasors=np.full((b, c, nh), np.nan + 0j),
                offsets=np.full((b, c), np.nan),
                ready=False,
                misfit=np.full((b, c), np.nan),
            )
        if self._p > MAX_COEFFICIENTS:
            return self._estimate_numpy()
        ph = np.empty((b, c, nh), dtype=np.complex128)
        offsets = np.empty((b, c))
        misfit = np.empty((b, c))
        demod_estimate(
            0, b, self._sums, self._sq, self._start, self._k, self.window, self._ginv,
            self.fit_offset, ph, offsets, misfit,
        )  # fmt: skip
        return PhasorEstimate(phasors=ph, offsets=offsets, ready=True, misfit=misfit)

    def _estimate_numpy(self) -> PhasorEstimate:
        """:meth:`estimate` of a fit of more than :data:`MAX_COEFFICIENTS` coefficients (numpy:
        its ``einsum`` order over them is not the kernel's)."""
        b, c = self.shape
        nh = len(self.omegas)
        coef = self._sums @ self._ginv
        off = 1 if self.fit_offset else 0
        ab = coef[:, :, off:].reshape(b, c, nh, 2)
        ph = np.asarray(ab[..., 0] - 1j * ab[..., 1], dtype=np.complex128)
        offsets = coef[:, :, 0].copy() if self.fit_offset else np.zeros((b, c))
        # least squares: what is left is sum x^2 - coef . sums (clipped: rounding near zero)
        left = self._sq - np.einsum("bcp,bcp->bc", coef, self._sums)
        misfit = np.sqrt(np.maximum(left, 0.0) / self.window)
        fresh = self._k - self._start < self.window  # runs reset less than a window ago
        if fresh.any():
            ph[fresh] = np.nan
            offsets[fresh] = np.nan
            misfit[fresh] = np.nan
        return PhasorEstimate(phasors=ph, offsets=offsets, ready=True, misfit=misfit)


# --------------------------------------------------------------------------------------------
# Stability limit of the normalised update
# --------------------------------------------------------------------------------------------


def step_size_limit(
    model_ratio: complex = 1.0,
    *,
    window: int,
    update_every: int | None = None,
    lag: float = 0.0,
) -> float:
    """Largest stable step ``mu`` of the normalised update for ``r = H_true / H_model``.

    Model (per harmonic, relative gain error ``x``): the plant responds to the commanded gain
    through a first-order lag of ``lag`` samples (0: at the next sample); the demodulator returns
    the mean of the last ``window`` per-sample errors; every ``update_every`` samples
    ``x <- x - mu r mean``. This map is periodic; the function returns the supremum of ``mu`` for
    which the spectral radius of its monodromy matrix is below 1 for every step in ``(0, mu)``
    (0.0 if no step is stable; the search stops at ``4 / rho``). With ``lag = 0`` and
    ``update_every >= window`` it equals ``2 cos(phi) / rho``; ``update_every`` defaults to
    ``window``. With ``update_every >= window + 5 lag`` it is within 1 % of that value again.

    The mean over the window models the least-squares fit exactly when every sample in the window
    was taken with the same gains (``update_every >= window`` after the plant has settled); for
    ``update_every < window`` it is an approximation (measured: 10 % above the limit diverges).

    >>> round(step_size_limit(np.exp(1j * np.pi / 4), window=93), 4)
    1.4142
    """
    n = check_int(window, "window", 1)
    m = n if update_every is None else check_int(update_every, "update_every", 1)
    if not np.isfinite(lag) or lag < 0.0:
        raise ConfigError(f"lag: expected a finite number of samples >= 0, got {lag!r}")
    r = complex(model_ratio)
    if not (np.isfinite(r.real) and np.isfinite(r.imag)) or r == 0:
        raise ConfigError(f"model_ratio: expected a finite nonzero complex number, got {r!r}")
    a = math.exp(-1.0 / lag) if lag > 0.0 else 0.0
    dim = n + 1  # [x_cmd, buffer newest..oldest]
    p = np.zeros((dim, dim))
    p[0, 0] = 1.0
    p[1, 1] = a
    p[1, 0] = 1.0 - a
    for i in range(2, dim):
        p[i, i - 1] = 1.0
    q = np.linalg.matrix_power(p, m).astype(np.complex128)
    mean_row = np.zeros(dim)
    mean_row[1:] = 1.0 / n
    mq = mean_row @ q  # the update's input as a function of the state at the interval start

    def radius(mu: float) -> float:
        w = q.copy()
        w[0] -= mu * r * mq
        return float(np.max(np.abs(np.linalg.eigvals(w))))

    hi = 4.0 / abs(r)
    grid = np.concatenate([np.geomspace(1e-4 * hi, hi / 64.0, 24), np.linspace(hi / 64, hi, 64)])
    if radius(float(grid[0])) >= 1.0:
        return 0.0
    lo_mu = float(grid[0])
    for mu in grid[1:]:
        if radius(float(mu)) >= 1.0:
            hi_mu = float(mu)
            break
        lo_mu = float(mu)
    else:
        return float(hi)
    for _ in range(32):  # the bracket is at most hi / 64 wide: 32 halvings reach 1e-11 hi
        mid = 0.5 * (lo_mu + hi_mu)
        if radius(mid) < 1.0:
            lo_mu = mid
        else:
            hi_mu = mid
    return lo_mu


# --------------------------------------------------------------------------------------------
# Configuration, result and identifier
# --------------------------------------------------------------------------------------------


def _per_harmonic(value: float | Sequence[float], n: int, name: str) -> tuple[float, ...]:
    """A scalar or one value per harmonic, each > 0 (infinity allowed)."""
    v = np.broadcast_to(as_array(value, name, finite=False), (n,)) if np.ndim(value) == 0 else None
    if v is None:
        v = as_array(value, name, ndim=1, finite=False)
        if v.shape != (n,):
            raise DimensionError(f"{name}: expected a scalar or {n} values, got shape {v.shape}")
    if np.any(np.isnan(v)) or np.any(v <= 0.0):
        raise ConfigError(f"{name}: expected limits > 0 (inf for none), got {v.tolist()}")
    return tuple(float(x) for x in v)


@dataclass(frozen=True)
class IdentificationConfig:
    """Settings of :class:`OnlineIdentifier` (validated on construction).

    Parameters
    ----------
    secondary_path:
        Model ``H_n`` of the path from the HDC gain ``g_n`` to the measured transmitted force,
        one complex value per harmonic: ``G21(j w) G_BPF,n(j w) ZOH(j w)`` times the response of
        any filter applied to ``F_t`` but not to ``Delta`` (a 300 Hz second-order filter on
        ``F_t`` alone adds about -6 degrees at 21.6 Hz). Its error sets the stability limit.
    omegas:
        Harmonic frequencies, rad/s, strictly increasing (default ``w_b, 2 w_b``).
    dt:
        Controller sample time, s (default 1/2000).
    mu:
        Normalised step, ``0 < mu < 2``; stable for ``mu < 2 cos(phi) / rho`` (module docstring),
        see :func:`step_size_limit` for other update rates or a lagging plant.
    window:
        Demodulation window, samples; default (None) one period of the smallest frequency
        separation, rounded up (93 at 2 kHz for ``w_b, 2 w_b``). Longer windows average noise.
    update_every:
        Samples between gain updates; default (None) ``window``, so each update uses data taken
        with the current gains only. If the plant responds to a gain change with a lag ``tau``,
        use ``window + 5 tau / dt``: the transient in the window otherwise leaks between
        harmonics and lowers the limit of the higher one.
    leakage:
        Leak per update, ``0 <= leakage < 1``; biases the converged gain to
        ``g* mu / (mu + leakage)`` (exact model), in exchange for bounded gains without
        excitation.
    initial_k, initial_c:
        Initial ``K_op``, ``C_op`` per harmonic (default zeros).
    k_limit, c_limit:
        Saturation of ``|K_op|`` and ``|C_op|``, scalar or per harmonic (default no limit).
    min_excitation:
        A branch adapts only while the demodulated ``|Delta_n|`` exceeds this (default 0).
    max_misfit:
        No branch adapts while the fit leaves more of the ``Delta`` window unexplained than
        this: the misfit (the RMS of ``Delta`` minus its offset-plus-harmonics fit over the
        window, :attr:`PhasorEstimate.misfit`) over the largest demodulated ``|Delta_n|``
        (default ``inf``: never). The model ``F_t,n = (A_n + H_n g_n) Delta_n`` is of a steady
        state; a transient in the window (the isolator mode ringing after a fault, which one
        period of ``omega_b`` does not separate from ``omega_b``) is not one, and an update
        on it sends the gains the wrong way.
    min_signal:
        With ``max_misfit``: a branch of a run it applies to adapts only while its demodulated
        ``|Delta_n|`` is at least this many times the window's misfit (its RMS, not the ratio;
        default 0: every branch of a steady window). A harmonic the disturbance does not excite
        demodulates to what the fit leaves unexplained: a transient's leak into ``2 omega_b``
        after two hardovers was 2-2.4 times the misfit on windows that passed ``max_misfit``,
        and ran that branch's gain to its rail.
    converged_tol, converged_hold:
        ``converged`` is set when the residual ratio ``|F_t,n| / |F_t,n - Hm g D|`` (the relative
        gain error ``|g - g*| / |g*|`` if ``Hm`` is exact) has been at most ``converged_tol`` at
        ``converged_hold`` consecutive updates (default 1 %, 3 updates).
    """

    secondary_path: tuple[complex, ...]
    omegas: tuple[float, ...] = (OMEGA_B, 2.0 * OMEGA_B)
    dt: float = 5e-4
    mu: float = 0.5
    window: int | None = None
    update_every: int | None = None
    leakage: float = 0.0
    initial_k: tuple[float, ...] | None = None
    initial_c: tuple[float, ...] | None = None
    k_limit: float | tuple[float, ...] = math.inf
    c_limit: float | tuple[float, ...] = math.inf
    min_excitation: float = 0.0
    max_misfit: float = math.inf
    min_signal: float = 0.0
    converged_tol: float = 0.01
    converged_hold: int = 3

    def __post_init__(self) -> None:
        dt = check_positive(self.dt, "dt")
        omegas = _check_harmonics(dt, self.omegas, "omegas")
        n = len(omegas)
        object.__setattr__(self, "omegas", omegas)
        h = as_array(self.secondary_path, "secondary_path", ndim=1, dtype=np.complex128)
        if h.shape != (n,):
            raise DimensionError(
                f"secondary_path: expected {n} complex values (one per omega), got shape {h.shape}"
            )
        if not np.all(np.isfinite(h)):
            raise NonFiniteError(f"secondary_path: expected finite values, got {h.tolist()}")
        if np.any(h == 0):
            raise ConfigError(f"secondary_path: expected nonzero values, got {h.tolist()}")
        object.__setattr__(self, "secondary_path", tuple(complex(v) for v in h))
        mu = check_positive(self.mu, "mu")
        if mu >= 2.0:
            raise ConfigError(
                f"mu: expected 0 < mu < 2 (the update diverges for mu >= 2 with an exact "
                f"secondary-path model), got {self.mu!r}"
            )
        if self.window is not None:
            check_int(self.window, "window", _min_window(dt, omegas))
        if self.update_every is not None:
            check_int(self.update_every, "update_every", 1)
        leak = float(self.leakage)
        if not 0.0 <= leak < 1.0:
            raise ConfigError(f"leakage: expected 0 <= leakage < 1, got {self.leakage!r}")
        for name in ("initial_k", "initial_c"):
            value = getattr(self, name)
            if value is not None:
                v = as_array(value, name)
                if v.shape != (n,):
                    raise DimensionError(f"{name}: expected {n} values, got shape {v.shape}")
                object.__setattr__(self, name, tuple(float(x) for x in v))
        object.__setattr__(self, "k_limit", _per_harmonic(self.k_limit, n, "k_limit"))
        object.__setattr__(self, "c_limit", _per_harmonic(self.c_limit, n, "c_limit"))
        g0 = self.initial_gains
        if np.any(np.abs(g0.real) > self.k_limits) or np.any(
            np.abs(g0.imag / np.asarray(omegas)) > self.c_limits
        ):
            raise ConfigError("initial_k, initial_c: expected values within k_limit, c_limit")
        me = float(self.min_excitation)
        if not np.isfinite(me) or me < 0.0:
            raise ConfigError(f"min_excitation: expected a finite number >= 0, got {me!r}")
        mm = float(self.max_misfit)
        if math.isnan(mm) or mm <= 0.0:
            raise ConfigError(f"max_misfit: expected a number > 0 (inf for none), got {mm!r}")
        ms = float(self.min_signal)
        if not np.isfinite(ms) or ms < 0.0:
            raise ConfigError(f"min_signal: expected a finite number >= 0, got {ms!r}")
        check_positive(self.converged_tol, "converged_tol")
        check_int(self.converged_hold, "converged_hold", 1)

    @property
    def window_samples(self) -> int:
        """The demodulation window actually used, samples."""
        return _min_window(self.dt, self.omegas) if self.window is None else int(self.window)

    @property
    def update_samples(self) -> int:
        """The number of samples between gain updates actually used."""
        return self.window_samples if self.update_every is None else int(self.update_every)

    @property
    def n_harmonics(self) -> int:
        """Number of harmonics identified."""
        return len(self.omegas)

    @property
    def initial_gains(self) -> ComplexArray:
        """Initial complex gains ``K + j w C``, shape ``(n,)``."""
        n = len(self.omegas)
        k0 = np.zeros(n) if self.initial_k is None else np.asarray(self.initial_k, dtype=float)
        c0 = np.zeros(n) if self.initial_c is None else np.asarray(self.initial_c, dtype=float)
        return np.asarray(k0 + 1j * np.asarray(self.omegas) * c0, dtype=np.complex128)

    @property
    def k_limits(self) -> FloatArray:
        """Saturation of ``|K_op|`` per harmonic, shape ``(n,)``."""
        return np.broadcast_to(np.asarray(self.k_limit, dtype=np.float64), (len(self.omegas),))

    @property
    def c_limits(self) -> FloatArray:
        """Saturation of ``|C_op|`` per harmonic, shape ``(n,)``."""
        return np.broadcast_to(np.asarray(self.c_limit, dtype=np.float64), (len(self.omegas),))

    def stability_limit(self, model_ratio: complex = 1.0, *, lag: float = 0.0) -> float:
        """:func:`step_size_limit` for this window and update rate (``lag`` in samples)."""
        return step_size_limit(
            model_ratio, window=self.window_samples, update_every=self.update_samples, lag=lag
        )


@dataclass(frozen=True, slots=True)
class IdentificationResult:
    """What :meth:`OnlineIdentifier.update` returns after each sample (``B`` runs, ``n`` harmonics).

    ``k_op``, ``c_op`` (B, n) and ``gains = k_op + j omega c_op`` (B, n) are the gains to apply
    from the next sample on. ``ft_phasor``, ``delta_phasor`` (B, n, complex) and ``ft_offset``,
    ``delta_offset`` (B,) are the demodulated inputs (NaN until ``ready``). ``residual_ratio``
    (B, n) is ``|F_t,n| / |F_t,n - Hm g D|`` at the last update (NaN before the first one),
    ``converged`` (B, n) its latched-over-``converged_hold``-updates test against
    ``converged_tol``. ``ready`` says the window is full, ``updated`` that the gains changed at
    this sample. ``misfit_ratio`` (B,) is the ``Delta`` window's misfit over its largest
    harmonic (:attr:`IdentificationConfig.max_misfit`; NaN until ready). ``allowed`` (B, n):
    the branches the caller's ``adapt`` and the steady-window gates let adapt at this update
    (all False when it did not update); a branch also needs ``min_excitation`` to move.
    """

    k_op: FloatArray
    c_op: FloatArray
    gains: ComplexArray
    ft_phasor: ComplexArray
    delta_phasor: ComplexArray
    ft_offset: FloatArray
    delta_offset: FloatArray
    residual_ratio: FloatArray
    converged: BoolArray
    ready: bool
    updated: bool
    misfit_ratio: FloatArray
    allowed: BoolArray


class OnlineIdentifier:
    """Streaming identification of the HDC gains ``K_op,n``, ``C_op,n``, batched over runs.

    Call :meth:`update` once per controller sample with the (filtered) transmitted force and the
    relative displacement of every run, shape ``(B,)`` each; apply the returned gains from the
    next sample on. The batch size is fixed by :meth:`reset` or by the first :meth:`update`.
    See the module docstring for the algorithm and its stability limit.

    Up to three harmonics a sample is one call of the compiled step
    (:func:`~triplex.loop._identification_kernels.identification_step`, its arguments in that
    module's docstring); :meth:`_step_args` hands its state, parameters and table to a compiled
    frame kernel that calls it itself, :meth:`_step_done` counts the samples it processed.
    """

    def __init__(self, config: IdentificationConfig) -> None:
        if not isinstance(config, IdentificationConfig):
            raise ConfigError(
                f"config: expected an IdentificationConfig, got {type(config).__name__}"
            )
        self.config = config
        self._omega = np.asarray(config.omegas, dtype=np.float64)
        self._h = np.asarray(config.secondary_path, dtype=np.complex128)
        self._k_limits = np.ascontiguousarray(config.k_limits, dtype=np.float64)
        self._c_limits = np.ascontiguousarray(config.c_limits, dtype=np.float64)
        self._demod = HarmonicDemodulator(config.dt, config.omegas, config.window_samples)
        self._n_update = config.update_samples
        self._batch = 0
        self._g: ComplexArray = np.zeros((0, config.n_harmonics), dtype=np.complex128)
        self._ratio: FloatArray = np.zeros((0, config.n_harmonics))
        self._hold: NDArray[np.int64] = np.zeros((0, config.n_harmonics), dtype=np.int64)
        self._params = (
            float(config.dt), self._omega, self._h, 1.0 - float(config.leakage),
            float(config.mu), self._k_limits, self._c_limits, float(config.min_excitation),
            float(config.max_misfit), float(config.min_signal), float(config.converged_tol),
            int(config.converged_hold), int(self._n_update),
        )  # fmt: skip

    @property
    def batch(self) -> int:
        """Number of runs (0 before the first :meth:`reset` or :meth:`update`)."""
        return self._batch

    @property
    def n_samples(self) -> int:
        """Samples processed since the last reset."""
        return self._demod.n_samples

    @property
    def gains(self) -> ComplexArray:
        """Current complex gains ``K_op + j omega C_op``, shape ``(B, n)`` (a copy)."""
        return self._g.copy()

    @property
    def k_op(self) -> FloatArray:
        """Current ``K_op``, shape ``(B, n)``."""
        return np.asarray(self._g.real, dtype=np.float64).copy()

    @property
    def c_op(self) -> FloatArray:
        """Current ``C_op``, shape ``(B, n)``."""
        return np.asarray(self._g.imag / self._omega, dtype=np.float64)

    def reset(
        self,
        batch: int | None = None,
        *,
        k_op: ArrayLike | None = None,
        c_op: ArrayLike | None = None,
        mask: ArrayLike | None = None,
    ) -> None:
        """Start afresh for ``batch`` runs, from the configured initial gains or ``k_op``,
        ``c_op`` of shape ``(B, n)`` (or ``(n,)``, the same for every run). With ``mask`` (B,)
        bool, restart only those runs (their gains from ``k_op``, ``c_op`` or the initial ones;
        they adapt again once their demodulation window has refilled); the others go on."""
        if mask is not None:
            m = as_flags(mask, "mask", ndim=1)
            if m.shape[0] != self._batch:
                raise DimensionError(f"mask: expected shape ({self._batch},), got {m.shape}")
            fresh = np.broadcast_to(self.config.initial_gains, self._g.shape).copy()
            if k_op is not None:
                fresh.real = self._per_run(k_op, "k_op", self._batch)
            if c_op is not None:
                fresh.imag = self._per_run(c_op, "c_op", self._batch) * self._omega
            self._g = np.where(m[:, None], self._saturate(fresh), self._g)
            self._ratio[m] = np.nan
            self._hold[m] = 0
            self._demod.reset(mask=m)
            return
        if batch is None:
            raise ConfigError("batch: expected the number of runs (or mask= to restart some)")
        b = check_int(batch, "batch", 1)
        n = self.config.n_harmonics
        g = np.broadcast_to(self.config.initial_gains, (b, n)).copy()
        if k_op is not None:
            g.real = self._per_run(k_op, "k_op", b)
        if c_op is not None:
            g.imag = self._per_run(c_op, "c_op", b) * self._omega
        self._g = self._saturate(g)
        self._demod.reset(b, 2)
        self._batch = b
        self._ratio = np.full((b, n), np.nan)
        self._hold = np.zeros((b, n), dtype=np.int64)
        if self._demod._p <= MAX_COEFFICIENTS:  # load the compiled step now (no rows)
            none = np.empty(0)
            self._step(none, none, None, None, 0)

    def _per_run(self, x: ArrayLike, name: str, b: int) -> FloatArray:
        n = self.config.n_harmonics
        a = as_array(x, name)
        if a.shape not in ((n,), (b, n)):
            raise DimensionError(f"{name}: expected shape ({n},) or ({b}, {n}), got {a.shape}")
        return np.broadcast_to(a, (b, n)).copy()

    def _saturate(self, g: ComplexArray) -> ComplexArray:
        k = np.clip(g.real, -self.config.k_limits, self.config.k_limits)
        c = np.clip(g.imag / self._omega, -self.config.c_limits, self.config.c_limits)
        return np.asarray(k + 1j * (c * self._omega), dtype=np.complex128)

    def update(
        self,
        ft: ArrayLike,
        delta: ArrayLike,
        adapt: ArrayLike | None = None,
        steady_only: ArrayLike | None = None,
    ) -> IdentificationResult:
        """Process one sample of ``ft`` (transmitted force) and ``delta`` (relative
        displacement), each of shape ``(B,)``; return the gains for the next sample.

        ``adapt`` (B,) bool, optional: runs where it is False keep demodulating but do not change
        their gains at this sample (a caller freezes adaptation while a fault transient is in
        the window, so that a transient does not send the gains the wrong way).
        ``steady_only`` (B,) bool, optional: the runs to which ``max_misfit`` applies (default
        all); the others adapt whatever their window's misfit.

        ``ft`` and ``delta`` are real numbers for at least one run (bool, complex, object or
        string arrays are a :class:`DimensionError`); NaN, infinity and magnitudes above 1e100
        (:data:`triplex._arrays.MAX_MAGNITUDE`: the normalised step squares the phasors; at
        1e300 the gains became NaN for good) a :class:`NonFiniteError`. ``adapt`` is booleans
        (or exactly 0 and 1; 0.5 is a :class:`ConfigError`). Every input is checked before
        anything changes: a refused sample leaves the identifier as it was.
        """
        f = as_input(ft, "ft", ndim=1)
        d = as_input(delta, "delta", ndim=1)
        if d.shape != f.shape:
            raise DimensionError(f"delta: expected the shape of ft {f.shape}, got {d.shape}")
        if self._batch != 0 and f.shape != (self._batch,):
            raise DimensionError(f"ft: expected shape ({self._batch},), got {f.shape}")
        mask = None
        if adapt is not None:
            mask = as_flags(adapt, "adapt", ndim=1)
            if mask.shape != f.shape:
                raise DimensionError(f"adapt: expected shape {f.shape}, got {mask.shape}")
        only = None
        if steady_only is not None:
            only = as_flags(steady_only, "steady_only", ndim=1)
            if only.shape != f.shape:
                raise DimensionError(f"steady_only: expected shape {f.shape}, got {only.shape}")
        if self._batch == 0:
            self.reset(f.shape[0])
        if self._demod._p > MAX_COEFFICIENTS:
            return self._update_numpy(f, d, mask, only)
        k = self._demod.n_samples
        e, dd, offsets, misfit, allowed, k_op, c_op, converged = self._step(
            f, d, mask, only, f.shape[0]
        )
        self._step_done(1)
        return IdentificationResult(
            k_op=k_op,
            c_op=c_op,
            gains=self._g.copy(),
            ft_phasor=e,
            delta_phasor=dd,
            ft_offset=offsets[:, 0],
            delta_offset=offsets[:, 1],
            residual_ratio=self._ratio.copy(),
            converged=converged,
            ready=k + 1 >= self._demod.window,
            updated=bool(update_due(k, self._demod.window, self._n_update)),
            misfit_ratio=misfit,
            allowed=allowed,
        )

    def _step_args(self, frames: int = 1) -> tuple[int, tuple[Any, ...], tuple[Any, ...],
                                                    tuple[Any, ...]]:  # fmt: skip
        """``(k, state, params, tables)`` of
        :func:`~triplex.loop._identification_kernels.identification_step` for the next
        ``frames`` samples (the first is ``k``, the next ``k + 1``, ...; the table of inverse
        Gram matrices covers them all), for a compiled frame kernel to call the step itself on
        its own inputs and outputs (:meth:`update` calls it so). After the kernel has advanced
        every row by ``frames`` samples, call :meth:`_step_done` with ``frames``. Only when
        the fit has at most :data:`~triplex.loop._identification_kernels.MAX_COEFFICIENTS`
        coefficients (three harmonics); the state is the identifier's own arrays, updated in
        place (a :meth:`reset`, also one with ``mask``, replaces some: ask again after one)."""
        dem = self._demod
        if dem._p > MAX_COEFFICIENTS:
            raise ConfigError(
                f"omegas: the compiled step fits at most {MAX_COEFFICIENTS} coefficients "
                f"(three harmonics), this identifier {dem._p}"
            )
        k = dem.n_samples
        state = (dem._buf, dem._sums, dem._sq, dem._start, self._g, self._ratio, self._hold)
        return k, state, self._params, (dem._table.cover(k + frames),)

    def _step_done(self, frames: int = 1) -> None:
        """Count ``frames`` samples that the compiled step has processed on every row (after
        :meth:`_step_args`)."""
        self._demod._advance(frames)

    def _step(
        self, f: FloatArray, d: FloatArray, mask: BoolArray | None, only: BoolArray | None,
        b: int,
    ) -> tuple[Any, ...]:  # fmt: skip
        """The compiled step (:func:`~triplex.loop._identification_kernels.identification_step`)
        on the ``b`` rows of ``f``, ``d`` (none: it loads the kernel, at :meth:`reset`, so that
        no frame compiles it); its outputs ``(e, d, offsets, misfit, allowed, k_op, c_op,
        converged)``. The sample count is the caller's (:meth:`_step_done`)."""
        n = self.config.n_harmonics
        e = np.empty((b, n), dtype=np.complex128)
        dd = np.empty((b, n), dtype=np.complex128)
        offsets = np.empty((b, 2))
        misfit = np.empty(b)
        allowed = np.empty((b, n), dtype=np.bool_)
        k_op = np.empty((b, n))
        c_op = np.empty((b, n))
        converged = np.empty((b, n), dtype=np.bool_)
        c = np.ascontiguousarray
        yes = np.ones(b, dtype=np.bool_)
        inputs = (c(f), c(d), yes if mask is None else c(mask), yes if only is None else c(only))
        outputs = (e, dd, offsets, misfit, allowed, k_op, c_op, converged)
        k, state, params, tables = self._step_args()
        identification_step(0, b, k, state, params, tables, inputs, outputs)
        return outputs

    def _update_numpy(
        self, f: FloatArray, d: FloatArray, mask: BoolArray | None, only: BoolArray | None
    ) -> IdentificationResult:
        """:meth:`update` of more than three harmonics (numpy; see :data:`MAX_COEFFICIENTS`)."""
        est = self._demod.update(np.stack([f, d], axis=1))
        e = est.phasors[:, 0, :]
        dd = est.phasors[:, 1, :]
        updated = update_due(self._demod.n_samples - 1, self._demod.window, self._n_update)
        with np.errstate(divide="ignore", invalid="ignore"):
            misfit = est.misfit[:, 1] / np.max(np.abs(dd), axis=1)
        n = dd.shape[1]
        allowed = np.zeros((f.shape[0], n), dtype=np.bool_)
        if updated:
            gate = np.ones((f.shape[0], n), dtype=np.bool_) if mask is None else mask[:, None]
            if math.isfinite(self.config.max_misfit):
                steady = (misfit <= self.config.max_misfit)[:, None]  # NaN: not steady
                if self.config.min_signal > 0.0:
                    steady = steady & (np.abs(dd) >= self.config.min_signal * est.misfit[:, 1:2])
                if only is not None:
                    steady = steady | ~only[:, None]
                gate = gate & steady
            allowed = np.broadcast_to(gate, allowed.shape).copy()
            self._adapt(e, dd, allowed)
        return IdentificationResult(
            k_op=self.k_op,
            c_op=self.c_op,
            gains=self.gains,
            ft_phasor=e,
            delta_phasor=dd,
            ft_offset=est.offsets[:, 0],
            delta_offset=est.offsets[:, 1],
            residual_ratio=self._ratio.copy(),
            converged=self._hold >= self.config.converged_hold,
            ready=est.ready,
            updated=bool(updated),
            misfit_ratio=misfit,
            allowed=allowed,
        )

    def _adapt(self, e: ComplexArray, d: ComplexArray, mask: BoolArray | None = None) -> None:
        cfg = self.config
        y = self._h * d  # the force one unit of gain would add, per the model
        power = np.abs(y) ** 2
        active = (np.abs(d) > cfg.min_excitation) & (power > 0.0)
        if mask is not None:
            active = active & (mask[:, None] if mask.ndim == 1 else mask)
        # residual ratio |E| / |E - Hm g D|: the relative gain error if the model is exact
        uncontrolled = np.abs(e - y * self._g)
        ratio = np.divide(
            np.abs(e), uncontrolled, out=np.full(e.shape, np.inf), where=uncontrolled > 0.0
        )
        self._ratio = np.where(active, ratio, np.nan)
        good = active & (ratio <= cfg.converged_tol)
        self._hold = np.where(good, self._hold + 1, 0)
        step = np.divide(
            e * np.conj(y), power, out=np.zeros(e.shape, dtype=np.complex128), where=active
        )
        g_new = (1.0 - cfg.leakage) * self._g - cfg.mu * step
        self._g = self._saturate(np.where(active, g_new, self._g))
