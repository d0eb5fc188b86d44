"""Plane 1 of the redundancy management: sensor fault detection and isolation (section 7.a).

Three sensors measure the same relative displacement; they are combined in the pairs (1,2),
(2,3), (3,1). Each pair difference goes through a Kalman filter whose innovations (eq. 9) feed a
GLR test (eq. 10-11). Sensor ``k`` is isolated when exactly the two pairs containing it alarm; its
reading is then replaced by the mean of the other two (the paper's reconfiguration).

Residual model. Healthy pair differences cancel the common signal (the 21.6 Hz vibration, the
manoeuvre transient) and are zero-mean white noise, std ``noise_std * sqrt(2)`` plus quantisation.
Each pair's filter has one state, the pair bias, with process noise ``bias_process_noise``
(default 0: the filter does not follow a bias, so it cannot absorb the jump it must detect, the
signature stays whole and the information grows with every sample). With a non-zero process noise
the signature is computed through the steady-state filter (:func:`measurement_fault_signature`),
so the test stays matched, but the information then saturates and small faults go unseen.

Fault signature. A bias step is ``G = 1``. A zero-output sensor turns the difference into
``+/- Delta(t)``, a sinusoid of about 1.8 mm at ``omega_b`` that averages to zero over a period;
a stuck sensor gives a bias plus that sinusoid. The default signature therefore has a step and
in-phase/quadrature terms at ``omega_b`` and ``2 omega_b`` (:func:`harmonic_signature`), so
zero-output, stuck and scale-factor faults accumulate evidence like a bias does, whatever the
vibration amplitude. A variance GLR per pair (:class:`VarianceGLRDetector`) catches extra noise.

In-lane checks. Comparison alone lets two sensors that fail identically at the same sample (both
read zero) outvote the healthy one. Each sensor therefore also checks its own reading: a
**range** check (``|y| >= range_limit``, the ADC rail, for ``range_samples`` samples in a row,
not counting samples at which every sensor is at the rail: ``Delta`` beyond their range) and a
**flat-line** check (the reading exactly unchanged for ``flatline_samples`` samples in a row,
which the 12-bit word of a healthy, vibrating, noisy sensor never is for so long;
:class:`SensorMonitorConfig` gives the measurements). A sensor failing its own check is
isolated as what it is, whatever comparison did before; with two isolated the third is used
alone (``SIMPLEX``), vouched for by its own checks only; with three, ``FAILED``. After one
isolation a disagreement of the remaining pair is a second fault comparison cannot locate
(``FAILED``), unless one of the two has been flat or out of range since the pair began to
exceed: that one is suspect, the other is used, and its own check, which will locate it, is
waited for.

Analytical fourth sensor. Comparison cannot say which of two sensors is wrong, and two sensors
failing alike at the same sample outvote the third. Given an
:class:`~triplex.sensors.analytical.AnalyticalModel`, the monitor also tests each reading against
an estimate of ``Delta`` that uses no sensor word (the measured force and the command, eq. 1-2:
:mod:`triplex.sensors.analytical`), each residual through a mean and a variance GLR
(:class:`~triplex.sensors.analytical.AnalyticalCheck`). A residual is *confirmed* when it alarms
with a jump at least ``analytical_min_age`` samples old, *quiet* when both its statistics are
below ``analytical_quiet`` times their thresholds. Then:

- two sensors left, their pair exceeding (now or within ``analytical_window`` samples): the one
  confirmed while the other is quiet is isolated (``isolated_by_model``), ``SIMPLEX`` on the
  other; both alarming is a shift common to the residuals (a wrong ``U``, a fault the model
  cannot see): not locatable, ``FAILED`` as without the check; neither located within
  ``analytical_wait`` exceeding samples: ``FAILED``. While it locates, the one whose residual
  alarms while the other's is quiet is out of use (the other's reading is used alone: the mean
  of the two would carry the fault into the command, where the servo model follows it less
  well, and the healthy residual would grow until it alarms too), whether or not the other
  has been flat a few samples (a healthy reading at a peak of ``Delta`` repeats its word: the
  model outranks a short flat line); with neither alarming, the mean of the two is used and
  vouched for, as during ``failed_persistence``;
- three sensors, all three pairs alarming (two faults at once, eq. 11 singles out none): the
  one quiet while the two others are confirmed is the healthy one, the two isolated; until
  the model confirms, the one quiet while the two others alarm is used alone (the mid value
  of a zero, a bias and the healthy reading is the zero);
- three sensors, eq. 11 singling one out: if the two others are confirmed with jumps within
  ``analytical_onset_tolerance`` of now and it is quiet, they are the faulty ones (the
  two-identical-faults tie): both isolated, ``SIMPLEX`` on it. Once comparison has isolated
  it, the two others alarming (not yet confirmed) with jumps within the tolerance of that
  isolation while it is quiet re-admit it and isolate the two, whether their pair agrees (two
  identical faults, two zeros) or not (two different faults at about the same sample): the
  cross-check of the mid value. Alarming is enough there, and has to be: the loop runs on the
  two wrong readings meanwhile and within a few samples the healthy residual alarms too;
- a sensor isolated by comparison with the help of one that has since failed its own check
  (a stuck sensor and a bias at the same sample: the bias isolated at onset, the flat line
  ``flatline_samples`` later): re-admitted if its residual is testable and does not alarm;
  kept isolated if it alarms while the one left is quiet and passes its own checks;
  otherwise ``FAILED`` (without the check, always ``FAILED``).

Never a healthy sensor: a healthy sensor's residual is its noise plus the model error ``e``,
common to the three; a faulty one's ``d - e``. Isolating the healthy one needs it confirmed
(``|e|`` beyond anything measured fault-free, which sets the thresholds) while the faulty one is
quiet (``d ~ e``, for ``analytical_min_age`` samples: the same size, sign and onset as the fault).
A ``U`` the model does not follow is what makes ``e`` large: a servo lane failing (the channel
inhibits the check while its lane monitor miscompares and ``analytical_hold`` samples after: a
lane shut down, the others follow the model again), two channels fail-passive (``U = 0`` while the
last channel models its command: ``e`` is the whole vibration, every residual alarms and none is
quiet, so neither locating nor the tie-break can isolate anything).
``tests/test_analytical.py`` pins a common 30 um shift with a 20 um fault: ``FAILED``, the
healthy sensor kept.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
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
    check_number,
    check_positive,
)
from triplex.errors import ConfigError, DimensionError, ThresholdError
from triplex.sensors._monitor_kernels import decide
from triplex.sensors._plane1_kernels import PARALLEL_RUNS, monitor_rows
from triplex.sensors.analytical import AnalyticalCheck, AnalyticalModel
from triplex.sensors.glrt import (
    GLRDetector,
    VarianceGLRDetector,
    glr_threshold,
    harmonic_signature,
    measurement_fault_signature,
    variance_glr_threshold,
)
from triplex.sensors.kalman import steady_state_filter

__all__ = [
    "ADC_RAIL",
    "PAIRS",
    "SensorMonitor",
    "SensorMonitorConfig",
    "SensorMonitorResult",
    "SensorStatus",
    "capability",
    "isolation_logic",
]

OMEGA_B = 135.72  # rad/s, blade passage frequency (21.6 Hz)

PAIRS: tuple[tuple[int, int], ...] = ((0, 1), (1, 2), (2, 0))
"""The sensor pairs (1,2), (2,3), (3,1), 0-based; pair p is ``y[PAIRS[p][0]] - y[PAIRS[p][1]]``."""

ADC_RAIL = 5e-3 - 1.5 * (10e-3 / 4096)
"""Default ``range_limit`` (m): half an LSB inside the positive rail of the 12-bit ADC over
+/-5 mm (see :class:`SensorMonitorConfig`)."""


def _scratch(b: int, p: int, w: int, wa: int) -> tuple[Any, ...]:
    """The compiled step's scratch for ``b`` runs (see
    :mod:`triplex.sensors._plane1_kernels`): preallocated once, so that a step allocates
    nothing; any values on entry (each step writes what it reads)."""
    m3, i8, f8, b1 = 3 * b, np.int64, np.float64, np.bool_
    pair = (np.zeros((m3, 1)), np.zeros(m3), np.zeros(m3, i8), np.zeros(m3), np.zeros(m3, i8),
            np.zeros(m3, i8), np.zeros((m3, p)), np.zeros(m3, i8), np.zeros((m3, 1)),
            np.zeros((b, w)))  # fmt: skip
    model = (np.zeros((b, 3), b1), np.zeros((b, 3), b1), np.zeros((b, 3), b1),
             np.zeros((b, 3), i8), np.zeros((b, 3), f8),
             np.zeros((m3, 1)), np.zeros(m3), np.zeros(m3, i8), np.zeros((m3, 1)), np.zeros(m3),
             np.zeros(m3, i8), np.zeros((m3, 1)), np.zeros((b, 3), b1),
             np.zeros((b, wa)))  # fmt: skip
    decide = (np.zeros((b, 3), i8), np.zeros((b, 3), i8), np.zeros((b, 3), b1),
              np.zeros((b, 3), b1))  # fmt: skip
    return pair + model + decide  # flat: numba's prange takes no nested tuples


# The analytical check's arguments of the compiled step when there is no model (not read).
_NO_MODEL = (
    (np.zeros((0, 3), np.int64), np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3))),
    (np.zeros((0, 1, 1)), np.zeros(0, np.int64), np.zeros(0, np.bool_), np.zeros(0, np.int64),
     np.zeros((0, 1)), np.zeros(0, np.int64)),
    (np.zeros((0, 1)), np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.bool_),
     np.zeros(0, np.int64), np.zeros((0, 1)), np.zeros(0, np.int64)),
    (np.zeros((1, 1, 1)), np.zeros((1, 1, 1)), np.zeros((1, 1)), np.ones(1, np.bool_),
     np.ones((1, 1))),
    (False, 1.0, 1.0, False, 0.0, 0, 0, 0, 0, 1.0, False, 0.0, 1.0),
)  # fmt: skip

# Pair-alarm pattern (bit p set when pair p alarms) -> the one sensor in exactly those two pairs.
_ISOLATE = np.array([-1, -1, -1, 1, -1, 0, 2, -1], dtype=np.int64)


class SensorStatus(enum.IntEnum):
    """State of a run's sensor set.

    - ``ALL_GOOD``: three sensors in use, no pair alarms.
    - ``DISAGREEMENT_UNRESOLVED``: no sensor isolated, but the pair alarms do not single one out
      (one pair alone, or all three): nothing is isolated. With one pair alone, one of its two
      sensors is suspect and the third agrees with both: the mid value of three still lies
      between two good readings, so ``valid`` stays true (giving up active isolation for one
      near-threshold sensor fault would be wrong; ``tests/test_claims_gaps.py``). With all three
      pairs (two sensors wrong) ``valid`` is false. Momentary: it ends when the pattern clears
      or resolves to one sensor.
    - ``ONE_ISOLATED``: one sensor isolated and replaced by the mean of the other two; the remaining
      pair is still monitored: a second fault can be detected, not located by comparison (the
      in-lane checks still locate a flat or out-of-range one). While the monitor waits for them
      (the remaining pair disagrees and one of the two has been flat or out of range since it
      began to), ``valid`` is false.
    - ``SIMPLEX``: two sensors isolated (at least one by its own check); the one left is used
      alone, vouched for only by its own in-lane checks; no comparison is left.
    - ``FAILED``: after one isolation, the remaining pair disagreed and neither sensor fails its
      own check: one of the two is wrong and the monitor cannot say which; or all three
      sensors are isolated. Latched until reset; ``valid`` false.

    The codes are ordered worse = larger (the recorders take the median of three channels).
    """

    ALL_GOOD = 0
    DISAGREEMENT_UNRESOLVED = 1
    ONE_ISOLATED = 2
    SIMPLEX = 3
    FAILED = 4


_CAPABILITY = {
    SensorStatus.ALL_GOOD: "detects and isolates one sensor fault",
    SensorStatus.DISAGREEMENT_UNRESOLVED: (
        "pair alarms match no single sensor: nothing isolated; the mid value is vouched for "
        "while one pair alone alarms, not when all three do"
    ),
    SensorStatus.ONE_ISOLATED: (
        "detects a second disagreement on the remaining pair but cannot isolate which sensor"
    ),
    SensorStatus.SIMPLEX: (
        "one sensor left, vouched for by its own range and flat-line checks only"
    ),
    SensorStatus.FAILED: (
        "cannot vouch for any reading: the two remaining sensors disagree, or none is left"
    ),
}


def isolation_logic(pair_alarm: ArrayLike) -> IntArray:
    """The sensor (0-based) that a pair-alarm pattern (..., 3) isolates, or -1 (eq. 11 logic).

    Sensor ``k`` is isolated only when exactly the two pairs containing it alarm; no alarm, one
    pair alone or all three pairs isolate nothing.

    >>> isolation_logic([[True, False, True], [True, True, True], [False, True, False]]).tolist()
    [0, -1, -1]
    """
    a = as_array(pair_alarm, "pair_alarm", dtype=bool, min_ndim=1, last=3)
    code = a[..., 0].astype(np.int64) + 2 * a[..., 1] + 4 * a[..., 2]
    return np.asarray(_ISOLATE[code], dtype=np.int64)


def capability(status: SensorStatus | int) -> str:
    """What the monitor can still do in ``status``.

    >>> capability(SensorStatus.ONE_ISOLATED)
    'detects a second disagreement on the remaining pair but cannot isolate which sensor'
    """
    return _CAPABILITY[SensorStatus(int(status))]


@dataclass(frozen=True)
class SensorMonitorConfig:
    """Configuration of :class:`SensorMonitor`; defaults are the vibration isolation system's.

    ``dt`` sample time (s); ``noise_std`` white noise std of one sensor; ``lsb`` ADC step (12 bit
    over +/-5 mm; 0 for none), whose uniform error adds ``lsb**2 / 12`` per sensor; ``window`` GLR
    window ``W`` (samples); ``false_alarm`` per-step false-alarm probability per pair, split evenly
    between the mean and the variance test and turned into thresholds with the Bonferroni bound
    (the per-step rate is at most this); ``threshold`` / ``variance_threshold`` override those
    (e.g. from :func:`calibrate_threshold`); ``harmonics`` angular frequencies (rad/s) of the
    in-phase/quadrature terms of the signature (empty: a bias step only); ``ramp`` adds a ramp
    term; ``variance_test`` enables the extra-noise GLR; ``bias_process_noise`` process noise
    variance per step of each pair filter's bias state; ``persistence`` the number of consecutive
    steps a pair must exceed its threshold before it counts as alarming; ``failed_persistence``
    the number of consecutive steps the remaining pair must exceed it, after one isolation,
    before the monitor declares ``FAILED`` (latched, and the channel goes fail-passive): a
    healthy pair's false alarm lasts a sample (the one that failed a quickstart run of 300 did),
    a second fault keeps the pair above its threshold, so 4 steps (2 ms) keep the first and
    cost the second 1.5 ms.

    In-lane checks (each sensor on its own reading; 0 disables a check), measured with
    ``python benchmarks/flat_runs.py`` (64 runs of 3 s with healthy sensors under each of the
    1000 N harmonic, a 200 N one, the 1000 N one with the 3 g manoeuvre, the extremes of the
    disturbances the claims are searched over, 2000 N with a 1000 N second harmonic or with
    +/-3 g ramped over 0.2 s, and 3 g after the servovalve went to bypass):

    ``range_limit`` (m): a reading with ``|y| >= range_limit`` for ``range_samples`` samples in
    a row, while another sensor (not failed by its own check) reads within the limit, fails the
    range check. The default, :data:`ADC_RAIL` = 5 mm - 1.5 LSB, is the ADC's rail: the 12-bit
    offset-binary words span -5 mm (word 0) to 5 mm - 1 LSB (word 4095), and the limit lies half
    an LSB inside the positive rail, so a reading at either rail (a sensor at its stop or open, a
    word that reads 0x000) is out of range and the next word in is not (the check is on ``|y|``,
    and offset binary is one word longer on the negative side, so word 1 is out of range too).
    Healthy sensors reach the rail together: ``Delta`` leaves their range in the start-up
    transient from rest (all three at the rail for up to 18 samples at 1000 N, 57 at 2000 N with
    the second harmonic) and for seconds under a manoeuvre with passive isolation (3471 samples);
    that is the physics, not a sensor's fault, so those samples do not count. The samples that do
    count (one sensor at the rail, another just inside it, near the peak) measured at most 3 in a
    row; ``range_samples`` = 30 (15 ms) keeps a wide margin and still locates a sensor at a rail
    within ``SystemConfig.failsafe_after`` (20 ms) of an unresolved disagreement.

    ``flatline_samples``: a reading exactly unchanged (the same word) for that many samples in
    a row fails the flat-line check (a zero-output or stuck sensor); readings at or beyond the
    range limit do not count (they are the range check's: a saturated healthy sensor reads the
    rail word). A healthy word moves with the 5 um noise (2 LSB) and the vibration: the longest
    run of identical in-range words measured is 6 samples, under the 200 N harmonic (its smaller
    ``Delta`` turns slowly at its peaks; 3-5 under the others); 20 samples (10 ms) keep a wide
    margin. With the range check off, saturated words count as flat.

    Analytical check (used only with a ``model``, see the module docstring; ``analytical``
    False turns it off), measured with ``python benchmarks/analytical_residual.py free``
    (healthy runs of 3 s, 4 seeds each, under 7 extremes of the claims' disturbances and 24
    drawn from them as the claims draw them: 2,003,579 judged sensor-samples): the residual
    (``B y - B Delta_hat``) has mean -0.011 um and std 2.823 um (2.77 at 200 N, 3.00 at 2000 N
    with a 1000 N second harmonic): the sensor noise through the force filter ``B``; the model
    error is below it. The largest statistics over every judged sample: mean GLR 29.0 (2000 N
    with a 1000 N second harmonic), variance GLR 78.3 (1675 N with a 428 N second harmonic).
    ``analytical_threshold`` = 60 and ``analytical_variance_threshold`` = 160 are about twice
    those (a chi-square-like tail: 30 more in the statistic is a factor e^-15 in the rate);
    ``analytical_quiet`` = 0.6 puts "quiet" at 36 and 96, above the largest fault-free values,
    so a healthy sensor reads quiet.
    ``analytical_window`` = 100 samples as the pairs'; ``analytical_min_age`` = 40 samples
    (20 ms): a common shift of 30 um with a 20 um fault shows in both residuals by then
    (``tests/test_analytical.py``; with 2 samples the healthy sensor was isolated).
    ``analytical_after`` = 600 samples (0.3 s): the start-up from rest, when ``Delta`` leaves
    the sensors' range and the model's transient is largest, is not judged; the first fault of
    the claims is at 0.35 s or later. ``analytical_settle`` = 20 samples (10 ms; ``B``'s poles
    decay with 0.75 ms) after a reading at the rail: a clipped reading is not ``Delta``, and
    ``B`` remembers it. ``analytical_wait`` = 200 samples (0.1 s) of the remaining pair exceeding
    before a disagreement the check has not located is ``FAILED``; ``analytical_hold`` = 100
    samples (50 ms) after a lane monitor miscompare (the lane is shut down within its 10 ms
    confirmation); ``analytical_onset_tolerance`` = 50 samples (25 ms): how far the model's jump
    may lie from the comparison's isolation in the tie-break (the pair test takes up to about
    20 samples for a 10 um fault). ``analytical_offset_noise`` is the process noise of each
    residual's offset state (0: none, the fault-free mean is 0.01 um).
    """

    dt: float = 5e-4
    noise_std: float = 5e-6
    lsb: float = 10e-3 / 4096
    window: int = 100
    false_alarm: float = 1e-6
    threshold: float | None = None
    variance_threshold: float | None = None
    harmonics: tuple[float, ...] = (OMEGA_B, 2.0 * OMEGA_B)
    ramp: bool = False
    variance_test: bool = True
    bias_process_noise: float = 0.0
    persistence: int = 1
    failed_persistence: int = 4
    range_limit: float = ADC_RAIL
    range_samples: int = 30
    flatline_samples: int = 20
    analytical: bool = True
    analytical_window: int = 100
    analytical_threshold: float = 60.0
    analytical_variance_threshold: float = 160.0
    analytical_offset_noise: float = 0.0
    analytical_settle: int = 20
    analytical_after: int = 600
    analytical_wait: int = 200
    analytical_onset_tolerance: int = 50
    analytical_hold: int = 100
    analytical_min_age: int = 40
    analytical_quiet: float = 0.6

    def __post_init__(self) -> None:
        check_positive(self.dt, "dt")
        check_positive(self.noise_std, "noise_std")
        if not (np.isfinite(self.lsb) and self.lsb >= 0.0):
            raise ConfigError(f"lsb: expected a finite number >= 0, got {self.lsb!r}")
        if isinstance(self.window, bool) or not isinstance(self.window, int) or self.window < 1:
            raise ConfigError(
                f"window: expected an integer >= 1 (a number of samples), got {self.window!r}"
            )
        fa = check_positive(self.false_alarm, "false_alarm")
        if fa >= 1.0:
            raise ThresholdError(f"false_alarm: expected a probability in (0, 1), got {fa}")
        if self.threshold is not None:
            check_positive(self.threshold, "threshold")
        if self.variance_threshold is not None:
            check_positive(self.variance_threshold, "variance_threshold")
        nyquist = np.pi / self.dt
        for i, om in enumerate(self.harmonics):
            check_positive(om, f"harmonics[{i}]")
            if om >= nyquist:
                raise ConfigError(
                    f"harmonics[{i}]: expected an angular frequency below Nyquist "
                    f"{nyquist:.1f} rad/s, got {om}"
                )
        if not (np.isfinite(self.bias_process_noise) and self.bias_process_noise >= 0.0):
            raise ConfigError(
                "bias_process_noise: expected a finite number >= 0, "
                f"got {self.bias_process_noise!r}"
            )
        check_int(self.persistence, "persistence", 1)
        check_int(self.failed_persistence, "failed_persistence", 1)
        check_number(self.range_limit, "range_limit", lo=0.0)
        check_int(self.range_samples, "range_samples", 1)
        check_int(self.flatline_samples, "flatline_samples", 0)
        check_int(self.analytical_window, "analytical_window", 1)
        check_positive(self.analytical_threshold, "analytical_threshold")
        check_positive(self.analytical_variance_threshold, "analytical_variance_threshold")
        check_number(self.analytical_offset_noise, "analytical_offset_noise", lo=0.0)
        check_int(self.analytical_settle, "analytical_settle", 0)
        check_int(self.analytical_after, "analytical_after", 0)
        check_int(self.analytical_wait, "analytical_wait", 1)
        check_int(self.analytical_onset_tolerance, "analytical_onset_tolerance", 0)
        check_int(self.analytical_hold, "analytical_hold", 0)
        check_int(self.analytical_min_age, "analytical_min_age", 0)
        check_positive(self.analytical_quiet, "analytical_quiet")

    @property
    def pair_noise_var(self) -> float:
        """Variance of a healthy pair difference: ``2 (noise_std**2 + lsb**2 / 12)``."""
        return 2.0 * (self.noise_std**2 + self.lsb**2 / 12.0)


class SensorMonitorResult(NamedTuple):
    """Result of :meth:`SensorMonitor.update` for ``B`` runs.

    ``values`` (B, 3): validated readings, an isolated sensor's replaced by the mean of the
    other two; ``selected`` (B,): mid value of ``values`` (the mean of the two in use after one
    isolation); ``valid`` (B,): false when the monitor cannot vouch for ``selected``
    (``DISAGREEMENT_UNRESOLVED`` with all three pairs alarming, ``FAILED``); ``isolated`` (B, 3)
    latched; ``isolated_at`` (B, 3) update index of the isolation or -1; ``fault_onset`` (B, 3)
    the GLR's estimate, at the isolating step, of the update at which the isolated sensor's
    fault began, or -1 (a fault large enough to alarm on its first sample is fit by several
    recent candidates, so the estimate can then be a few samples early); ``pair_alarm`` (B, 3)
    pairs (1,2), (2,3), (3,1) alarming at this step; ``pair_statistic`` (B, 3) the mean GLR
    statistic over its threshold (>= 1 alarms); ``inlane_failed`` (B, 3) the sensors failing
    their own range or flat-line check at this step, ``isolated_by_check`` (B, 3) those
    isolated by such a check (latched; ``fault_onset`` is then the sample their flat or
    out-of-range run began); ``status`` (B,)
    :class:`SensorStatus` codes; ``can_isolate``, ``can_detect`` (B,) what comparison can
    still do (isolate: no sensor isolated; detect: at most one).

    ``values`` after two isolations are all the reading of the one left (``selected`` is it);
    with three isolated nothing replaces the readings (``valid`` is false). After one
    isolation, while the remaining pair alarms and exactly one of the two is suspect (flat or
    out of range since the pair began to), that one is out of use too: ``values`` and
    ``selected`` are the other's reading until its own check decides.

    With an analytical model: ``model_alarm`` (B, 3) each sensor's residual against the model
    alarms at this step; ``model_statistic`` (B, 3) its mean GLR statistic over its threshold;
    ``isolated_by_model`` (B, 3) the sensors the analytical check isolated (latched). Without
    one, all false and zero.
    """

    values: FloatArray
    selected: FloatArray
    valid: BoolArray
    isolated: BoolArray
    isolated_at: IntArray
    fault_onset: IntArray
    pair_alarm: BoolArray
    pair_statistic: FloatArray
    inlane_failed: BoolArray
    isolated_by_check: BoolArray
    status: IntArray
    can_isolate: BoolArray
    can_detect: BoolArray
    model_alarm: BoolArray
    model_statistic: FloatArray
    isolated_by_model: BoolArray


class SensorMonitor:
    """Triplex sensor FDI: a Kalman filter and GLR tests per pair, isolation logic of eq. 11.

    >>> mon = SensorMonitor()
    >>> rng = np.random.default_rng(0)
    >>> for k in range(40):
    ...     delta = 1.8e-3 * np.sin(135.72 * k * 5e-4)
    ...     y = delta + 5e-6 * rng.standard_normal((1, 3))
    ...     y[:, 2] = 0.0 if k >= 20 else y[:, 2]  # sensor 3 output goes to zero
    ...     r = mon.update(y)
    >>> r.isolated.tolist(), SensorStatus(int(r.status[0])).name, int(r.isolated_at[0, 2])
    ([[False, False, True]], 'ONE_ISOLATED', 20)
    """

    _kf: Any = None
    """A replaced pair filter (with ``_glr``, ``_var``: :mod:`benchmarks.reference`); none:
    the compiled step (:mod:`triplex.sensors._plane1_kernels`) does the update."""

    def __init__(
        self, config: SensorMonitorConfig | None = None, model: AnalyticalModel | None = None
    ) -> None:
        self.config = SensorMonitorConfig() if config is None else config
        if not isinstance(self.config, SensorMonitorConfig):
            raise ConfigError(
                f"config: expected a SensorMonitorConfig, got {type(config).__name__}"
            )
        c = self.config
        r = c.pair_noise_var
        raw = harmonic_signature(c.window, c.dt, c.harmonics, bias=True, ramp=c.ramp)
        if c.bias_process_noise > 0.0:
            ss = steady_state_filter([[1.0]], [[1.0]], [[c.bias_process_noise]], [[r]])
            self._p0 = ss.P_post  # predict() first turns it into P_prior
            v = float(ss.S[0, 0])
            sig = measurement_fault_signature([[1.0]], [[1.0]], ss.K, raw)
        else:
            self._p0 = np.zeros((1, 1))
            v = r
            sig = raw
        self.innovation_var = v
        n_tests = 2 if c.variance_test else 1
        alpha = c.false_alarm / n_tests / c.window
        self._probe = GLRDetector(c.window, 1.0, v, sig)
        # pair differences are at most 2 max|y|, innovations at most 4 max|y| (the filter's
        # bias estimate averages the differences): a factor 8 keeps them inside both limits
        self._y_limit = min(self._probe.max_innovation, MAX_MAGNITUDE) / 8.0
        self.threshold = (
            glr_threshold(alpha, self._probe.dof) if c.threshold is None else float(c.threshold)
        )
        self.variance_threshold = (
            variance_glr_threshold(alpha, c.window)
            if c.variance_threshold is None
            else float(c.variance_threshold)
        )
        self._signature = sig
        self._batch: int | None = None
        self._k = 0
        self.model = model if c.analytical else None
        if model is not None and not isinstance(model, AnalyticalModel):
            raise ConfigError(f"model: expected an AnalyticalModel, got {type(model).__name__}")
        if self.model is not None and not math.isclose(self.model.dt, c.dt, rel_tol=1e-9):
            raise ConfigError(f"model.dt: expected the monitor's dt {c.dt} s, got {self.model.dt}")
        _warm_up()

    def _allocate(self, b: int) -> None:
        c = self.config
        self._batch = b
        # each pair's filter (x, P), run-major: pair p of run r is [r, p] (row 3 r + p)
        self._bias = np.zeros((b, 3))
        self._bias_var = np.full((b, 3), float(self._p0[0, 0]))
        self._glr = GLRDetector(c.window, self.threshold, self.innovation_var, self._signature)
        self._var = VarianceGLRDetector(c.window, self.variance_threshold, self.innovation_var)
        self._glr._allocate(3 * b)
        self._var._allocate(3 * b)
        self._count = np.zeros((b, 3), dtype=np.int64)
        self._isolated = np.zeros((b, 3), dtype=bool)
        self._isolated_at = np.full((b, 3), -1, dtype=np.int64)
        self._by_check = np.zeros((b, 3), dtype=bool)
        self._onset = np.full((b, 3), -1, dtype=np.int64)
        self._failed = np.zeros(b, dtype=bool)
        self._failed_at = np.full(b, -1, dtype=np.int64)
        self._last = np.full((b, 3), np.nan)
        self._flat = np.zeros((b, 3), dtype=np.int64)
        self._over = np.zeros((b, 3), dtype=np.int64)
        self._by_model = np.zeros((b, 3), dtype=bool)
        self._unlocated = np.zeros(b, dtype=np.int64)
        self._since_pair = np.zeros(b, dtype=np.int64)
        self._age = np.zeros(b, dtype=np.int64)  # updates since each run's (re)start
        self._check: AnalyticalCheck | None = None
        if self.model is not None:
            self._check = AnalyticalCheck(
                self.model, window=c.analytical_window, threshold=c.analytical_threshold,
                variance_threshold=c.analytical_variance_threshold,
                variance_test=c.variance_test, noise_var=c.pair_noise_var / 2.0,
                offset_noise=c.analytical_offset_noise, range_limit=c.range_limit,
                settle=c.analytical_settle, after=c.analytical_after, hold=c.analytical_hold,
                min_age=c.analytical_min_age, quiet=c.analytical_quiet,
            )  # fmt: skip
        g, v = self._glr, self._var
        self._step_state = (
            (self._bias, self._bias_var),
            (g._d, g._start, g._alarm, g._jump_time, g._jump_size, g._alarm_time),
            (v._s, v._start, v._hint, v._alarm, v._jump_time, v._jump_size, v._alarm_time),
            (g._gvr, g._cir, g._ctr, g._identr, v._vinv),
            (float(c.bias_process_noise), float(c.pair_noise_var), float(self.threshold),
             float(self.variance_threshold), bool(c.variance_test)),
        )  # fmt: skip
        self._decide_params = (
            c.persistence, c.failed_persistence, float(c.range_limit), c.range_samples,
            c.flatline_samples, c.analytical_window, c.analytical_wait,
            c.analytical_onset_tolerance,
        )  # fmt: skip
        self._decide_state = (
            self._count, self._isolated, self._isolated_at, self._by_check, self._onset,
            self._failed, self._failed_at, self._last, self._flat, self._over, self._by_model,
            self._unlocated, self._since_pair, self._age,
            *_scratch(b, g._d.shape[1], c.window, c.analytical_window),
        )  # fmt: skip

    def _model_args(self, b: int) -> tuple[Any, ...]:
        """The analytical check's part of the step's arguments: its state, tables and
        parameters, or arrays of their types that the step does not read (no model)."""
        if self._check is not None:
            state, mean, var, tables, params = self._check._state()
            return state, mean, var, tables, (True, *params)
        return _NO_MODEL

    @property
    def n_updates(self) -> int:
        """Number of updates since construction or the last full reset."""
        return self._k

    @property
    def max_reading(self) -> float:
        """Largest ``|y|`` :meth:`update` accepts (m): an eighth of the pair GLR's
        ``max_innovation`` (1e100 standard deviations of a healthy pair difference), far
        beyond any reading, so the pair statistics cannot overflow."""
        return self._y_limit

    @property
    def information(self) -> FloatArray:
        """Information ``C(a)`` (W, p, p) of each pair's mean GLR (see :class:`GLRDetector`)."""
        return self._probe.information

    @property
    def failed_at(self) -> IntArray:
        """Update index at which each run became ``FAILED``, or -1 (B,)."""
        if self._batch is None:
            return np.zeros(0, dtype=np.int64)
        return self._failed_at.copy()

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Re-admit all sensors and clear the tests (all runs, or those where ``mask`` is true)."""
        if mask is None or self._batch is None:
            self._batch = None
            self._k = 0
            return
        m = as_flags(mask, "mask", ndim=1)
        if m.shape[0] != self._batch:
            raise DimensionError(f"mask: expected shape ({self._batch},), got {m.shape}")
        m3 = np.repeat(m, 3)
        self._bias[m] = 0.0
        self._bias_var[m] = self._p0[0, 0]
        self._glr.reset(m3)
        self._var.reset(m3)
        self._count[m] = 0
        self._isolated[m] = False
        self._isolated_at[m] = -1
        self._by_check[m] = False
        self._onset[m] = -1
        self._failed[m] = False
        self._failed_at[m] = -1
        self._last[m] = np.nan
        self._flat[m] = 0
        self._over[m] = 0
        self._by_model[m] = False
        self._unlocated[m] = 0
        self._since_pair[m] = 0
        self._age[m] = 0
        if self._check is not None:
            self._check.reset(m)

    def update(
        self, y: ArrayLike, f_meas: ArrayLike | None = None, command: ArrayLike | None = None,
        inhibit: ArrayLike | None = None, proven: ArrayLike | None = None,
    ) -> SensorMonitorResult:  # fmt: skip
        """Check the three readings ``y`` (B, 3) of one sample; return validated values.

        ``y`` holds real numbers (m) for at least one run; a bool, complex, object or string
        array is a :class:`DimensionError`. NaN, infinity and readings beyond
        :attr:`max_reading` are a :class:`~triplex.errors.NonFiniteError`, not a sensor fault:
        a converter's word always decodes to a finite reading, so a NaN here is a caller's
        bug, and it would stay in the GLR windows for ``window`` samples. A refused update
        changes nothing.

        With a ``model`` (:class:`~triplex.sensors.analytical.AnalyticalModel`) the monitor
        also needs ``f_meas`` (B,), the measured transmitted force of this sample (N), and
        ``command`` (B,), the command the servo followed over the frame before (N);
        ``inhibit`` (B,) marks the runs whose model is out of use at this sample (the
        analytical check then judges nothing; see the module docstring).

        ``proven`` (B, 3), default none: sensors whose words the channels' agreement proved
        two-faced (:mod:`triplex.system.agreement`: the sender signed two words for one
        frame); each is isolated as a sensor failing its own check, at this sample."""
        ya = as_input(y, "y", ndim=2, last=3, limit=self._y_limit)
        pv = None if proven is None else as_flags(proven, "proven", ndim=2, last=3)
        if pv is not None and pv.shape[0] != ya.shape[0]:
            raise DimensionError(f"proven: expected shape ({ya.shape[0]}, 3), got {pv.shape}")
        if self.model is not None and (f_meas is None or command is None):
            raise ConfigError("f_meas, command: expected both with an analytical model")
        if self._batch is None:
            self._allocate(ya.shape[0])
        elif ya.shape[0] != self._batch:
            raise DimensionError(
                f"y: expected {self._batch} runs as in the previous updates, got {ya.shape[0]}"
            )
        b = ya.shape[0]
        if self._check is not None:
            # the checks of f_meas, command and inhibit, then the residuals (BLAS: numpy)
            y_c, residual, inh = self._check._residual(ya, f_meas, command, inhibit)  # type: ignore[arg-type]
        else:
            y_c, residual = np.ascontiguousarray(ya), np.zeros((b, 3))
            inh = np.zeros(b, dtype=np.bool_)
        values, ratio, a_stat = np.empty((b, 3)), np.empty((b, 3)), np.empty((b, 3))
        alarm, inlane, a_alarm = (np.empty((b, 3), dtype=np.bool_) for _ in range(3))
        selected, status = np.empty(b), np.empty(b, dtype=np.int64)
        valid, can_isolate, can_detect = (np.empty(b, dtype=np.bool_) for _ in range(3))
        pv_c = np.zeros((b, 3), dtype=np.bool_) if pv is None else np.ascontiguousarray(pv)
        if self._kf is not None:
            return self._update_replaced(y_c, residual, inh, pv_c)
        pair, mean, var, tables, params = self._step_state
        m_state, m_mean, m_var, m_tables, m_params = self._model_args(b)
        worst = monitor_rows(
            b, self._k, (y_c, residual, inh, pv_c), pair, mean, var, tables, params, m_state,
            m_mean, m_var, m_tables, m_params, self._decide_params, self._decide_state,
            (values, selected, valid, alarm, ratio, inlane, status, can_isolate, can_detect,
             a_alarm, a_stat),
        )  # fmt: skip
        self._k += 1
        self._glr._k += 1
        if self.config.variance_test:
            self._var._k += 1
        if self._check is not None:
            self._check._advance(worst)
        return self._result(values, selected, valid, alarm, ratio, inlane, status,
                            can_isolate, can_detect, a_alarm, a_stat)  # fmt: skip

    def _update_replaced(
        self, y: FloatArray, residual: FloatArray, inh: BoolArray, pv: BoolArray
    ) -> SensorMonitorResult:
        """:meth:`update` through a replaced pair filter ``_kf`` and pair tests ``_glr``,
        ``_var`` (their ``predict``, ``update`` APIs: :mod:`benchmarks.reference`'s
        straightforward filters and recomputing tests, one object per row), then the compiled
        analytical check and :func:`~triplex.sensors._monitor_kernels.decide`."""
        b, k, c = y.shape[0], self._k, self.config
        diff = y[:, [0, 1, 2]] - y[:, [1, 2, 0]]
        self._kf.predict()
        e = self._kf.update(diff.reshape(-1, 1)).y
        rm = self._glr.update(e)
        rv = self._var.update(e) if c.variance_test else rm
        values, ratio = np.empty((b, 3)), np.empty((b, 3))
        alarm, inlane = np.empty((b, 3), dtype=np.bool_), np.empty((b, 3), dtype=np.bool_)
        selected, status = np.empty(b), np.empty(b, dtype=np.int64)
        valid, can_isolate, can_detect = (np.empty(b, dtype=np.bool_) for _ in range(3))
        if self._check is not None:
            ar = self._check._judge(y, residual, inh, self._age)
            a_alarm, a_conf, a_quiet, a_test = ar.alarm, ar.confirmed, ar.quiet, ar.testable
            a_jump, a_stat = ar.jump_time, ar.statistic
        else:
            a_alarm = a_conf = a_quiet = a_test = np.zeros((b, 3), dtype=np.bool_)
            a_jump, a_stat = np.zeros((b, 3), dtype=np.int64), np.zeros((b, 3))
        decide(
            y, rm.statistic, rm.jump_time, rv.statistic, rv.jump_time, c.variance_test,
            float(self.threshold), float(self.variance_threshold), c.persistence,
            c.failed_persistence, float(c.range_limit), c.range_samples, c.flatline_samples, k,
            self._count, self._isolated, self._isolated_at, self._by_check, self._onset,
            self._failed, self._failed_at, self._last, self._flat, self._over, values, selected,
            valid, alarm, ratio, inlane, status, can_isolate, can_detect,
            self._check is not None, a_alarm, a_test, a_conf, a_quiet, a_jump,
            c.analytical_window, c.analytical_wait, c.analytical_onset_tolerance,
            self._by_model, self._unlocated, self._since_pair, pv,
        )  # fmt: skip
        self._k += 1
        self._age += 1
        return self._result(values, selected, valid, alarm, ratio, inlane, status,
                            can_isolate, can_detect, a_alarm, a_stat)  # fmt: skip

    def _result(
        self, values: FloatArray, selected: FloatArray, valid: BoolArray, alarm: BoolArray,
        ratio: FloatArray, inlane: BoolArray, status: IntArray, can_isolate: BoolArray,
        can_detect: BoolArray, a_alarm: BoolArray, a_stat: FloatArray,
    ) -> SensorMonitorResult:  # fmt: skip
        return SensorMonitorResult(
            values=values,
            selected=selected,
            valid=valid,
            isolated=self._isolated.copy(),
            isolated_at=self._isolated_at.copy(),
            fault_onset=self._onset.copy(),
            pair_alarm=alarm,
            pair_statistic=ratio,
            inlane_failed=inlane,
            isolated_by_check=self._by_check.copy(),
            status=status,
            can_isolate=can_isolate,
            can_detect=can_detect,
            model_alarm=a_alarm,
            model_statistic=a_stat,
            isolated_by_model=self._by_model.copy(),
        )


_warmed = False


def _warm_up() -> None:
    """Load (or compile) the compiled step, its serial and its parallel driver, with the types
    :meth:`SensorMonitor.update` passes, once per process, when the first monitor is built
    (not in a channel's first frame; :mod:`triplex.system.warmup` does the other kernels)."""
    global _warmed
    if _warmed:
        return
    _warmed = True
    config = SensorMonitorConfig(window=4, harmonics=(), analytical_window=4)
    model = AnalyticalModel(1.0, 1.0, 1.0, 1.0, 0.0, config.dt)
    for b in (1, PARALLEL_RUNS + 1):
        SensorMonitor(config, model).update(np.zeros((b, 3)), np.zeros(b), np.zeros(b))
