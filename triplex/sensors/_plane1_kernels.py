"""Compiled step of plane 1 (numba): :meth:`~triplex.sensors.monitor.SensorMonitor.update`
between its input checks and its result, for runs ``lo..hi-1``, in one call.

:func:`monitor_step` does, for each run, what the monitor's Python glue and kernels did one
after the other: the pair differences ``y_p - y_(p+1)`` (pairs (1,2), (2,3), (3,1)), each
pair's one-state Kalman filter (predict, update: the innovations of eq. 9,
:func:`~triplex.sensors._kalman_kernels.scalar_predict` and ``scalar_update``), the mean GLR
(eq. 10-11) and the variance GLR on them with their latches (the row kernels and the latch of
:mod:`triplex.sensors._glrt_kernels`), the analytical check (:func:`analytical_rows`: each
reading's residual against the model, eq. 1-2 and (A1), through its offset filter and its
own two GLR tests; the residual itself comes in, see below) and the decision
(:func:`decide`: in-lane checks, pair alarms, eq. 11's isolation, the model's verdicts,
status, validated values). Every row is computed on its own, in the order of the former
code (no ``fastmath``): the same bits alone or in any batch, chunk or thread.

The residual ``B y_j - B Delta_hat`` of :class:`~triplex.sensors.analytical.AnalyticalSensor`
is an input: it is three small matrix products that numpy hands to BLAS, whose summation
order (and FMA) differs between one run (gemv) and a batch (gemm), so a compiled product in
order would change its bits; it stays numpy in the wrapper (see the module's report).

Arguments of :func:`monitor_step` (``B`` runs, ``W`` the pair window, ``p`` the pair
signature's dimension, ``Wa`` the analytical window; float64, int64, bool arrays, C order;
"state" arrays are updated in place, rows ``lo..hi-1`` (runs) or ``3 lo..3 hi-1`` (pairs,
run-major: row ``3 r + p`` is run ``r``'s pair ``p``) only):

- ``lo, hi`` (int): the runs; ``k`` (int): the update index (the monitor's ``n_updates``,
  also its GLR detectors' and its analytical check's update count).
- ``inputs = (y, residual, inhibit, proven)``: readings (B, 3); the analytical residuals
  (B, 3) (zeros without a model); ``inhibit`` (B,) bool (the model out of use at this
  sample); ``proven`` (B, 3) bool (senders proven two-faced).
- ``pair = (bias, bias_var)``: state, each pair filter's ``x`` and ``P`` (B, 3).
- ``pair_mean = (d, start, alarm, jump_time, jump_size, alarm_time)``: state of the mean GLR
  (:class:`~triplex.sensors.glrt.GLRDetector`'s arrays): (3B, p, W), (3B,), (3B,) bool,
  (3B,), (3B, p), (3B,).
- ``pair_var = (s, start, hint, alarm, jump_time, jump_size, alarm_time)``: state of the
  variance GLR: (3B, W), (3B,), (3B,), (3B,) bool, (3B,), (3B, 1), (3B,).
- ``pair_tables = (gvr, cir, ctr, identr, vinv)``: the mean GLR's tables (1, p, 2 W),
  (p, p, W), (p (p + 1) / 2, 2 W), (W,) bool (see :mod:`~triplex.sensors._glrt_kernels`) and
  ``V^-1`` (1, 1) of the variance GLR. The pairs' variance GLR runs with its threshold as the
  floor: its ``hint`` differs from the exact kernel's (it orders pruning only), every output
  is the same.
- ``pair_params = (q, r, threshold, variance_threshold, variance)``: the filters' process
  and measurement noise variances, the two thresholds, the variance test on (bool).
- ``model_state = (clear, calm, offset_x, offset_p)``: state of the analytical check: in-range
  readings in a row (B, 3) int64, updates since the last inhibit (B,) int64, each residual's
  offset filter ``x`` and ``P`` (B, 3).
- ``model_mean``, ``model_var``: its two GLRs' state as ``pair_mean``, ``pair_var`` (3B rows,
  ``p = 1``, window ``Wa``); ``model_tables`` as ``pair_tables``.
- ``model_params = (use_model, threshold, variance_threshold, variance_test, range_limit,
  settle, after, hold, min_age, quiet, offset, offset_q, offset_r)``: see
  :class:`~triplex.sensors.analytical.AnalyticalCheck` (``offset``: the offset filter is on,
  with process noise ``offset_q`` and measurement noise ``offset_r``). Without a model
  (``use_model`` false) the model arrays are not read (any arrays of these types do).
- ``decide_params = (persistence, failed_persistence, range_limit, range_samples,
  flatline_samples, model_window, model_wait, onset_tolerance)``: see
  :class:`~triplex.sensors.monitor.SensorMonitorConfig`.
- ``state = (count, isolated, isolated_at, by_check, onset, failed, failed_at, last, flat,
  over, by_model, unlocated, since_pair, age)``: the monitor's own state, (B, 3) int64,
  bool, int64, bool, int64; (B,) bool, int64; (B, 3) float64, int64, int64, bool; (B,) int64
  (three); ``age`` counts the updates since each run's (re)start; then, flat (numba's
  ``prange`` takes no nested tuples), the step's scratch, preallocated once by
  :func:`~triplex.sensors.monitor._scratch` so that a step allocates nothing (any values on
  entry; a step writes every row it reads, rows ``lo..hi-1`` / ``3 lo..3 hi-1`` only, or row
  ``lo`` of the per-call ones: chunks of runs never share a row): the pairs' ``e`` (3B, 1),
  ``stat`` (3B,), ``jump`` (3B,) int64, ``vstat`` (3B,), ``vjump`` (3B,) int64, ``theta``
  (3B,) int64, ``nu`` (3B, p), ``vtheta`` (3B,) int64, ``vlam`` (3B, 1), ``q`` (B, W); the
  model's ``testable``, ``confirmed``, ``quiet`` (B, 3) bool, ``jump`` (B, 3) int64,
  ``variance_statistic`` (B, 3), its GLRs' ``e`` (3B, 1), ``stat`` (3B,), ``theta`` (3B,)
  int64, ``nu`` (3B, 1), ``vs`` (3B,), ``vtheta`` (3B,) int64, ``vlam`` (3B, 1), ``rail``
  (B, 3) bool, ``q`` (B, Wa); the decision's ``pon``, ``since`` (B, 3) int64, ``out``,
  ``out_of_use`` (B, 3) bool.
- ``outputs = (values, selected, valid, alarm, ratio, inlane, status, can_isolate,
  can_detect, model_alarm, model_statistic)``: written for the rows, as the fields of
  :class:`~triplex.sensors.monitor.SensorMonitorResult`: (B, 3) float64, (B,) float64, (B,)
  bool, (B, 3) bool, (B, 3) float64, (B, 3) bool, (B,) int64, (B,) bool, (B,) bool, (B, 3)
  bool, (B, 3) float64.

It returns the largest ``|e|`` fed to the analytical GLRs (0.0 without a model), which the
wrapper checks against their magnitude limits. :func:`monitor_rows` runs it on every run, in
parallel over chunks of :data:`RUN_CHUNK` runs above :data:`PARALLEL_RUNS`.

Numba's cache keys a function on its own file only: after an edit of ``_glrt_kernels.py`` or
``_kalman_kernels.py`` this module's cached step is stale (touch this file, or clear the
cache). The decision code lives here, with the step, so that its mutants recompile it.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from triplex.sensors._glrt_kernels import (
    _latch_rows,
    _mean_rows_inline,
    _variance_floor_inline,
    _variance_rows_inline,
)
from triplex.sensors._kalman_kernels import scalar_predict, scalar_update

__all__ = [
    "PARALLEL_RUNS",
    "RUN_CHUNK",
    "analytical_rows",
    "decide",
    "monitor_rows",
    "monitor_step",
]

# SensorStatus codes (triplex.sensors.monitor)
_ALL_GOOD, _DISAGREEMENT, _ONE_ISOLATED, _SIMPLEX, _FAILED = 0, 1, 2, 3, 4

RUN_CHUNK = 32  # runs per parallel task (96 pair rows: the GLR kernels' chunk was 64 rows)
PARALLEL_RUNS = 2 * RUN_CHUNK  # at most this many runs: one thread (no launch cost)


@numba.njit(cache=True, nogil=True, inline="always")
def _inlane(
    r: int, y: np.ndarray, range_limit: float, range_samples: int, flatline_samples: int,
    by_check: np.ndarray, last: np.ndarray, flat: np.ndarray, over: np.ndarray,
    inlane: np.ndarray, since: np.ndarray, out: np.ndarray,
) -> None:  # fmt: skip
    """Run ``r``: each sensor's own checks on its reading. ``over`` counts the consecutive
    readings at or beyond ``range_limit`` while another sensor not failed by its own check
    (``by_check``) reads within it (all of them at a rail is ``Delta`` beyond the sensors'
    range, no sensor's fault); ``flat`` the consecutive identical readings within the limit (a
    reading at the rail is the range check's, not a flat line); ``inlane[r, j]`` the sensor
    fails a check now, ``since[j]`` the sample its failing run began (offset back from now,
    0 = this sample)."""
    for j in range(3):
        out[j] = range_limit > 0.0 and abs(y[r, j]) >= range_limit
    for j in range(3):
        v = y[r, j]
        a, b = (j + 1) % 3, (j + 2) % 3
        other_in = (not out[a] and not by_check[r, a]) or (not out[b] and not by_check[r, b])
        over[r, j] = over[r, j] + 1 if out[j] and other_in else 0
        if out[j]:
            flat[r, j] = 0
        elif v == last[r, j]:
            flat[r, j] += 1
        else:
            flat[r, j] = 1
        last[r, j] = v
        bad_range = range_limit > 0.0 and over[r, j] >= range_samples
        bad_flat = flatline_samples > 0 and flat[r, j] >= flatline_samples
        inlane[r, j] = bad_range or bad_flat
        since[j] = max(over[r, j] if bad_range else 0, flat[r, j] if bad_flat else 0) - 1


@numba.njit(cache=True, nogil=True)
def decide(
    y: np.ndarray,  # (B, 3) readings
    stat: np.ndarray,  # (3B,) mean GLR statistic per pair, run-major
    jump: np.ndarray,  # (3B,) its jump time
    vstat: np.ndarray,  # (3B,) variance GLR statistic (ignored unless variance)
    vjump: np.ndarray,  # (3B,)
    variance: bool,
    threshold: float,
    variance_threshold: float,
    persistence: int,
    failed_persistence: int,
    range_limit: float,  # 0: no range check
    range_samples: int,
    flatline_samples: int,  # 0: no flat-line check
    k: int,
    count: np.ndarray,  # (B, 3) in place
    isolated: np.ndarray,  # (B, 3) bool, in place
    isolated_at: np.ndarray,  # (B, 3) in place
    by_check: np.ndarray,  # (B, 3) bool, in place: isolated by its own check
    onset: np.ndarray,  # (B, 3) in place
    failed: np.ndarray,  # (B,) bool, in place
    failed_at: np.ndarray,  # (B,) in place
    last: np.ndarray,  # (B, 3) in place: the previous reading
    flat: np.ndarray,  # (B, 3) in place: identical readings in a row
    over: np.ndarray,  # (B, 3) in place: readings out of range in a row
    values: np.ndarray,  # (B, 3) out
    selected: np.ndarray,  # (B,) out
    valid: np.ndarray,  # (B,) out
    alarm: np.ndarray,  # (B, 3) bool out
    ratio: np.ndarray,  # (B, 3) out: mean statistic / threshold
    inlane: np.ndarray,  # (B, 3) bool out: the sensor fails its own check now
    status: np.ndarray,  # (B,) out
    can_isolate: np.ndarray,  # (B,) out
    can_detect: np.ndarray,  # (B,) out
    use_model: bool,  # the analytical check is on
    a_alarm: np.ndarray,  # (B, 3) bool: each sensor's residual against the model alarms
    a_test: np.ndarray,  # (B, 3) bool: ... is testable (judged at this step)
    a_conf: np.ndarray,  # (B, 3) bool: ... with a jump old enough to locate
    a_quiet: np.ndarray,  # (B, 3) bool: the residual is testable and shows no jump
    a_jump: np.ndarray,  # (B, 3) its GLR's jump time
    model_window: int,  # a located sensor's pair must have exceeded within this many steps
    model_wait: int,  # exceeding steps of the remaining pair without a location: FAILED
    onset_tolerance: int,  # tie-break: the model's jump times within this of the isolation
    by_model: np.ndarray,  # (B, 3) bool, in place: isolated by the analytical check
    unlocated: np.ndarray,  # (B,) in place: exceeding steps of the remaining pair so far
    since_pair: np.ndarray,  # (B,) in place: steps since the remaining pair last exceeded
    proven: np.ndarray,  # (B, 3) bool: the sender proven two-faced (agreement): fails its check
) -> None:
    _decide_rows(
        y, stat, jump, vstat, vjump, variance, threshold, variance_threshold, persistence,
        failed_persistence, range_limit, range_samples, flatline_samples, k, count, isolated,
        isolated_at, by_check, onset, failed, failed_at, last, flat, over, values, selected,
        valid, alarm, ratio, inlane, status, can_isolate, can_detect, use_model, a_alarm,
        a_test, a_conf, a_quiet, a_jump, model_window, model_wait, onset_tolerance, by_model,
        unlocated, since_pair, proven, np.empty(3, dtype=np.int64), np.empty(3, dtype=np.int64),
        np.empty(3, dtype=np.bool_), np.empty(3, dtype=np.bool_), 0, y.shape[0],
    )  # fmt: skip


@numba.njit(cache=True, nogil=True)
def _decide_rows(
    y: np.ndarray, stat: np.ndarray, jump: np.ndarray, vstat: np.ndarray, vjump: np.ndarray,
    variance: bool, threshold: float, variance_threshold: float, persistence: int,
    failed_persistence: int, range_limit: float, range_samples: int, flatline_samples: int,
    k: int, count: np.ndarray, isolated: np.ndarray, isolated_at: np.ndarray,
    by_check: np.ndarray, onset: np.ndarray, failed: np.ndarray, failed_at: np.ndarray,
    last: np.ndarray, flat: np.ndarray, over: np.ndarray, values: np.ndarray,
    selected: np.ndarray, valid: np.ndarray, alarm: np.ndarray, ratio: np.ndarray,
    inlane: np.ndarray, status: np.ndarray, can_isolate: np.ndarray, can_detect: np.ndarray,
    use_model: bool, a_alarm: np.ndarray, a_test: np.ndarray, a_conf: np.ndarray,
    a_quiet: np.ndarray, a_jump: np.ndarray, model_window: int, model_wait: int,
    onset_tolerance: int, by_model: np.ndarray, unlocated: np.ndarray, since_pair: np.ndarray,
    proven: np.ndarray,
    pon: np.ndarray,  # (3,) int64 scratch: each pair's onset
    since: np.ndarray,  # (3,) int64 scratch
    out: np.ndarray,  # (3,) bool scratch
    out_of_use: np.ndarray,  # (3,) bool scratch
    lo: int,
    hi: int,
) -> None:  # fmt: skip
    """:func:`decide` (the arguments as there) on rows ``lo..hi-1`` of them, with its scratch
    passed in: the sensor monitor's step passes its whole arrays and preallocated rows (no
    allocation, no slice per call: each slice costs reference counting)."""
    for r in range(lo, hi):
        n_iso = int(isolated[r, 0]) + int(isolated[r, 1]) + int(isolated[r, 2])
        code = 0
        for p in range(3):
            i = 3 * r + p
            ex = stat[i] >= threshold
            on = jump[i]
            if variance:
                vex = vstat[i] >= variance_threshold
                if vex and not ex:
                    on = vjump[i]
                ex = ex or vex
            pon[p] = on
            count[r, p] = count[r, p] + 1 if ex else 0
            alarm[r, p] = count[r, p] >= persistence
            ratio[r, p] = stat[i] / threshold
            if alarm[r, p]:
                code += 1 << p
        _inlane(r, y, range_limit, range_samples, flatline_samples, by_check, last, flat, over,
                inlane, since, out)  # fmt: skip
        for j in range(3):  # a sender proven to sign two words for one frame fails its check
            if proven[r, j] and not inlane[r, j]:
                inlane[r, j] = True
                since[j] = 0
        # a sensor failing its own check is isolated as what it is, whatever came before
        n_check = 0
        if not failed[r]:
            for j in range(3):
                if inlane[r, j] and not isolated[r, j]:
                    isolated[r, j] = True
                    isolated_at[r, j] = k
                    by_check[r, j] = True
                    onset[r, j] = k - since[j]
                    n_check += 1
                    # a sensor isolated by comparison at or after this one began to fail its
                    # own check was outvoted with this one's help: by comparison alone that
                    # verdict cannot stand, and what is left cannot be vouched for (a zero and
                    # a reading that happens to agree with it at the same sample outvote the
                    # healthy sensor): FAILED. The model settles it (_outvoted)
                    for s2 in range(3):
                        if (
                            s2 != j
                            and isolated[r, s2]
                            and not by_check[r, s2]
                            and (isolated_at[r, s2] >= onset[r, j])
                            and not inlane[r, s2]
                        ):
                            v = _outvoted(r, s2, 3 - j - s2, use_model, by_model, inlane,
                                          a_test, a_alarm, a_quiet)  # fmt: skip
                            if v == 0:
                                isolated[r, s2] = False
                                isolated_at[r, s2] = -1
                                onset[r, s2] = -1
                            elif v == 2:
                                failed[r] = True
                                failed_at[r] = k
        n_now = int(isolated[r, 0]) + int(isolated[r, 1]) + int(isolated[r, 2])
        # eq. 11: sensor s is isolated when exactly the two pairs containing it alarm
        cand = -1
        if code == 3:
            cand = 1
        elif code == 5:
            cand = 0
        elif code == 6:
            cand = 2
        waiting = False
        locating = False  # all three pairs alarming, the model not yet confirmed
        suspect = -1  # the one waited for, if only one is
        only_one = -1  # three pairs alarming: the one the model vouches for, used alone
        if n_now == 3 and not failed[r]:
            failed[r] = True
            failed_at[r] = k
        elif n_iso == 0 and n_check == 0 and not failed[r] and cand >= 0:
            pa, pb = (cand + 2) % 3, cand  # pairs (s-1, s) and (s, s+1)
            on_c = min(pon[pa], pon[pb])
            if use_model and _tie(r, cand, k, a_conf, a_quiet, a_jump, onset_tolerance):
                # the two others moved together against the model, the candidate did not:
                # two identical faults, which outvote the healthy sensor by comparison
                for j in ((cand + 1) % 3, (cand + 2) % 3):
                    _isolate(r, j, k, a_jump[r, j], isolated, isolated_at, onset, by_model)
            else:
                isolated[r, cand] = True
                isolated_at[r, cand] = k
                onset[r, cand] = on_c
        elif n_iso == 0 and n_check == 0 and not failed[r] and use_model and code == 7:
            # all three pairs: two sensors failing at once, differently (eq. 11 singles out
            # none). The one residual quiet against the model while the two others are
            # confirmed is the healthy sensor: the two are isolated; until then the mid value
            # is used, vouched for while the model may still locate them (model_wait steps)
            unlocated[r] += 1
            q = _odd_one(r, a_conf, a_quiet)
            if q >= 0:
                for j in ((q + 1) % 3, (q + 2) % 3):
                    _isolate(r, j, k, a_jump[r, j], isolated, isolated_at, onset, by_model)
            else:
                locating = unlocated[r] < model_wait
                # until the model confirms, the one quiet while the two others' residuals
                # alarm is used alone: the mid value of a zero, a bias and the healthy
                # reading was the zero (measured: 10 ms of the loop on it until the zero's
                # flat line, then the healthy residual alarmed too and the plane FAILED)
                only_one = _odd_one(r, a_alarm, a_quiet)
        elif (
            n_now == 1 and n_check == 0 and not failed[r] and use_model
            and _revise(r, k, isolated, by_check, onset, a_alarm, a_quiet, a_jump,
                        onset_tolerance, isolated_at, by_model)
        ):  # fmt: skip
            pass  # the comparison's verdict was the two identical faults': revised
        elif n_now == 1 and not failed[r]:
            # after one isolation only the remaining pair is meaningful: its alarm is a
            # second fault that comparison cannot locate
            iso = 0 if isolated[r, 0] else (1 if isolated[r, 1] else 2)
            rp = (iso + 1) % 3  # the remaining pair, sensors rp and (iso + 2) % 3
            n_ex = count[r, rp]
            # A sensor of the two that has been flat (unchanged from a sample to the next at
            # least once) or out of range since the pair began to exceed is suspect: its own
            # check, which locates the fault, is waited for, and the other one is used
            # meanwhile (while both are, their mean).
            n_suspect = 0
            if n_ex >= persistence:
                for j in (rp, (iso + 2) % 3):
                    if (flatline_samples > 0 and flat[r, j] >= max(n_ex, 2)) or (
                        range_limit > 0.0 and over[r, j] >= n_ex
                    ):
                        suspect = j
                        n_suspect += 1
            if n_suspect != 1:
                suspect = -1
            if use_model and n_ex >= persistence and suspect >= 0 and not over[r, suspect]:
                # a flat line of a few samples is weak evidence (a healthy reading at a peak
                # of Delta repeats its ADC word: 3 samples at 639.7 N); the model's verdict
                # outranks it: measured, the healthy sensor was waited for while a 1.37 mm
                # bias drove the loop, the healthy residual alarmed 4 samples later, and
                # both alarming failed the plane
                by_model_now = _locate(r, rp, (iso + 2) % 3, a_alarm, a_quiet)
                if by_model_now >= 0 and by_model_now != suspect:
                    suspect = -1
                    n_suspect = 0
            located = -1
            if use_model:
                since_pair[r] = 0 if n_ex >= persistence else since_pair[r] + 1
                if n_ex >= 1:
                    unlocated[r] += 1
                if n_suspect == 0 and since_pair[r] < model_window:
                    located = _locate(r, rp, (iso + 2) % 3, a_conf, a_quiet)
                if n_suspect == 0 and n_ex >= persistence and located < 0:
                    # while the model confirms, the one whose residual alarms while the
                    # other's is quiet is out of use: the loop on the mean of the two would
                    # carry the fault into the command, where the servo model follows it
                    # less well, and the healthy residual would grow until it alarms too
                    # (measured: a 0.45 mm noise second, the healthy residual from 0.03 to
                    # 1.05 of its variance threshold in 25 ms, FAILED before confirmation)
                    suspect = _locate(r, rp, (iso + 2) % 3, a_alarm, a_quiet)
            if located >= 0:
                _isolate(r, located, k, a_jump[r, located], isolated, isolated_at, onset,
                         by_model)  # fmt: skip
            # FAILED latches: the pair must exceed for failed_persistence steps in a row (a
            # one-sample false alarm of the two healthy sensors left never fails the plane),
            # and neither of the two be suspect; with the analytical check, also both
            # residuals alarming (not locatable) or model_wait exceeding steps unlocated
            elif n_ex >= max(persistence, failed_persistence):
                both = a_alarm[r, rp] and a_alarm[r, (iso + 2) % 3]
                if n_suspect > 0:
                    waiting = True
                elif not use_model or both or unlocated[r] >= model_wait:
                    failed[r] = True
                    failed_at[r] = k
        n_iso = int(isolated[r, 0]) + int(isolated[r, 1]) + int(isolated[r, 2])
        s = _ALL_GOOD
        if n_iso == 0 and code != 0:
            s = _DISAGREEMENT
        if n_iso == 1:
            s = _ONE_ISOLATED
        if n_iso == 2:
            s = _SIMPLEX
        if failed[r]:
            s = _FAILED
        status[r] = s
        # One pair alone alarming (code 1, 2 or 4): one of its two sensors is suspect and the
        # third agrees with both, so the mid value of three still lies between two good
        # readings: it is vouched for. All three pairs (two faults): it is not.
        single_pair = code == 1 or code == 2 or code == 4
        valid[r] = (
            s == _ALL_GOOD
            or (s == _ONE_ISOLATED and not waiting)
            or s == _SIMPLEX
            or (s == _DISAGREEMENT and (single_pair or locating))
        )
        can_isolate[r] = n_iso == 0
        can_detect[r] = n_iso <= 1 and not failed[r]
        for j in range(3):
            out_of_use[j] = isolated[r, j] or j == suspect or (only_one >= 0 and j != only_one)
        n_out = int(out_of_use[0]) + int(out_of_use[1]) + int(out_of_use[2])
        _values(r, y, out_of_use, n_out, values, selected)


@numba.njit(cache=True, nogil=True, inline="always")
def _values(
    r: int, y: np.ndarray, out_of_use: np.ndarray, n_out: int, values: np.ndarray,
    selected: np.ndarray,
) -> None:  # fmt: skip
    """Run ``r``: the value of a sensor out of use is the mean of the two in use (one out) or
    the reading of the one left (two); nothing replaces them with three out."""
    total = y[r, 0] + y[r, 1] + y[r, 2]
    left = 0.0
    for j in range(3):
        if not out_of_use[j]:
            left = y[r, j]
    for j in range(3):
        if not out_of_use[j] or n_out == 3:
            values[r, j] = y[r, j]
        elif n_out == 1:
            values[r, j] = (total - y[r, j]) / 2.0
        else:
            values[r, j] = left
    lo = min(values[r, 0], values[r, 1])
    hi = max(values[r, 0], values[r, 1])
    selected[r] = max(lo, min(hi, values[r, 2]))


@numba.njit(cache=True, nogil=True, inline="always")
def _isolate(
    r: int, j: int, k: int, on: int, isolated: np.ndarray, isolated_at: np.ndarray,
    onset: np.ndarray, by_model: np.ndarray,
) -> None:  # fmt: skip
    """Run ``r``: sensor ``j`` isolated by the analytical check at update ``k``."""
    isolated[r, j] = True
    isolated_at[r, j] = k
    onset[r, j] = on
    by_model[r, j] = True


@numba.njit(cache=True, nogil=True, inline="always")
def _odd_one(r: int, a_conf: np.ndarray, a_quiet: np.ndarray) -> int:
    """Run ``r``, three sensors in use: the one whose residual is quiet while the two others'
    are confirmed, or -1."""
    for q in range(3):
        if a_quiet[r, q] and a_conf[r, (q + 1) % 3] and a_conf[r, (q + 2) % 3]:
            return q
    return -1


@numba.njit(cache=True, nogil=True, inline="always")
def _locate(r: int, a: int, b: int, a_conf: np.ndarray, a_quiet: np.ndarray) -> int:
    """Run ``r``, the two sensors ``a``, ``b`` left: the one whose residual alarms (confirmed)
    while the other's is quiet, or -1."""
    if a_conf[r, a] and a_quiet[r, b]:
        return a
    if a_conf[r, b] and a_quiet[r, a]:
        return b
    return -1


