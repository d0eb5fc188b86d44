"""Generalized likelihood ratio test on Kalman innovations (paper section 7.a, eq. 10-11).

Willsky & Jones (1976): under a jump of unknown size ``nu`` at unknown time ``theta`` the
innovations of a Kalman filter are (eq. 10)::

    e(t) = G(t - theta) nu + gamma(t),   gamma white, covariance V

With a steady-state filter the failure signature ``G`` depends only on the age ``a = t - theta``.
For every candidate jump time in the window the detector keeps::

    d(t; theta) = sum_{j=theta..t} G(j - theta)^T V^-1 e(j)
    C(a)        = sum_{i=0..a}     G(i)^T V^-1 G(i)

and ``l(t; theta) = d^T C^-1 d``, ``nu_hat = C^-1 d``. The test (eq. 11) alarms when
``l(t, theta_hat) >= epsilon`` with ``theta_hat`` the maximiser over the window. ``d`` is updated
in place for all candidates (``d(t; theta) = d(t-1; theta) + G(t-theta)^T V^-1 e(t)``), so an update
costs O(W), not the O(W^2) of recomputing every window sum.

Threshold: for one fixed ``theta``, ``l`` is chi-square with ``dim(nu)`` degrees of freedom under
H0 (:func:`glr_threshold`). The maximum over ``W`` candidates exceeds that quantile more often (at
most ``W`` times as often); :func:`calibrate_threshold` finds the threshold for a wanted per-step
false-alarm rate by seeded Monte Carlo. **Per-step false-alarm rate** here means
``P(l(t, theta_hat(t)) >= epsilon)`` at a step ``t`` whose window is full, under H0 (measured on
the non-latched ``statistic``).

Residual model: a filter whose state can follow a sensor bias absorbs the jump it must detect (the
signature decays, :func:`bias_jump_signature`, and the information ``C(a)`` saturates). The pair
differences of plane 1 are zero-mean noise when the sensors are healthy, so the default signature
is ``G = I`` (a jump adds ``nu`` to every innovation from ``theta`` on) and the information grows
without bound; :func:`harmonic_signature` adds in-phase/quadrature terms for zero-output and stuck
sensors under a periodic measured signal. :class:`VarianceGLRDetector` is the GLR for a jump in
the innovation variance (extra noise), which the mean tests see only weakly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import scipy.optimize
import scipy.special
import scipy.stats
from numpy.typing import ArrayLike

from triplex._arrays import (
    MAX_MAGNITUDE,
    BoolArray,
    FloatArray,
    IntArray,
    as_array,
    as_flags,
    as_input,
    check_int,
    check_positive,
)
from triplex.errors import ConfigError, DimensionError, ThresholdError
from triplex.sensors._glrt_kernels import latch_step, mean_glr_step, variance_glr_step

__all__ = [
    "GLRDetector",
    "GLRResult",
    "ThresholdCalibration",
    "VarianceGLRDetector",
    "bias_jump_signature",
    "calibrate_threshold",
    "glr_threshold",
    "harmonic_signature",
    "measurement_fault_signature",
    "state_jump_signature",
    "variance_glr_threshold",
]

_RCOND = 1e-9  # relative singular-value floor under which C(a) is treated as singular


class GLRResult(NamedTuple):
    """Result of one detector update, for ``B`` runs.

    ``statistic`` (B,) is the current ``l(t, theta_hat(t))`` (never latched); ``alarm`` (B,) is
    latched until ``reset``; ``jump_time`` (B,) is the 0-based index of the update at which the
    jump is estimated to begin (kept from the alarming step once alarmed, else the current
    estimate, -1 while no candidate is identifiable); ``jump_size`` (B, p) likewise;
    ``alarm_time`` (B,) is the update index of the alarm or -1.
    """

    statistic: FloatArray
    alarm: BoolArray
    jump_time: IntArray
    jump_size: FloatArray
    alarm_time: IntArray


def _check_window(window: int) -> int:
    """A window is a count of candidate jump times, not a threshold: out of range it is a
    :class:`ConfigError` (not its :class:`ThresholdError` subclass)."""
    if isinstance(window, bool) or not isinstance(window, int | np.integer) or window < 1:
        raise ConfigError(
            f"window: expected an integer >= 1 (a number of candidate jump times), got {window!r}"
        )
    return int(window)


def _innovation_limit(v: FloatArray) -> float:
    """Largest accepted ``|e|``: :data:`MAX_MAGNITUDE` standard deviations of the least
    variable direction of ``V``, so ``e^T V^-1 e`` (and the statistics built from it) stay far
    from overflow. At 1e300 the variance statistic became ``inf - inf`` = NaN and never
    alarmed."""
    return float(MAX_MAGNITUDE * np.sqrt(np.linalg.eigvalsh(v)[0]))


def _covariance(v: ArrayLike, name: str) -> FloatArray:
    a = as_input(v, name, limit=math.inf, runs=False)  # real and finite: no complex, no bool
    if a.ndim == 0:
        a = a.reshape(1, 1)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise DimensionError(f"{name}: expected a scalar or a square matrix (m, m), got {a.shape}")
    if not np.allclose(a, a.T, rtol=1e-10, atol=0.0):
        raise ConfigError(f"{name}: expected a symmetric positive definite matrix, not symmetric")
    try:
        np.linalg.cholesky(a)
    except np.linalg.LinAlgError as e:
        raise ConfigError(
            f"{name}: expected a symmetric positive definite matrix, not positive definite"
        ) from e
    if not np.isfinite(np.linalg.inv(a)).all():  # e.g. 5e-324: positive, its inverse is inf
        raise ConfigError(f"{name}: expected a positive definite matrix with a finite inverse")
    return np.array(a, dtype=np.float64)


class _Streaming:
    """Shared state handling: batch size fixed at the first update, per-run partial reset."""

    window: int
    dim: int
    threshold: float
    innovation_cov: FloatArray
    _limit: float

    def _init_state(self) -> None:
        self._k = 0
        self._batch: int | None = None

    @property
    def max_innovation(self) -> float:
        """Largest ``|e|`` an update accepts: ``1e100 sqrt(lambda_min(V))``, 1e100 standard
        deviations (see :meth:`GLRDetector.update`)."""
        return self._limit

    def _inputs(self, e: ArrayLike) -> FloatArray:
        ea = as_input(e, "e", limit=self._limit)
        if ea.ndim == 1 and self.dim == 1:
            ea = ea[:, None]
        if ea.ndim != 2 or ea.shape[1] != self.dim:
            raise DimensionError(f"e: expected shape (B, {self.dim}), got {ea.shape}")
        if self._batch is None:
            self._allocate(ea.shape[0])
        elif ea.shape[0] != self._batch:
            raise DimensionError(
                f"e: expected {self._batch} runs as in the previous updates, got {ea.shape[0]}"
            )
        return ea

    def _allocate(self, b: int) -> None:
        self._batch = b
        self._start = np.zeros(b, dtype=np.int64)
        self._alarm = np.zeros(b, dtype=bool)
        self._jump_time = np.full(b, -1, dtype=np.int64)
        self._jump_size = np.zeros((b, self._p()))
        self._alarm_time = np.full(b, -1, dtype=np.int64)

    def _p(self) -> int:
        raise NotImplementedError

    @property
    def n_updates(self) -> int:
        """Number of updates since construction or the last full :meth:`reset`."""
        return self._k

    def _latch(self, stat: FloatArray, theta: IntArray, nu: FloatArray) -> GLRResult:
        """Eq. 11's latch, compiled (:func:`~triplex.sensors._glrt_kernels.latch_step`, the
        row function the sensor monitor's step inlines)."""
        jump_time, jump_size = np.empty_like(theta), np.empty_like(nu)
        latch_step(
            self.threshold, self._k, stat, theta, nu, self._alarm, self._jump_time,
            self._jump_size, self._alarm_time, jump_time, jump_size,
        )  # fmt: skip
        self._k += 1
        return GLRResult(
            statistic=stat,
            alarm=self._alarm.copy(),
            jump_time=jump_time,
            jump_size=jump_size,
            alarm_time=self._alarm_time.copy(),
        )

    def _reset_runs(self, mask: ArrayLike | None) -> BoolArray | None:
        if mask is None or self._batch is None:
            self._init_state()
            return None
        m = as_flags(mask, "mask", ndim=1)
        if m.shape[0] != self._batch:
            raise DimensionError(f"mask: expected shape ({self._batch},), got {m.shape}")
        self._start[m] = self._k
        self._alarm[m] = False
        self._jump_time[m] = -1
        self._jump_size[m] = 0.0
        self._alarm_time[m] = -1
        return m


