"""Compiled kernel of :meth:`~triplex.sensors.monitor.SensorMonitor.update` after its tests
(numba): the pair alarms, the isolation logic of eq. 11, the status and the validated values,
row by row (the same bits alone or in a batch). The state arrays are updated in place; the
logic is the monitor's (its module and class docstrings).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["decide"]

# SensorStatus codes (triplex.sensors.monitor)
_ALL_GOOD, _DISAGREEMENT, _ONE_ISOLATED, _FAILED = 0, 1, 2, 3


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
    k: int,
    count: np.ndarray,  # (B, 3) in place
    isolated: np.ndarray,  # (B, 3) bool, in place
    isolated_at: np.ndarray,  # (B, 3) in place
    onset: np.ndarray,  # (B, 3) in place
    failed: np.ndarray,  # (B,) bool, in place
    failed_at: np.ndarray,  # (B,) in place
    values: np.ndarray,  # (B, 3) out
    selected: np.ndarray,  # (B,) out
    valid: np.ndarray,  # (B,) out
    alarm: np.ndarray,  # (B, 3) bool out
    ratio: np.ndarray,  # (B, 3) out: mean statistic / threshold
    status: np.ndarray,  # (B,) out
    can_isolate: np.ndarray,  # (B,) out
    can_detect: np.ndarray,  # (B,) out
) -> None:
    pon = np.empty(3, dtype=np.int64)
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
        # eq. 11: sensor s is isolated when exactly the two pairs containing it alarm
        cand = -1
        if code == 3:
            cand = 1
        elif code == 5:
            cand = 0
        elif code == 6:
            cand = 2
        if n_iso == 0 and not failed[r] and cand >= 0:
            isolated[r, cand] = True
            isolated_at[r, cand] = k
            pa, pb = (cand + 2) % 3, cand  # pairs (s-1, s) and (s, s+1)
            onset[r, cand] = min(pon[pa], pon[pb])
        elif n_iso == 1 and not failed[r]:
            # after one isolation only the remaining pair is meaningful: its alarm is a
            # second fault that cannot be located
            iso = 0 if isolated[r, 0] else (1 if isolated[r, 1] else 2)
            # (FAILED latches: the pair must exceed for failed_persistence steps in a row, so a
            # one-sample false alarm of the two healthy sensors left never fails the plane)
            if count[r, (iso + 1) % 3] >= max(persistence, failed_persistence):
                failed[r] = True
                failed_at[r] = k
        n_iso = int(isolated[r, 0]) + int(isolated[r, 1]) + int(isolated[r, 2])
        s = _ALL_GOOD
        if n_iso == 0 and code != 0:
            s = _DISAGREEMENT
        if n_iso == 1:
            s = _ONE_ISOLATED
        if failed[r]:
            s = _FAILED
        status[r] = s
        # One pair alone alarming (code 1, 2 or 4): one of its two sensors is suspect and the
        # third agrees with both, so the mid value of three still lies between two good
        # readings: it is vouched for. All three pairs (two faults): it is not.
        single_pair = code == 1 or code == 2 or code == 4
        valid[r] = s == _ALL_GOOD or s == _ONE_ISOLATED or (s == _DISAGREEMENT and single_pair)
        can_isolate[r] = n_iso == 0
        can_detect[r] = n_iso <= 1 and not failed[r]
        total = y[r, 0] + y[r, 1] + y[r, 2]
        for j in range(3):
            values[r, j] = (total - y[r, j]) / 2.0 if isolated[r, j] else y[r, j]
        lo = min(values[r, 0], values[r, 1])
        hi = max(values[r, 0], values[r, 1])
        selected[r] = max(lo, min(hi, values[r, 2]))