@numba.njit(cache=True, nogil=True, inline="always")
def _tie(
    r: int, s: int, on: int, a_conf: np.ndarray, a_quiet: np.ndarray, a_jump: np.ndarray,
    tol: int,
) -> bool:  # fmt: skip
    """Run ``r``: the two sensors other than ``s`` both alarm against the model (confirmed)
    with jumps within ``tol`` of ``on`` (the update at which comparison isolated, or would
    isolate, ``s``: it reacted to the same event), ``s`` is quiet."""
    if not a_quiet[r, s]:
        return False
    for j in ((s + 1) % 3, (s + 2) % 3):
        if not a_conf[r, j] or abs(a_jump[r, j] - on) > tol:
            return False
    return True


@numba.njit(cache=True, nogil=True, inline="always")
def _outvoted(
    r: int, s: int, t: int, use_model: bool, by_model: np.ndarray, inlane: np.ndarray,
    a_test: np.ndarray, a_alarm: np.ndarray, a_quiet: np.ndarray,
) -> int:  # fmt: skip
    """Run ``r``: sensor ``s`` was isolated by comparison with the help of a sensor that has
    since failed its own check (``t`` is the third). 0: re-admit ``s`` (its residual is
    testable and does not alarm: the model does not see it off, so comparison was outvoted:
    two zeros at the same sample, SIMPLEX on the healthy one); 1: the isolation stands (``s``
    alarms against the model while ``t``, the one left, is quiet and passes its own checks: a
    stuck sensor and a bias at the same sample, the bias located by comparison at onset and
    the stuck one by its flat line ``flatline_samples`` later); 2: neither, FAILED (without
    the model, always). Not ``quiet`` for re-admission: a healthy sensor outvoted by two
    wrong readings leaves the loop on them, the command moves where the servo model follows
    it less well, and its residual grows (measured: above ``analytical_quiet``, below the
    alarm, within 2 ms of a two-zeros isolation)."""
    if not use_model or by_model[r, s]:
        return 2
    if a_test[r, s] and not a_alarm[r, s]:
        return 0
    if a_alarm[r, s] and a_quiet[r, t] and not inlane[r, t]:
        return 1
    return 2


