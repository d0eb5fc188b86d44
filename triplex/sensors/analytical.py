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
from typing import Any, NamedTuple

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
from triplex.sensors._analytical_kernels import estimate_rows, filtered_rows, residual_rows
from triplex.sensors._plane1_kernels import analytical_rows
from triplex.sensors.glrt import (
    GLRDetector,
    VarianceGLRDetector,
    harmonic_signature,
    measurement_fault_signature,
)
from triplex.sensors.kalman import steady_state_filter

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


def _contiguous(m: _Matrices) -> _Matrices:
    """A system ``(A, b, c, d)`` with C-contiguous float64 arrays (the compiled filters')."""
    a, b, c, d = m
    f = np.ascontiguousarray
    return f(a, dtype=np.float64), f(b, dtype=np.float64), f(c, dtype=np.float64), d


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
        self._reading, self._force, self._command = (_contiguous(m) for m in model.matrices())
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
        """``B Delta_hat`` (B,) at this sample; advances the force and command states (row by
        row, :mod:`triplex.sensors._analytical_kernels`)."""
        af, bf, cf, df = self._force
        ac, bc, cc, _ = self._command
        c = np.ascontiguousarray
        out = np.empty(self._batch or 0)
        estimate_rows(0, out.shape[0], self._xf, self._xc, af, bf, cf, float(df), ac, bc, cc,
                      c(f_meas, dtype=np.float64), c(command, dtype=np.float64), out)  # fmt: skip
        return out

    def filtered(self, y: FloatArray) -> FloatArray:
        """``B y`` (B, 3) at this sample; advances the readings' filter states."""
        a, b, c_, d = self._reading
        out = np.empty((self._batch or 0, 3))
        filtered_rows(0, out.shape[0], self._xy, a, b, c_, float(d),
                      np.ascontiguousarray(y, dtype=np.float64), out)  # fmt: skip
        return out

    def update(self, y: ArrayLike, f_meas: ArrayLike, command: ArrayLike) -> FloatArray:
        """Residuals ``B y_j - B Delta_hat`` (B, 3) of this frame (see the class docstring)."""
        return self._advance(*self._inputs(y, f_meas, command))

    def _inputs(
        self, y: ArrayLike, f_meas: ArrayLike, command: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`update`'s inputs, checked (nothing changes if one is refused)."""
        ya = as_input(y, "y", ndim=2, last=3)
        fa = as_input(f_meas, "f_meas", ndim=1)
        ca = as_input(command, "command", ndim=1)
        b = ya.shape[0]
        if fa.shape[0] != b or ca.shape[0] != b:
            raise DimensionError(
                f"f_meas, command: expected shape ({b},) as y's runs, got {fa.shape}, {ca.shape}"
            )
        if self._batch is not None and b != self._batch:
            raise DimensionError(f"y: expected {self._batch} runs, got {b}")
        return ya, fa, ca

    def _advance(self, ya: FloatArray, fa: FloatArray, ca: FloatArray) -> FloatArray:
        if self._batch is None:
            self._allocate(ya.shape[0])
        a, b, c_, d = self._reading
        af, bf, cf, df = self._force
        ac, bc, cc, _ = self._command
        c = np.ascontiguousarray
        out = np.empty((ya.shape[0], 3))
        residual_rows(
            0, out.shape[0], self._xy, self._xf, self._xc, a, b, c_, float(d), af, bf, cf,
            float(df), ac, bc, cc, c(ya, dtype=np.float64), c(fa, dtype=np.float64),
            c(ca, dtype=np.float64), out,
        )  # fmt: skip
        return out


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
        self._p0 = float(p0[0, 0])  # each residual's offset filter starts at x = 0, P = p0
        self._params = (
            self.threshold, self.variance_threshold, self.variance_test, self.range_limit,
            self.settle, self.after, self.hold, self.min_age, self.quiet, self._offset,
            float(offset_noise), self.short_var,
        )  # fmt: skip
        self._glr = GLRDetector(window, self.threshold, self.long_var, sig)
        self._var = VarianceGLRDetector(window, self.variance_threshold, self.short_var)
        self._tables = (
            self._glr._gvr,
            self._glr._cir,
            self._glr._ctr,
            self._glr._identr,
            self._var._vinv,
        )
        self._batch: int | None = None
        self._k = 0

    def _allocate(self, b: int) -> None:
        self._clear = np.full((b, 3), self.settle, dtype=np.int64)  # in-range readings in a row
        self._calm = np.full(b, self.hold, dtype=np.int64)  # updates since the last inhibit
        self._offset_x = np.zeros((b, 3))  # each residual's offset filter (if offset_noise)
        self._offset_p = np.full((b, 3), self._p0)
        self._glr._allocate(3 * b)
        self._var._allocate(3 * b)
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
        self._offset_x[m] = 0.0
        self._offset_p[m] = self._p0
        self._glr.reset(m3)
        self._var.reset(m3)
        self._clear[m] = self.settle
        self._calm[m] = self.hold

    def _residual(
        self, y: FloatArray, f_meas: ArrayLike, command: ArrayLike, inhibit: ArrayLike | None
    ) -> tuple[FloatArray, FloatArray, BoolArray]:
        """This frame's readings (B, 3, checked), residuals (B, 3) and inhibit flags (B,),
        inputs checked first
        (a refused update changes nothing); the state allocated at the first update."""
        ya, fa, ca = self.sensor._inputs(y, f_meas, command)
        b = ya.shape[0]
        if inhibit is None:
            inh = np.zeros(b, dtype=np.bool_)
        else:
            inh = np.where(as_flags(inhibit, "inhibit", ndim=1), True, np.zeros(b, np.bool_))
        r = self.sensor._advance(ya, fa, ca)
        if self._batch is None:
            self._allocate(b)
        return np.ascontiguousarray(ya), r, inh

    def _state(self) -> tuple[Any, ...]:
        """The compiled step's state, tables and parameters (see
        :mod:`triplex.sensors._plane1_kernels`): ``model_state, model_mean, model_var,
        model_tables, model_params`` without ``use_model``."""
        g, v = self._glr, self._var
        return (
            (self._clear, self._calm, self._offset_x, self._offset_p),
            (g._d, g._start, g._alarm, g._jump_time, g._jump_size, g._alarm_time),
            (v._s, v._start, v._hint, v._alarm, v._jump_time, v._jump_size, v._alarm_time),
            self._tables,
            self._params,
        )

    def _advance(self, worst: float) -> None:
        """After a compiled step: one more update, and the GLRs' input limits checked on the
        largest innovation ``worst`` they took (as their ``update`` would have refused it)."""
        self._k += 1
        self._glr._k += 1
        if self.variance_test:
            self._var._k += 1
        for det in (self._glr, self._var) if self.variance_test else (self._glr,):
            if not worst <= det.max_innovation:
                as_input(np.array([worst]), "e", limit=det.max_innovation)

    def update(
        self, y: FloatArray, f_meas: ArrayLike, command: ArrayLike, inhibit: ArrayLike | None,
        k: IntArray,
    ) -> AnalyticalResult:  # fmt: skip
        """The residuals of this frame's readings ``y`` (B, 3) and their tests; ``k`` (B,) is
        each run's update count since its last reset (``after`` applies to it).

        One compiled call after the inputs' checks and the residuals
        (:func:`~triplex.sensors._plane1_kernels.analytical_rows`, the function the sensor
        monitor's step calls). An innovation beyond a GLR's :attr:`max_innovation` (a force
        near 1e95 N) is a :class:`~triplex.errors.NonFiniteError` after the step, as the
        detectors' own check raised it in the middle of the former update."""
        ya, r, inh = self._residual(y, f_meas, command, inhibit)
        return self._judge(ya, r, inh, k)

    def _judge(
        self, ya: FloatArray, r: FloatArray, inh: BoolArray, k: IntArray
    ) -> AnalyticalResult:
        """:meth:`update` after :meth:`_residual`: the compiled tests of the residuals."""
        b = r.shape[0]
        age = np.ascontiguousarray(np.broadcast_to(k, (b,)), dtype=np.int64)
        stat, vstat, jump = np.empty((b, 3)), np.empty((b, 3)), np.empty((b, 3), np.int64)
        alarm, ok, conf, quiet = (np.empty((b, 3), dtype=np.bool_) for _ in range(4))
        state, mean, var, tables, params = self._state()
        worst = analytical_rows(
            self._k, r, ya, inh, age, state, mean, var, tables, params, stat, vstat, alarm,
            jump, ok, conf, quiet,
        )  # fmt: skip
        self._advance(worst)
        return AnalyticalResult(
            residual=r, statistic=stat, variance_statistic=vstat, alarm=alarm, jump_time=jump,
            testable=ok, confirmed=conf, quiet=quiet,
        )  # fmt: skip
