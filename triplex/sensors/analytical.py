"""Plane 1's analytical fourth sensor: ``Delta`` from the measured force and the command alone.

The plant's force balance (eq. 1-2) ``F_t = k_p Delta + c_p Delta' + U`` holds whatever the
disturbance ``F_d``: ``F_d`` moves the raft, but the mount's force is fixed by its deflection
and the actuator's. With ``D(s) = k_p + c_p s``, ``B(s)`` the second-order Butterworth filter
through which ``F_t`` is measured (``f_meas``) and ``S(s) = 1/((tau s + 1)(tau_f s + 1))`` the
servo (:func:`triplex.system.config.servo_response`) from the channel's command ``c`` to ``U``::

    B Delta = f_meas / D - (B S / D) c                                   (A1)

``1/D`` is a first-order lag (pole ``k_p / c_p`` = 628 rad/s), ``B S / D`` strictly proper:
both are stable, so the estimate needs no sensor word, no model of ``F_d`` and no start-up
observer (plant, filters and servo all start at rest). The estimate is of ``B Delta`` (the
sensors' ``Delta`` as the force filter sees it), so each sensor's reading goes through the same
``B``: the residual of sensor ``j`` is ``r_j = B y_j - B Delta_hat`` (m). A healthy sensor's
residual is its noise through ``B`` plus the model error; a bias ``b`` adds ``b`` (``B(0) = 1``).

**Why this and not a Kalman filter on the whole plant.** A Kalman filter on
``[Delta, Delta', U, f]`` with ``F_d`` unknown needs a model of ``F_d`` (its harmonics, the
manoeuvre) and the sensors to correct it; (A1) is the same information without either: the
measured force eliminates ``F_d`` exactly (the brief's "F_t measured eliminates it"), and the
remaining dynamics are known and stable, so the "filter" is the open-loop model (a Kalman
filter with zero process noise on ``F_d``-free states converges to it). What is left unknown
is the model error (the servo's lane tolerances, its substep hold, the lane loss); it is slow
and common to the three residuals, and :class:`AnalyticalSensor` feeds each residual to a
one-state Kalman filter (a slowly varying offset, process noise ``offset_process_noise``) whose
innovations go to the same GLR tests as the pair differences.

Discretisation: the command is a DAC word held over the frame (zero-order hold, exact); the
force and the readings are samples of continuous signals, discretised with a first-order hold
(exact for piecewise-linear signals, error ``O((omega dt)^2)`` relative to the deviation of
``B`` and ``1/D`` from their static gains).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.signal
from numpy.typing import ArrayLike

from triplex._arrays import (
    BoolArray,
    FloatArray,
    IntArray,
    as_flags,
    as_input,
    check_int,
    check_positive,
)
from triplex.errors import ConfigError, DimensionError
from triplex.sensors.glrt import (
    GLRDetector,
    VarianceGLRDetector,
    harmonic_signature,
    measurement_fault_signature,
)
from triplex.sensors.kalman import KalmanFilter, steady_state_filter

__all__ = ["AnalyticalCheck", "AnalyticalModel", "AnalyticalResult", "AnalyticalSensor"]

_Matrices = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


@dataclass(frozen=True)
class AnalyticalModel:
    """The plant, force filter and servo the analytical sensor models (eq. 1-2).

    ``k_p`` (N/m), ``c_p`` (N s/m) the mount; ``filter_hz`` the Butterworth corner of the force
    measurement; ``tau``, ``tau_fast`` (s) the servo's poles; ``dt`` (s) the frame.
    """

    k_p: float
    c_p: float
    filter_hz: float
    tau: float
    tau_fast: float
    dt: float

    def __post_init__(self) -> None:
        for name in ("k_p", "c_p", "filter_hz", "tau", "dt"):
            check_positive(getattr(self, name), name)
        if not (math.isfinite(self.tau_fast) and self.tau_fast >= 0.0):
            raise ConfigError(f"tau_fast: expected a time >= 0 (s), got {self.tau_fast!r}")
        if self.filter_hz >= 0.5 / self.dt:
            raise ConfigError(
                f"filter_hz: expected a corner below Nyquist {0.5 / self.dt} Hz, "
                f"got {self.filter_hz}"
            )

    def _discrete(self, num: FloatArray, den: FloatArray, method: str) -> _Matrices:
        a, b, c, d = scipy.signal.tf2ss(num, den)
        ad, bd, cd, dd, _ = scipy.signal.cont2discrete((a, b, c, d), self.dt, method=method)
        return (np.asarray(ad), np.asarray(bd)[:, 0], np.asarray(cd)[0], float(dd[0, 0]))  # type: ignore[return-value]

    def matrices(self) -> tuple[_Matrices, _Matrices, _Matrices]:
        """``(reading, force, command)`` discrete systems ``(A, b, c, d)``: ``B`` (first-order
        hold), ``1/D`` (first-order hold) and ``B S / D`` (zero-order hold)."""
        wf = 2.0 * math.pi * self.filter_hz
        b_den = np.array([1.0, math.sqrt(2.0) * wf, wf * wf])
        d_den = np.array([self.c_p, self.k_p])
        s_den = np.polymul([self.tau, 1.0], [self.tau_fast, 1.0])
        if self.tau_fast == 0.0:
            s_den = np.array([self.tau, 1.0])
        reading = self._discrete(np.array([wf * wf]), b_den, "foh")
        force = self._discrete(np.array([1.0]), d_den, "foh")
        command = self._discrete(
            np.array([wf * wf]), np.polymul(np.polymul(b_den, s_den), d_den), "zoh"
        )
        return reading, force, command


class AnalyticalSensor:
    """Batched (A1): per run, ``B Delta_hat`` and the residuals of three readings against it.

    :meth:`update` takes this frame's readings ``y`` (B, 3), measured force ``f_meas`` (B,) and
    the command of the previous frame ``command`` (B,) (the one the servo followed up to this
    sample) and returns the residuals ``B y_j - B Delta_hat`` (B, 3) (m).
    """

    def __init__(self, model: AnalyticalModel) -> None:
        if not isinstance(model, AnalyticalModel):
            raise ConfigError(f"model: expected an AnalyticalModel, got {type(model).__name__}")
        self.model = model
        self._reading, self._force, self._command = model.matrices()
        self._batch: int | None = None

    def _allocate(self, b: int) -> None:
        self._batch = b
        self._xy = np.zeros((b, 3, self._reading[0].shape[0]))
        self._xf = np.zeros((b, self._force[0].shape[0]))
        self._xc = np.zeros((b, self._command[0].shape[0]))

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Back to rest (all runs, or those where ``mask`` (B,) is true)."""
        if mask is None or self._batch is None:
            self._batch = None
            return
        m = as_flags(mask, "mask", ndim=1)
        if m.shape[0] != self._batch:
            raise DimensionError(f"mask: expected shape ({self._batch},), got {m.shape}")
        self._xy[m] = 0.0
        self._xf[m] = 0.0
        self._xc[m] = 0.0

    def estimate(self, f_meas: FloatArray, command: FloatArray) -> FloatArray:
        """``B Delta_hat`` (B,) at this sample; advances the force and command states."""
        ac, bc, cc, _ = self._command
        self._xc = self._xc @ ac.T + command[:, None] * bc
        af, bf, cf, df = self._force
        est = self._xf @ cf + df * f_meas - self._xc @ cc
        self._xf = self._xf @ af.T + f_meas[:, None] * bf
        return np.asarray(est)

    def filtered(self, y: FloatArray) -> FloatArray:
        """``B y`` (B, 3) at this sample; advances the readings' filter states."""
        a, b, c, d = self._reading
        out = self._xy @ c + d * y
        self._xy = self._xy @ a.T + y[:, :, None] * b
        return np.asarray(out)

    def update(self, y: ArrayLike, f_meas: ArrayLike, command: ArrayLike) -> FloatArray:
        """Residuals ``B y_j - B Delta_hat`` (B, 3) of this frame (see the class docstring)."""
        ya = as_input(y, "y", ndim=2, last=3)
        fa = as_input(f_meas, "f_meas", ndim=1)
        ca = as_input(command, "command", ndim=1)
        b = ya.shape[0]
        if fa.shape[0] != b or ca.shape[0] != b:
            raise DimensionError(
                f"f_meas, command: expected shape ({b},) as y's runs, got {fa.shape}, {ca.shape}"
            )
        if self._batch is None:
            self._allocate(b)
        elif b != self._batch:
            raise DimensionError(f"y: expected {self._batch} runs, got {b}")
        est = self.estimate(fa, ca)
        return self.filtered(ya) - est[:, None]