@numba.njit(cache=True, nogil=True)
def _revise(
    r: int, k: int, isolated: np.ndarray, by_check: np.ndarray, onset: np.ndarray,
    a_alarm: np.ndarray, a_quiet: np.ndarray, a_jump: np.ndarray, tol: int,
    isolated_at: np.ndarray, by_model: np.ndarray,
) -> bool:  # fmt: skip
    """Run ``r``, one sensor ``s`` isolated by comparison: if the two others both alarm
    against the model with jumps within ``tol`` of ``s``'s isolation while ``s`` is quiet,
    comparison was outvoted: re-admit ``s``, isolate the two. True if revised.

    Their pair may agree (two identical faults, or two zeros at the same sample) or disagree
    too (all three pairs: two different faults at about the same sample, one of them seen
    first by the pairs with ``s``, e.g. a drift whose difference with a bias is still small
    when the bias meets the healthy sensor). Alarming, not confirmed (``min_age``), is enough
    here, and has to be: the loop runs on the two wrong readings meanwhile, the model error
    grows with what the command then does, and within a few samples the healthy residual
    alarms too (measured: 4 samples after the wrong isolation of
    ``scenarios/limit-sensor-zero-zero-same-sample.yaml``, 3 ms after the drift and the bias of
    ``scenarios/limit-sensor-drift-bias-same-sample.yaml``). What ``min_age`` guards against
    elsewhere, a shift common to the three residuals, moves ``s``'s as much as the others':
    ``s`` quiet (below ``analytical_quiet`` of both thresholds) while the two alarm is not one;
    and a correctly isolated ``s`` with a fault at or above the locatable size is not quiet."""
    s = 0 if isolated[r, 0] else (1 if isolated[r, 1] else 2)
    if by_check[r, s] or by_model[r, s] or not a_quiet[r, s]:
        return False
    for j in ((s + 1) % 3, (s + 2) % 3):
        if not a_alarm[r, j] or abs(a_jump[r, j] - isolated_at[r, s]) > tol:
            return False
    isolated[r, s] = False
    isolated_at[r, s] = -1
    onset[r, s] = -1
    for j in ((s + 1) % 3, (s + 2) % 3):
        _isolate(r, j, k, a_jump[r, j], isolated, isolated_at, onset, by_model)
    return True


