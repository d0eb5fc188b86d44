"""Compiled kernel of :meth:`~triplex.sensors.monitor.SensorMonitor.update` after its tests
(numba): each sensor's in-lane checks (range, flat line), the pair alarms, the isolation logic
of eq. 11, the status and the validated values, row by row (the same bits alone or in a batch).
The state arrays are updated in place; the logic is the monitor's (its module and class
docstrings).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["decide"]

# SensorStatus codes (triplex.sensors.monitor)
_ALL_GOOD, _DISAGREEMENT, _ONE_ISOLATED, _SIMPLEX, _FAILED = 0, 1, 2, 3, 4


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
    pon = np.empty(3, dtype=np.int64)
    since = np.empty(3, dtype=np.int64)
    out = np.empty(3, dtype=np.bool_)
    out_of_use = np.empty(3, dtype=np.bool_)
    for r in range(y.shape[0]):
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
