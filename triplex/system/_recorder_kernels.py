"""Compiled kernel of :meth:`~triplex.system.recorders.MetricsRecorder.record` (numba): one
frame's flags, isolations, statuses and peaks for every run, row by row (the same bits alone or
in a batch). The logic is the recorder's (its module docstring: plane 1 by the majority of the
channels that are up); every state array is updated in place.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["record_frame"]

_SENSOR_FAILED, _VOTER_FAILED, _SERVO_FAILED = 4, 5, 3  # the planes' FAILED status codes


@numba.njit(cache=True, nogil=True, inline="always")
def _flags(
    i: int, r: int, k: int, tk: float, flag: np.ndarray, isolated: np.ndarray,
    first: np.ndarray, prev: np.ndarray, false_alarms: np.ndarray, onset: np.ndarray,
    iso_at: np.ndarray,
) -> None:  # fmt: skip
    """Plane ``i``, run ``r``: first flag, rising flags before the plane's fault onset (false
    alarms), isolation (latched; in plane 1 the isolation standing: a sensor the analytical
    check re-admits is no longer isolated, :mod:`triplex.sensors.monitor`)."""
    for c in range(3):
        f = flag[c]
        if f and first[i, r, c] < 0:
            first[i, r, c] = k
        if f and not prev[i, r, c] and tk < onset[i, r, c]:
            false_alarms[i, r, c] += 1
        prev[i, r, c] = f
        if isolated[c] and iso_at[i, r, c] < 0:
            iso_at[i, r, c] = k
        elif i == 0 and not isolated[c]:
            iso_at[i, r, c] = -1


@numba.njit(cache=True, nogil=True)
def _proofs(lo: int, hi: int, k: int, up: np.ndarray, proven: np.ndarray, proven_at: np.ndarray,
            proven_by: np.ndarray, proof_split: np.ndarray) -> None:  # fmt: skip
    """Runs ``lo..hi-1``: the first frame a channel that is up proved each sender two-faced,
    how many of the channels up did in that frame, and whether the channels up disagreed (a
    loop over rows inside: a call per row passing these arrays costs numba's reference
    counting, tens of nanoseconds, :func:`triplex.sensors._glrt_kernels._latch_rows`)."""
    for r in range(lo, hi):
        n_up = int(up[r, 0]) + int(up[r, 1]) + int(up[r, 2])
        split = False
        for s in range(3):
            n = 0
            for c in range(3):
                n += int(proven[r, c, s] and up[r, c])
            if n > 0 and proven_at[r, s] < 0:
                proven_at[r, s] = k
                proven_by[r, s] = n
            split = split or (n > 0 and n < n_up)
        proof_split[r] += int(split)


@numba.njit(cache=True, nogil=True)
def _fault_peaks(lo: int, hi: int, tk: float, f_t: np.ndarray, fault_at: np.ndarray,
                 fault_peak: np.ndarray) -> None:  # fmt: skip
    """Runs ``lo..hi-1``: each fault's peak ``|F_t|`` over the 0.3 s after its onset (numpy's
    maximum: a NaN wins)."""
    for r in range(lo, hi):
        af = abs(f_t[r])
        for i in range(fault_at.shape[0]):
            at = fault_at[i, r]
            if tk >= at and tk < at + 0.3 and not af <= fault_peak[i, r]:
                fault_peak[i, r] = af


@numba.njit(cache=True, nogil=True)
def record_frame(
    lo: int,
    hi: int,
    k: int,
    tk: float,
    up: np.ndarray,  # (B, 3) bool
    sensor_flag: np.ndarray,  # (B, 3, 3) bool [channel, sensor]
    sensor_isolated: np.ndarray,  # (B, 3, 3) bool
    sensor_status: np.ndarray,  # (B, 3) int64
    node_flagged: np.ndarray,  # (B, 3) bool
    node_isolated: np.ndarray,  # (B, 3) bool
    node_status: np.ndarray,  # (B,) int64
    miscompare: np.ndarray,  # (B, 3) bool
    active: np.ndarray,  # (B, 3) bool
    servo_status: np.ndarray,  # (B,) int64
    failsafe: np.ndarray,  # (B, 3) bool
    omitted: np.ndarray,  # (B, 3) bool
    f_t: np.ndarray,  # (B,)
    delta: np.ndarray,  # (B,)
    first_fault: np.ndarray,  # (B,) s
    # state, in place (planes sensor, controller, actuator on the first axis)
    first: np.ndarray,  # (3, B, 3)
    prev: np.ndarray,  # (3, B, 3) bool
    false_alarms: np.ndarray,  # (3, B, 3)
    onset: np.ndarray,  # (3, B, 3) s
    iso_at: np.ndarray,  # (3, B, 3)
    failed_at: np.ndarray,  # (3, B)
    status: np.ndarray,  # (3, B)
    worst_sensor_status: np.ndarray,  # (B,)
    channel_sensor_status: np.ndarray,  # (B, 3)
    isolated_by: np.ndarray,  # (B, 3)
    disagree_at: np.ndarray,  # (B,)
    failsafe_at: np.ndarray,  # (B, 3)
    system_failsafe_at: np.ndarray,  # (B,)
    down_at: np.ndarray,  # (B, 3)
    omitted_frames: np.ndarray,  # (B, 3)
    peak_after_first: np.ndarray,  # (B,)
    peak_delta: np.ndarray,  # (B,)
    fault_at: np.ndarray,  # (F, B) s: each fault's onset
    fault_peak: np.ndarray,  # (F, B): peak |F_t| in the 0.3 s after it
    proven: np.ndarray,  # (B, 3, 3) bool [receiver, sender]: SM(1)'s proofs of this frame
    proven_at: np.ndarray,  # (B, 3)
    proven_by: np.ndarray,  # (B, 3)
    proof_split: np.ndarray,  # (B,)
) -> None:
    """Rows (runs) ``lo..hi-1`` of frame ``k`` at ``tk`` s."""
    flag = np.empty(3, dtype=np.bool_)
    iso = np.empty(3, dtype=np.bool_)
    st = np.empty(3, dtype=np.int64)
    for r in range(lo, hi):
        # Plane 1: the majority of the channels that are up (2 of 3, 2 of 2, 1 of 1).
        n_up = int(up[r, 0]) + int(up[r, 1]) + int(up[r, 2])
        need = 2 if n_up >= 2 else 1
        for s in range(3):
            nf = 0
            ni = 0
            for c in range(3):
                if up[r, c]:
                    nf += int(sensor_flag[r, c, s])
                    ni += int(sensor_isolated[r, c, s])
            flag[s] = nf >= need
            iso[s] = ni >= need
            isolated_by[r, s] = ni
        _flags(0, r, k, tk, flag, iso, first, prev, false_alarms, onset, iso_at)
        for c in range(3):
            st[c] = sensor_status[r, c] if up[r, c] else -1
            channel_sensor_status[r, c] = st[c]
        # sorted statuses: median of 3, the worse of 2, FAILED with nobody up
        a, b, c3 = st[0], st[1], st[2]
        small, large = min(a, b), max(a, b)
        mid = max(small, min(large, c3))
        top = max(large, c3)
        major = mid if n_up == 3 else top
        if n_up == 0:
            major = _SENSOR_FAILED
        status[0, r] = major
        if major == _SENSOR_FAILED and failed_at[0, r] < 0:
            failed_at[0, r] = k
        worst_sensor_status[r] = _SENSOR_FAILED if n_up == 0 else top
        # do the channels that are up disagree on which sensors are isolated?
        ref = 0
        for c in range(3):
            if up[r, c]:
                ref = c
                break
        differ = False
        for c in range(3):
            if up[r, c]:
                for s in range(3):
                    ref_iso = up[r, ref] and sensor_isolated[r, ref, s]
                    if sensor_isolated[r, c, s] != ref_iso:
                        differ = True
        if differ and disagree_at[r] < 0:
            disagree_at[r] = k
        # Plane 2: the voting node.
        _flags(1, r, k, tk, node_flagged[r], node_isolated[r], first, prev, false_alarms,
               onset, iso_at)  # fmt: skip
        status[1, r] = node_status[r]
        if node_status[r] == _VOTER_FAILED and failed_at[1, r] < 0:
            failed_at[1, r] = k
        # Plane 3: the lane monitor.
        for c in range(3):
            iso[c] = not active[r, c]
        _flags(2, r, k, tk, miscompare[r], iso, first, prev, false_alarms, onset, iso_at)
        status[2, r] = servo_status[r]
        if servo_status[r] == _SERVO_FAILED and failed_at[2, r] < 0:
            failed_at[2, r] = k
        # The channels. The system is fail-passive when the command words that arrived make
        # the lanes' select zero by the channels' choice: a majority of them fail-passive (2 of
        # 3: the mid value; 2 of 2: the mean; 1 of 1).
        n_fs = 0
        n_arrived = 0
        for c in range(3):
            fs = failsafe[r, c] and up[r, c]
            arrived = up[r, c] and not omitted[r, c]
            n_arrived += int(arrived)
            n_fs += int(fs and arrived)
            if fs and failsafe_at[r, c] < 0:
                failsafe_at[r, c] = k
            if not up[r, c] and down_at[r, c] < 0:
                down_at[r, c] = k
            omitted_frames[r, c] += int(omitted[r, c])
        if 2 * n_fs > n_arrived and system_failsafe_at[r] < 0:
            system_failsafe_at[r] = k
        # Peaks.
        af = abs(f_t[r])
        if tk >= first_fault[r]:
            peak_after_first[r] = max(peak_after_first[r], af)
        peak_delta[r] = max(peak_delta[r], abs(delta[r]))
    _fault_peaks(lo, hi, tk, f_t, fault_at, fault_peak)
    _proofs(lo, hi, k, up, proven, proven_at, proven_by, proof_split)