@numba.njit(cache=True, nogil=True)
def analytical_rows(
    k: int,
    residual: np.ndarray,  # (n, 3) B y_j - B Delta_hat
    y: np.ndarray,  # (n, 3) the readings
    inhibit: np.ndarray,  # (n,) bool: the model out of use at this sample
    age: np.ndarray,  # (n,) int64: updates since each run's (re)start
    model_state: Any,  # (clear, calm, offset_x, offset_p), see the module docstring
    mean: Any,  # the mean GLR's state (3n rows)
    var: Any,  # the variance GLR's state (3n rows)
    tables: Any,  # (gvr, cir, ctr, identr, vinv)
    params: Any,  # model_params without use_model
    statistic: np.ndarray,  # (n, 3) out: mean statistic / threshold
    variance_statistic: np.ndarray,  # (n, 3) out: variance statistic / its threshold
    alarm: np.ndarray,  # (n, 3) bool out
    jump_time: np.ndarray,  # (n, 3) out
    testable: np.ndarray,  # (n, 3) bool out
    confirmed: np.ndarray,  # (n, 3) bool out
    quiet: np.ndarray,  # (n, 3) bool out
) -> float:
    """:meth:`~triplex.sensors.analytical.AnalyticalCheck.update` after its residuals, for
    every row of its (sliced) arguments: testability (clipping, inhibit, start-up), each
    residual's offset filter, the mean and variance GLR (eq. 10-11) with their latches, and
    the verdicts (:class:`~triplex.sensors.analytical.AnalyticalResult`). Returns the largest
    ``|e|`` fed to the GLRs."""
    m3 = 3 * y.shape[0]
    i8 = np.int64
    scratch = (np.empty((m3, 1)), np.empty(m3), np.empty(m3, dtype=i8), np.empty((m3, 1)),
               np.zeros(m3), np.zeros(m3, dtype=i8), np.zeros((m3, 1)),
               np.empty(3, dtype=np.bool_), np.empty(mean[0].shape[2]))  # fmt: skip
    return _analytical_core(0, y.shape[0], k, residual, y, inhibit, age, model_state, mean, var,
                            tables, params, statistic, variance_statistic, alarm, jump_time,
                            testable, confirmed, quiet, scratch)  # fmt: skip