class GLRDetector(_Streaming):
    """Willsky-Jones GLR for a jump of unknown time and size in innovations (eq. 10-11).

    Parameters
    ----------
    window:
        Number ``W`` of most recent candidate jump times (ages ``0..W-1``), ``>= 1``.
    threshold:
        ``epsilon`` of eq. 11, ``> 0``. See :func:`glr_threshold`, :func:`calibrate_threshold`.
    innovation_cov:
        Steady-state innovation covariance ``V``, a scalar or (m, m), positive definite.
    signature:
        Failure signature ``G(a)`` for ages ``a = 0..W-1``, shape (W, m, p), or (W,) when m == 1.
        ``None``: ``G(a) = I_m``, a jump that adds ``nu`` to every innovation from ``theta`` on.
        At young ages where ``C(a)`` has rank below ``p`` (too few samples to identify every
        component) the pseudo-inverse is used: ``l`` is the GLR over the identifiable directions
        (chi-square with ``rank C(a)`` dof under H0, so a ``p``-dof threshold stays conservative)
        and ``jump_size`` the minimum-norm estimate. Ages with ``C(a) = 0`` are not candidates.

    ``update(e)`` takes ``e`` of shape (B,) or (B, m); the batch size is fixed by the first
    update. Alarms latch until :meth:`reset`.

    >>> det = GLRDetector(window=10, threshold=20.0, innovation_cov=1.0)
    >>> for t in range(8):
    ...     r = det.update([0.0 if t < 5 else 5.0])
    >>> bool(r.alarm[0]), int(r.jump_time[0]), float(r.jump_size[0, 0]), int(r.alarm_time[0])
    (True, 5, 5.0, 5)
    """

    def __init__(
        self,
        window: int,
        threshold: float,
        innovation_cov: ArrayLike,
        signature: ArrayLike | None = None,
    ) -> None:
        self.window = _check_window(window)
        self.threshold = check_positive(threshold, "threshold")
        self.innovation_cov = _covariance(innovation_cov, "innovation_cov")
        self._limit = _innovation_limit(self.innovation_cov)
        m = self.innovation_cov.shape[0]
        self.dim = m
        w = self.window
        if signature is None:
            g = np.broadcast_to(np.eye(m), (w, m, m)).copy()
        else:
            g = as_input(signature, "signature", limit=math.inf, runs=False)
            if g.ndim == 1 and m == 1:
                g = g[:, None, None]
            if g.ndim != 3 or g.shape[0] != w or g.shape[1] != m or g.shape[2] < 1:
                raise DimensionError(
                    f"signature: expected shape ({w}, {m}, p) (window, innovation dim, jump dim)"
                    f"{' or (' + str(w) + ',)' if m == 1 else ''}, got {g.shape}"
                )
            g = np.array(g, dtype=np.float64)
        self._g = g
        vinv = np.linalg.inv(self.innovation_cov)
        self._gv = np.einsum("wmp,mn->wpn", g, vinv)  # G(a)^T V^-1, (W, p, m)
        self._info = np.cumsum(np.einsum("wpm,wmq->wpq", self._gv, g), axis=0)  # C(a)
        sv = np.linalg.svd(self._info, compute_uv=False)
        self._rank = np.sum(sv > _RCOND * sv[:, :1], axis=1) * (sv[:, 0] > 0.0)
        self._identifiable = self._rank > 0
        if not self._identifiable.any():
            raise ConfigError(
                "signature: the jump leaves no trace at any age of the window "
                "(information C(a) = 0 for a = 0..W-1)"
            )
        # Pseudo-inverse: at young ages fewer than p directions are identifiable and the GLR
        # maximises the likelihood over the others (l is then chi-square with rank(C(a)) dof).
        self._cinv = np.linalg.pinv(self._info, rcond=_RCOND, hermitian=True)
        # The kernel's tables, reversed over age and candidate-major, the update's two stored
        # twice over (2 W: one loop over the ring, see _glrt_kernels).
        gvr = self._gv[::-1].transpose(2, 1, 0)  # (m, p, W)
        self._gvr = np.ascontiguousarray(np.concatenate([gvr, gvr], axis=2))  # (m, p, 2 W)
        self._cir = np.ascontiguousarray(self._cinv[::-1].transpose(1, 2, 0))  # (p, p, W)
        self._identr = np.ascontiguousarray(self._identifiable[::-1])
        iu = np.triu_indices(self.dof)
        twice = np.where(iu[0] == iu[1], 1.0, 2.0)[:, None]
        ctr = self._cir[iu] * twice  # (p (p + 1) / 2, W)
        self._ctr = np.ascontiguousarray(np.concatenate([ctr, ctr], axis=1))  # (.., 2 W)
        self._init_state()

    @property
    def dof(self) -> int:
        """Dimension ``p`` of the jump ``nu`` (degrees of freedom of ``l`` for one candidate)."""
        return int(self._g.shape[2])

    def _p(self) -> int:
        return self.dof

    @property
    def signature(self) -> FloatArray:
        """The failure signature ``G(a)``, shape (W, m, p) (a copy)."""
        return self._g.copy()

    @property
    def information(self) -> FloatArray:
        """``C(a) = sum_{i<=a} G(i)^T V^-1 G(i)``, shape (W, p, p) (a copy)."""
        return self._info.copy()

    @property
    def min_age(self) -> int:
        """Smallest age (samples since the jump, minus one) at which a jump is a candidate."""
        return int(np.argmax(self._identifiable))

    @property
    def rank(self) -> IntArray:
        """Rank of ``C(a)`` for each age, (W,): ages with rank ``p`` identify the whole jump."""
        return np.asarray(self._rank, dtype=np.int64)

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Forget everything (``mask=None``: also the batch size and the update count), or only
        the runs where the boolean ``mask`` (B,) is true (their window restarts empty)."""
        m = self._reset_runs(mask)
        if m is not None:
            self._d[m] = 0.0

    def _allocate(self, b: int) -> None:
        super()._allocate(b)
        self._d = np.zeros((b, self.dof, self.window))  # component-major ring (_glrt_kernels)

    def update(self, e: ArrayLike) -> GLRResult:
        """Add the innovations ``e`` (B,) or (B, m) of one step; return the test's result.

        ``e`` holds real numbers (not bool, complex, object or strings: :class:`DimensionError`)
        for at least one run; NaN, infinity and ``|e| >`` :attr:`max_innovation` are a
        :class:`NonFiniteError` (a NaN would stay in the window's sums for ``W`` steps). A
        refused update changes nothing: the detector goes on as if it had not been called."""
        ea = np.ascontiguousarray(self._inputs(e))
        b = ea.shape[0]
        stat, theta, nu = np.empty(b), np.empty(b, dtype=np.int64), np.empty((b, self.dof))
        mean_glr_step(
            self._d,
            ea,
            self._gvr,
            self._cir,
            self._ctr,
            self._identr,
            self._start,
            self._k,
            stat,
            theta,
            nu,
        )
        return self._latch(stat, theta, nu)


class VarianceGLRDetector(_Streaming):
    """GLR for a jump of the innovation covariance from ``V`` to ``lambda V`` (extra noise).

    For a candidate with ``n = m (a + 1)`` scalar samples and ``s = sum e^T V^-1 e``,
    ``lambda_hat = s / n`` and ``l = n (lambda_hat - 1 - ln lambda_hat)`` for ``lambda_hat > 1``
    (0 otherwise: only increases are tested). ``jump_size`` (B, 1) is ``lambda_hat``. Cost O(W)
    per step. :func:`variance_glr_threshold` gives the exact per-candidate quantile.

    >>> det = VarianceGLRDetector(window=50, threshold=15.0, innovation_cov=1.0)
    >>> x = np.random.default_rng(0).standard_normal(60)
    >>> for t in range(60):
    ...     r = det.update([x[t] * (1.0 if t < 30 else 4.0)])
    >>> bool(r.alarm[0]), 28 <= int(r.jump_time[0]) <= 32
    (True, True)
    """

    def __init__(self, window: int, threshold: float, innovation_cov: ArrayLike) -> None:
        self.window = _check_window(window)
        self.threshold = check_positive(threshold, "threshold")
        self.innovation_cov = _covariance(innovation_cov, "innovation_cov")
        self._limit = _innovation_limit(self.innovation_cov)
        self.dim = self.innovation_cov.shape[0]
        self._vinv = np.linalg.inv(self.innovation_cov)
        self._init_state()

    def _p(self) -> int:
        return 1

    def reset(self, mask: ArrayLike | None = None) -> None:
        """As :meth:`GLRDetector.reset`."""
        m = self._reset_runs(mask)
        if m is not None:
            self._s[m] = 0.0

    def _allocate(self, b: int) -> None:
        super()._allocate(b)
        self._s = np.zeros((b, self.window))
        self._hint = np.full(b, -1, dtype=np.int64)  # the kernel's pruning hint (no bits)

    def update(self, e: ArrayLike) -> GLRResult:
        """Add the innovations ``e`` (B,) or (B, m) of one step; return the test's result
        (the inputs are checked as in :meth:`GLRDetector.update`)."""
        ea = np.ascontiguousarray(self._inputs(e))
        b = ea.shape[0]
        stat, theta, lam = np.empty(b), np.empty(b, dtype=np.int64), np.empty(b)
        variance_glr_step(
            self._s, ea, self._vinv, self._start, self._k, self._hint, stat, theta, lam
        )
        return self._latch(stat, theta, lam[:, None])


def glr_threshold(false_alarm: float, dof: int = 1) -> float:
    """Chi-square quantile: the ``epsilon`` with ``P(l >= epsilon) = false_alarm`` under H0 for
    ONE candidate jump time (``dof`` = dimension of the jump). The maximum over a window of ``W``
    candidates exceeds it more often, at most ``W * false_alarm`` per step (Bonferroni), so
    ``glr_threshold(alpha / W, dof)`` bounds the per-step rate by ``alpha``.

    >>> round(glr_threshold(1e-3, 1), 2)
    10.83
    """
    a = check_positive(false_alarm, "false_alarm")
    if a >= 1.0:
        raise ThresholdError(f"false_alarm: expected a probability in (0, 1), got {false_alarm!r}")
    p = check_int(dof, "dof", 1)
    return float(scipy.stats.chi2.isf(a, p))


def variance_glr_threshold(false_alarm: float, max_samples: int) -> float:
    """Smallest threshold for :class:`VarianceGLRDetector` whose exact per-candidate tail under H0
    is at most ``false_alarm`` for every candidate of ``1..max_samples`` scalar samples
    (``window * m``). Exact: ``s`` is chi-square with ``n`` degrees of freedom.

    >>> 8.0 < variance_glr_threshold(1e-3, 50) < 10.0
    True
    """
    a = check_positive(false_alarm, "false_alarm")
    if a >= 1.0:
        raise ThresholdError(f"false_alarm: expected a probability in (0, 1), got {false_alarm!r}")
    nmax = check_int(max_samples, "max_samples", 1)
    n = np.arange(1, nmax + 1, dtype=np.float64)

    def worst_tail(eps: float) -> float:
        # lambda* > 1 solving lambda - 1 - ln(lambda) = eps / n (Lambert W, branch -1)
        lam = -scipy.special.lambertw(-np.exp(-1.0 - eps / n), -1).real
        return float(np.max(scipy.stats.chi2.sf(n * lam, n))) - a

    hi = 10.0
    while worst_tail(hi) > 0.0:
        hi *= 2.0
    return float(scipy.optimize.brentq(worst_tail, 1e-6, hi, xtol=1e-10, rtol=1e-12))


def bias_jump_signature(phi: ArrayLike, h: ArrayLike, k: ArrayLike, window: int) -> FloatArray:
    """Signature of a sensor bias step in the innovations of a steady-state filter, (W, m, m).

    ``G(a) = I - H Phi F(a-1)``, ``F(a) = K G(a) + Phi F(a-1)``, ``F(-1) = 0`` (Willsky & Jones),
    with ``K`` the update gain (x_post = x_prior + K e). If the filter's state can follow a bias,
    ``G(a)`` decays to zero.

    >>> g = bias_jump_signature([[1.0]], [[1.0]], [[0.5]], 3)
    >>> g[:, 0, 0].tolist()
    [1.0, 0.5, 0.25]
    """
    w = _check_window(window)
    m = as_array(h, "h", ndim=2).shape[0]
    return measurement_fault_signature(phi, h, k, np.broadcast_to(np.eye(m), (w, m, m)))


def measurement_fault_signature(
    phi: ArrayLike, h: ArrayLike, k: ArrayLike, raw: ArrayLike
) -> FloatArray:
    """Innovation signature of an additive measurement fault ``f(a) = raw(a) nu`` seen through a
    steady-state filter, (W, m, p): ``G(a) = raw(a) - H Phi F(a-1)``,
    ``F(a) = K G(a) + Phi F(a-1)``. ``raw`` (W, m, p) is e.g. :func:`harmonic_signature`; with
    ``raw = I`` this is :func:`bias_jump_signature`.

    >>> raw = harmonic_signature(3, 1.0, bias=False, ramp=True)  # f(a) = a nu
    >>> measurement_fault_signature([[1.0]], [[1.0]], [[0.5]], raw)[:, 0, 0].tolist()
    [0.0, 1.0, 1.5]
    """
    f_, h_, k_ = _phk(phi, h, k)
    r = as_array(raw, "raw", ndim=3)
    if r.shape[1] != h_.shape[0]:
        raise DimensionError(f"raw: expected shape (W, {h_.shape[0]}, p), got {r.shape}")
    w, m, p = r.shape
    g = np.zeros((w, m, p))
    f_prev = np.zeros((f_.shape[0], p))
    for a in range(w):
        g[a] = r[a] - h_ @ f_ @ f_prev
        f_prev = k_ @ g[a] + f_ @ f_prev
    return g


def state_jump_signature(phi: ArrayLike, h: ArrayLike, k: ArrayLike, window: int) -> FloatArray:
    """Signature of a state jump ``x(theta) += nu`` for a steady-state filter, (W, m, n).

    ``G(a) = H (Phi^a - Phi F(a-1))``, ``F(a) = K G(a) + Phi F(a-1)``, ``F(-1) = 0``.

    >>> g = state_jump_signature([[1.0]], [[1.0]], [[0.5]], 3)
    >>> g[:, 0, 0].tolist()
    [1.0, 0.5, 0.25]
    """
    f_, h_, k_ = _phk(phi, h, k)
    w = _check_window(window)
    n = f_.shape[0]
    g = np.zeros((w, h_.shape[0], n))
    f_prev = np.zeros((n, n))
    phi_a = np.eye(n)
    for a in range(w):
        g[a] = h_ @ (phi_a - f_ @ f_prev)
        f_prev = k_ @ g[a] + f_ @ f_prev
        phi_a = f_ @ phi_a
    return g


def _phk(phi: ArrayLike, h: ArrayLike, k: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    f_ = as_array(phi, "phi", ndim=2)
    if f_.shape[0] != f_.shape[1]:
        raise DimensionError(f"phi: expected a square matrix (n, n), got {f_.shape}")
    n = f_.shape[0]
    h_ = as_array(h, "h", ndim=2, last=n)
    k_ = as_array(k, "k", ndim=2, last=h_.shape[0])
    if k_.shape[0] != n:
        raise DimensionError(f"k: expected shape ({n}, {h_.shape[0]}), got {k_.shape}")
    return f_, h_, k_


def harmonic_signature(
    window: int,
    dt: float,
    frequencies: Sequence[float] = (),
    *,
    bias: bool = True,
    ramp: bool = False,
) -> FloatArray:
    """Signature (W, 1, p) for a scalar innovation: a step, a ramp and sinusoids.

    Columns, in order: ``1`` (if ``bias``), ``a`` (if ``ramp``; the jump size is then per sample),
    then ``cos(w a dt), sin(w a dt)`` for each angular frequency ``w`` (rad/s) in
    ``frequencies``. A sinusoid that starts at ``theta`` with unknown amplitude and phase is
    ``nu_c cos(w a dt) + nu_s sin(w a dt)`` in the age ``a``: the phase at ``theta`` is absorbed by
    the unknown ``nu``, so the statistic is the same as with absolute time. A zero-output sensor
    under a periodic measured signal, and a stuck one, produce exactly such a jump.

    >>> harmonic_signature(3, 0.25, [np.pi])[:, 0, :].round(12).tolist()
    [[1.0, 1.0, 0.0], [1.0, 0.707106781187, 0.707106781187], [1.0, 0.0, 1.0]]
    """
    w = _check_window(window)
    step = check_positive(dt, "dt")
    a = np.arange(w, dtype=np.float64)
    cols: list[FloatArray] = []
    if bias:
        cols.append(np.ones(w))
    if ramp:
        cols.append(a.copy())
    for i, om in enumerate(frequencies):
        omega = check_positive(om, f"frequencies[{i}]")
        cols += [np.cos(omega * a * step), np.sin(omega * a * step)]
    if not cols:
        raise ConfigError("harmonic_signature: expected bias, ramp or at least one frequency")
    return np.stack(cols, axis=-1)[:, None, :]


class ThresholdCalibration(NamedTuple):
    """Result of :func:`calibrate_threshold`.

    ``threshold`` is the empirical ``1 - false_alarm`` quantile of the per-step statistic under
    H0; ``n_samples`` the number of (correlated) steps it rests on; ``per_candidate`` the
    threshold with ``false_alarm`` per candidate, ``bonferroni`` the one with ``false_alarm / W``
    per candidate (an upper bound of the per-step rate), both for the mean GLR (chi-square) or the
    variance GLR (exact).
    """

    threshold: float
    false_alarm: float
    n_samples: int
    per_candidate: float
    bonferroni: float


def calibrate_threshold(
    detector: GLRDetector | VarianceGLRDetector,
    false_alarm: float,
    *,
    n_runs: int = 2000,
    n_steps: int | None = None,
    seed: int | np.random.SeedSequence = 0,
    chunk: int = 2000,
) -> ThresholdCalibration:
    """Monte Carlo threshold for a wanted per-step false-alarm rate of ``detector``'s test.

    Simulates ``n_runs`` runs of white Gaussian innovations with the detector's covariance for
    ``n_steps`` steps (default ``2 W``), keeps the statistic of every step whose window is full and
    returns its ``1 - false_alarm`` quantile. The detector passed in is not modified (a fresh one
    with the same window, covariance and signature is used). Requires at least 10 expected
    exceedances (``n_samples * false_alarm >= 10``).

    >>> det = GLRDetector(window=10, threshold=1.0, innovation_cov=1.0)
    >>> cal = calibrate_threshold(det, 0.01, n_runs=500, seed=1)
    >>> cal.per_candidate < cal.threshold < cal.bonferroni
    True
    """
    a = check_positive(false_alarm, "false_alarm")
    if a >= 1.0:
        raise ThresholdError(f"false_alarm: expected a probability in (0, 1), got {false_alarm!r}")
    runs = check_int(n_runs, "n_runs", 1)
    w = detector.window
    steps = 2 * w if n_steps is None else check_int(n_steps, "n_steps", w)
    size = check_int(chunk, "chunk", 1)
    n_samples = runs * (steps - w + 1)
    if n_samples * a < 10.0:
        raise ConfigError(
            f"n_runs, n_steps: {n_samples} samples give fewer than 10 expected exceedances of "
            f"false_alarm={a}; raise n_runs or n_steps"
        )
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    n_chunks = -(-runs // size)
    chol = np.linalg.cholesky(detector.innovation_cov)
    stats: list[FloatArray] = []
    for c, child in enumerate(ss.spawn(n_chunks)):
        rng = np.random.default_rng(child)
        b = min(size, runs - c * size)
        fresh = _fresh(detector)
        for t in range(steps):
            e = rng.standard_normal((b, detector.dim)) @ chol.T
            r = fresh.update(e)
            if t >= w - 1:
                stats.append(r.statistic)
    allstats = np.concatenate(stats)
    thr = float(np.quantile(allstats, 1.0 - a, method="higher"))
    if isinstance(detector, GLRDetector):
        per, bon = glr_threshold(a, detector.dof), glr_threshold(a / w, detector.dof)
    else:
        per = variance_glr_threshold(a, w * detector.dim)
        bon = variance_glr_threshold(a / w, w * detector.dim)
    return ThresholdCalibration(thr, a, int(allstats.size), per, bon)


def _fresh(detector: GLRDetector | VarianceGLRDetector) -> GLRDetector | VarianceGLRDetector:
    if isinstance(detector, GLRDetector):
        return GLRDetector(
            detector.window, detector.threshold, detector.innovation_cov, detector.signature
        )
    return VarianceGLRDetector(detector.window, detector.threshold, detector.innovation_cov)