class AnalyticalResult(NamedTuple):
    """One :meth:`AnalyticalCheck.update` for ``B`` runs (arrays (B, 3), one column a sensor).

    ``residual`` ``B y_j - B Delta_hat`` (m); ``statistic`` the mean GLR statistic over its
    threshold (>= 1 exceeds); ``alarm`` the mean or the variance test exceeds its threshold at
    this step (never while the sensor is not ``testable``); ``variance_statistic`` the variance
    GLR's over its threshold (0 without the variance test); ``jump_time`` the GLR's estimate of
    the update at which the exceeding test's jump began; ``testable`` the residual is judged at
    this step (see :class:`AnalyticalCheck`); ``confirmed`` it alarms with a jump at least
    ``min_age`` updates old (the other residuals have had that long to show the same jump: a
    common shift); ``quiet`` it is testable and both its statistics are below ``quiet`` times
    their thresholds (consistent with no jump at all)."""

    residual: FloatArray
    statistic: FloatArray
    variance_statistic: FloatArray
    alarm: BoolArray
    jump_time: IntArray
    testable: BoolArray
    confirmed: BoolArray
    quiet: BoolArray


class AnalyticalCheck:
    """Each sensor's reading against the analytical sensor: (A1) and the GLR tests (eq. 10-11).

    The residual ``r_j`` of sensor ``j`` goes, as a pair difference does, through a one-state
    Kalman filter (an offset, process noise ``offset_noise`` per step; 0: the offset is known
    to be zero) and a mean GLR (a step) and a variance GLR on its innovations. A healthy
    residual is the reading's noise through ``B``: its variance is ``(noise_std**2 +
    lsb**2 / 12) sum h_B**2`` (``h_B`` the impulse response of the discrete ``B``), which the
    variance test uses; its low-frequency content, which a step over the window collects, is
    ``noise_std**2 + lsb**2 / 12`` (``B(0) = 1``), which the mean test uses. The noise is
    coloured, so these tests are not calibrated by the chi-square laws: their thresholds are
    measured (:class:`~triplex.sensors.monitor.SensorMonitorConfig`).

    A residual is ``testable`` from update ``after`` on (the start-up transient from rest, when
    ``Delta`` leaves the sensors' range, lies before it), while none of the sensor's last
    ``settle`` readings was at or beyond ``range_limit`` together with another sensor's (a
    clipped reading is not ``Delta``, and ``B``'s memory carries it for a few samples; a
    reading at the rail while the two others are within range is the sensor's own fault, or
    ``Delta`` within the noise of the rail, a clipping of a few LSB: it stays testable, else a
    noisy sensor that reaches the rail every vibration period is never located), and while
    the caller does not say the model is out of use (``inhibit``: a servo lane miscompares,
    :class:`~triplex.system.channel.Channel`), nor for ``hold`` updates after (a lane shut
    down, the servo's remaining lanes follow the model again). An untestable residual enters
    the tests as 0 and never alarms.
    """

    def __init__(
        self, model: AnalyticalModel, *, window: int, threshold: float,
        variance_threshold: float, variance_test: bool, noise_var: float, offset_noise: float,
        range_limit: float, settle: int, after: int, hold: int, min_age: int, quiet: float,
    ) -> None:  # fmt: skip
        self.sensor = AnalyticalSensor(model)
        a, b, c, d = self.sensor._reading
        h, x = np.empty(4096), np.zeros(a.shape[0])
        for i in range(h.size):
            h[i] = x @ c + d * (1.0 if i == 0 else 0.0)
            x = a @ x + b * (1.0 if i == 0 else 0.0)
        self.short_var = float(noise_var * np.sum(h * h))
        self.long_var = float(noise_var * np.sum(h) ** 2)
        self.threshold = check_positive(threshold, "analytical_threshold")
        self.variance_threshold = check_positive(
            variance_threshold, "analytical_variance_threshold"
        )
        self.variance_test = bool(variance_test)
        self.range_limit = float(range_limit)
        self.settle = check_int(settle, "analytical_settle", 0)
        self.after = check_int(after, "analytical_after", 0)
        self.hold = check_int(hold, "analytical_hold", 0)
        self.min_age = check_int(min_age, "analytical_min_age", 0)
        self.quiet = check_positive(quiet, "analytical_quiet")
        raw = harmonic_signature(window, model.dt, (), bias=True)
        if offset_noise > 0.0:
            ss = steady_state_filter([[1.0]], [[1.0]], [[offset_noise]], [[self.short_var]])
            p0, sig = ss.P_post, measurement_fault_signature([[1.0]], [[1.0]], ss.K, raw)
        else:
            p0, sig = np.zeros((1, 1)), raw
        self._offset = offset_noise > 0.0
        self._filter_args = ([[1.0]], [[1.0]], [[offset_noise]], [[self.short_var]], p0)
        self._make_filter = KalmanFilter
        self._glr = GLRDetector(window, self.threshold, self.long_var, sig)
        self._var = VarianceGLRDetector(window, self.variance_threshold, self.short_var)
        self._batch: int | None = None
        self._k = 0

    def _allocate(self, b: int) -> None:
        if self._offset:
            f, h, q, r, p0 = self._filter_args
            self._kf = self._make_filter(f, h, q, r, P0=p0, batch=3 * b)
        self._clear = np.full((b, 3), self.settle, dtype=np.int64)  # in-range readings in a row
        self._calm = np.full(b, self.hold, dtype=np.int64)  # updates since the last inhibit
        self._batch = b

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Back to rest (all runs, or those where ``mask`` (B,) is true)."""
        self.sensor.reset(mask)
        if mask is None or self._batch is None:
            self._glr.reset()
            self._var.reset()
            self._batch = None
            self._k = 0
            return
        m = as_flags(mask, "mask", ndim=1)
        m3 = np.repeat(m, 3)
        if self._offset:
            self._kf.reset(m3)
        self._glr.reset(m3)
        self._var.reset(m3)
        self._clear[m] = self.settle
        self._calm[m] = self.hold

    def update(
        self, y: FloatArray, f_meas: ArrayLike, command: ArrayLike, inhibit: ArrayLike | None,
        k: IntArray,
    ) -> AnalyticalResult:  # fmt: skip
        """The residuals of this frame's readings ``y`` (B, 3) and their tests; ``k`` (B,) is
        each run's update count since its last reset (``after`` applies to it)."""
        r = self.sensor.update(y, f_meas, command)
        b = r.shape[0]
        if self._batch is None:
            self._allocate(b)
        out = np.abs(y) >= self.range_limit if self.range_limit > 0.0 else np.zeros_like(y, bool)
        # a reading at the rail alone (the others within range) is the sensor's, not
        # Delta's: it stays testable (its residual is what locates it)
        clipped = out & (np.count_nonzero(out, axis=1) >= 2)[:, None]
        self._clear = np.where(clipped, 0, self._clear + 1)
        if inhibit is not None:
            self._calm = np.where(as_flags(inhibit, "inhibit", ndim=1), 0, self._calm + 1)
        else:
            self._calm = self._calm + 1
        ok = (self._clear > self.settle) & ((k >= self.after) & (self._calm > self.hold))[:, None]
        if self._offset:
            self._kf.predict()
            e = self._kf.update(np.where(ok, r, self._kf.x.reshape(b, 3)).reshape(-1, 1)).y
        else:  # the filter with no offset to follow: x = 0, K = 0, innovations = r exactly
            e = np.where(ok, r, 0.0).reshape(-1, 1)
        rm = self._glr.update(e)
        stat = rm.statistic.reshape(b, 3)
        alarm = stat >= self.threshold
        jump = rm.jump_time.reshape(b, 3)
        vstat = np.zeros((b, 3))
        if self.variance_test:
            rv = self._var.update(e)
            vstat = rv.statistic.reshape(b, 3) / self.variance_threshold
            vex = vstat >= 1.0
            jump = np.where(vex & ~alarm, rv.jump_time.reshape(b, 3), jump)
            alarm = alarm | vex
        ratio = stat / self.threshold
        alarm &= ok
        self._k += 1
        return AnalyticalResult(
            residual=r, statistic=ratio, variance_statistic=vstat, alarm=alarm, jump_time=jump,
            testable=ok, confirmed=alarm & (self._k - 1 - jump >= self.min_age),
            quiet=ok & (ratio < self.quiet) & (vstat < self.quiet),
        )  # fmt: skip