@numba.njit(cache=True, nogil=True)
def _analytical_core(
    lo: int, hi: int, k: int, residual: np.ndarray, y: np.ndarray, inhibit: np.ndarray,
    age: np.ndarray,
    model_state: Any, mean: Any, var: Any, tables: Any, params: Any, statistic: np.ndarray,
    variance_statistic: np.ndarray, alarm: np.ndarray, jump_time: np.ndarray,
    testable: np.ndarray, confirmed: np.ndarray, quiet: np.ndarray,
    scratch: Any,  # (e (3n, 1), stat (3n,), theta (3n,) int64, nu (3n, 1), vs (3n,),
    #                vth (3n,) int64, vlam (3n, 1), rail (3,) bool, q (Wa,)): any values
) -> float:  # fmt: skip
    """:func:`analytical_rows` (the arguments as there) on rows ``lo..hi-1`` (pairs
    ``3 lo..3 hi-1``) of them, with its scratch (the same rows) passed in: the sensor
    monitor's step passes its whole arrays (no allocation, no slice per call)."""
    clear, calm, offset_x, offset_p = model_state
    d, start, m_alarm, m_jt, m_js, m_at = mean
    s_, vstart, hint, v_alarm, v_jt, v_js, v_at = var
    gvr, cir, ctr, identr, vinv = tables
    thr, vthr, variance, range_limit, settle, after, hold, min_age, quiet_at, offset, oq, orr = (
        params
    )
    e, stat, theta, nu, vs, vth, vlam, rail, q = scratch
    worst = 0.0
    for r in range(lo, hi):
        n_out = 0
        for j in range(3):
            rail[j] = range_limit > 0.0 and abs(y[r, j]) >= range_limit
            n_out += int(rail[j])
        # a reading at the rail alone (the others within range) is the sensor's, not
        # Delta's: it stays testable (its residual is what locates it)
        calm[r] = 0 if inhibit[r] else calm[r] + 1
        run_ok = age[r] >= after and calm[r] > hold
        for j in range(3):
            clear[r, j] = 0 if (rail[j] and n_out >= 2) else clear[r, j] + 1
            ok = clear[r, j] > settle and run_ok
            testable[r, j] = ok
            if offset:
                x, p = scalar_predict(offset_x[r, j], offset_p[r, j], 1.0, oq)
                xn, pn, ei, _, _, _ = scalar_update(x, p, residual[r, j] if ok else x, 1.0, orr)
                offset_x[r, j], offset_p[r, j] = xn, pn
            else:  # no offset to follow: x = 0, K = 0, innovations = r exactly
                ei = residual[r, j] if ok else 0.0
            e[3 * r + j, 0] = ei
            worst = max(worst, abs(ei))
    a, b = 3 * lo, 3 * hi
    _mean_rows_inline(a, b, d, e, gvr, cir, ctr, identr, start, k, stat, theta, nu, q)
    if variance:  # (without the variance test vs, vth, vlam are not read)
        _variance_rows_inline(a, b, s_, e, vinv, vstart, k, hint, vs, vth, vlam[:, 0])
    # the latches first (each row's own state): the same as row by row
    _latch_rows(a, b, thr, k, stat, theta, nu, m_alarm, m_jt, m_js, m_at)
    if variance:
        _latch_rows(a, b, vthr, k, vs, vth, vlam, v_alarm, v_jt, v_js, v_at)
    for r in range(lo, hi):
        for j in range(3):
            i = 3 * r + j
            jump = m_jt[i] if m_alarm[i] else theta[i]
            on = stat[i] >= thr
            vst = 0.0
            if variance:
                vst = vs[i] / vthr
                vex = vst >= 1.0
                if vex and not on:
                    jump = v_jt[i] if v_alarm[i] else vth[i]
                on = on or vex
            ratio = stat[i] / thr
            ok = testable[r, j]
            on = on and ok
            statistic[r, j] = ratio
            variance_statistic[r, j] = vst
            alarm[r, j] = on
            jump_time[r, j] = jump
            confirmed[r, j] = on and k - jump >= min_age
            quiet[r, j] = ok and ratio < quiet_at and vst < quiet_at
    return worst


@numba.njit(cache=True, nogil=True, inline="always")
def _pair_innovations(
    lo: int, hi: int, y: np.ndarray, bias: np.ndarray, bias_var: np.ndarray, q: float,
    rv: float, e: np.ndarray,
) -> None:  # fmt: skip
    """Runs ``lo..hi-1``: the pair differences through the pair filters (eq. 9); rows
    ``3 lo..3 hi-1`` of ``e`` (3 B, 1) get the innovations, run-major. ``S = P + R`` is
    positive (``R > 0``)."""
    for r in range(lo, hi):
        for p in range(3):
            z = y[r, p] - y[r, (p + 1) % 3]
            x, pp = scalar_predict(bias[r, p], bias_var[r, p], 1.0, q)
            xn, pn, ei, _, _, _ = scalar_update(x, pp, z, 1.0, rv)
            bias[r, p], bias_var[r, p] = xn, pn
            e[3 * r + p, 0] = ei


@numba.njit(cache=True, nogil=True, inline="always")
def _pair_tests(
    a: int, b: int, k: int, e: np.ndarray, mean: Any, var: Any, tables: Any, threshold: float,
    vthr: float, variance: bool, stat: np.ndarray, jump: np.ndarray, vstat: np.ndarray,
    vjump: np.ndarray, theta: np.ndarray, nu: np.ndarray, vth: np.ndarray, vlam: np.ndarray,
    q: np.ndarray,
) -> None:  # fmt: skip
    """The pairs' mean and variance GLR on the innovations ``e``, rows ``a..b-1`` of the
    state, latched; ``stat``, ``vstat`` the statistics, ``jump``, ``vjump`` the reported jump
    times (latched once alarmed); ``theta``, ``nu``, ``vth``, ``vlam`` (rows as ``e``) and
    ``q`` (W,) scratch. Without the variance test ``vstat`` and ``vjump`` are zeros."""
    d, start, m_alarm, m_jt, m_js, m_at = mean
    s_, vstart, hint, v_alarm, v_jt, v_js, v_at = var
    gvr, cir, ctr, identr, vinv = tables
    _mean_rows_inline(a, b, d, e, gvr, cir, ctr, identr, start, k, stat, theta, nu, q)
    _latch_rows(a, b, threshold, k, stat, theta, nu, m_alarm, m_jt, m_js, m_at)
    for i in range(a, b):
        jump[i] = m_jt[i] if m_alarm[i] else theta[i]
    if variance:
        # only vstat >= vthr is used (the decision, the latch): below the threshold the
        # statistic need not be exact, and no logarithm is taken for it
        _variance_floor_inline(a, b, s_, e, vinv, vstart, k, hint, vthr, vstat, vth,
                               vlam[:, 0])  # fmt: skip
        _latch_rows(a, b, vthr, k, vstat, vth, vlam, v_alarm, v_jt, v_js, v_at)
        for i in range(a, b):
            vjump[i] = v_jt[i] if v_alarm[i] else vth[i]
    else:
        for i in range(a, b):
            vstat[i] = 0.0
            vjump[i] = 0


@numba.njit(cache=True, nogil=True)
def monitor_step(
    lo: int, hi: int, k: int, inputs: Any, pair: Any, pair_mean: Any, pair_var: Any,
    pair_tables: Any, pair_params: Any, model_state: Any, model_mean: Any, model_var: Any,
    model_tables: Any, model_params: Any, decide_params: Any, state: Any, outputs: Any,
) -> float:  # fmt: skip
    """One update of the sensor monitor for runs ``lo..hi-1`` (see the module docstring for
    the arguments); returns the largest ``|e|`` fed to the analytical GLRs."""
    y, residual, inhibit, proven = inputs
    bias, bias_var = pair
    q, rv, threshold, vthr, variance = pair_params
    (count, isolated, isolated_at, by_check, onset, failed, failed_at, last, flat, over,
     by_model, unlocated, since_pair, age) = state[:14]  # fmt: skip
    (values, selected, valid, alarm, ratio, inlane, status, can_isolate, can_detect,
     model_alarm, model_statistic) = outputs  # fmt: skip
    persistence, failed_persistence, range_limit, range_samples, flatline_samples = (
        decide_params[0], decide_params[1], decide_params[2], decide_params[3],
        decide_params[4],
    )  # fmt: skip
    model_window, model_wait, onset_tolerance = decide_params[5], decide_params[6], decide_params[7]
    a, b = 3 * lo, 3 * hi
    # the scratch rows of these runs (any values on entry): nothing allocated per call
    (pe, pstat, pjump, pvstat, pvjump, ptheta, pnu, pvth, pvlam, pq, a_test, a_conf, a_quiet,
     a_jump, a_vstat, x0, x1, x2, x3, x4, x5, x6, x7, a_q, pon, since, out,
     out_of_use) = state[14:]  # fmt: skip
    _pair_innovations(lo, hi, y, bias, bias_var, q, rv, pe)
    _pair_tests(a, b, k, pe, pair_mean, pair_var, pair_tables, threshold, vthr, variance, pstat,
                pjump, pvstat, pvjump, ptheta, pnu, pvth, pvlam, pq[lo])  # fmt: skip
    use_model = model_params[0]
    worst = 0.0
    if use_model:
        worst = _analytical_core(
            lo, hi, k, residual, y, inhibit, age, model_state, model_mean, model_var,
            model_tables, model_params[1:], model_statistic, a_vstat, model_alarm, a_jump,
            a_test, a_conf, a_quiet, (x0, x1, x2, x3, x4, x5, x6, x7[lo], a_q[lo]),
        )  # fmt: skip
    else:
        for r in range(lo, hi):
            for j in range(3):
                model_alarm[r, j] = False
                model_statistic[r, j] = 0.0
                a_test[r, j] = False
                a_conf[r, j] = False
                a_quiet[r, j] = False
                a_jump[r, j] = 0
    _decide_rows(
        y, pstat, pjump, pvstat, pvjump, variance, threshold, vthr, persistence,
        failed_persistence, range_limit, range_samples, flatline_samples, k, count, isolated,
        isolated_at, by_check, onset, failed, failed_at, last, flat, over, values, selected,
        valid, alarm, ratio, inlane, status, can_isolate, can_detect, use_model, model_alarm,
        a_test, a_conf, a_quiet, a_jump, model_window, model_wait, onset_tolerance, by_model,
        unlocated, since_pair, proven, pon[lo], since[lo], out[lo], out_of_use[lo], lo, hi,
    )  # fmt: skip
    for r in range(lo, hi):
        age[r] += 1
    return worst


@numba.njit(cache=True, nogil=True, parallel=True)
def _monitor_par(
    b: int, k: int, inputs: Any, pair: Any, pair_mean: Any, pair_var: Any, pair_tables: Any,
    pair_params: Any, model_state: Any, model_mean: Any, model_var: Any, model_tables: Any,
    model_params: Any, decide_params: Any, state: Any, outputs: Any,
) -> float:  # fmt: skip
    n_chunks = (b + RUN_CHUNK - 1) // RUN_CHUNK
    worst = np.zeros(n_chunks)
    for c in numba.prange(n_chunks):
        worst[c] = monitor_step(
            c * RUN_CHUNK, min(b, (c + 1) * RUN_CHUNK), k, inputs, pair, pair_mean, pair_var,
            pair_tables, pair_params, model_state, model_mean, model_var, model_tables,
            model_params, decide_params, state, outputs,
        )  # fmt: skip
    return worst.max()  # type: ignore[no-any-return]


def monitor_rows(b: int, k: int, *args: Any) -> float:
    """:func:`monitor_step` on runs ``0..b-1``: in parallel over chunks of :data:`RUN_CHUNK`
    runs when there are more than :data:`PARALLEL_RUNS` (the same bits)."""
    if b > PARALLEL_RUNS:
        return float(_monitor_par(b, k, *args))
    return float(monitor_step(0, b, k, *args))
