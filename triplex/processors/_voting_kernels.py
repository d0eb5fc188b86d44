"""Compiled kernel of :meth:`~triplex.processors.voting.MajorityVoter.vote` (numba): one frame
of the voting node for every run, row by row (the same bits alone or in a batch).

The logic is the voter's (its module docstring, eq. 12-18 with ``|P|`` and the corrected Boolean
isolation); the state arrays are updated in place.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["vote_step"]

# VoterStatus codes (triplex.processors.voting)
_NOMINAL, _CONFIRMING, _DEGRADED, _HOLDING, _FAILED = 0, 1, 2, 3, 4


@numba.njit(cache=True, nogil=True)
def vote_step(
    w: np.ndarray,  # (R, 3) int64 words
    threshold: float,
    persistence: int,
    frame: int,
    isolated: np.ndarray,  # (R, 3) bool, in place
    isolated_at: np.ndarray,  # (R, 3) int64, in place
    counts: np.ndarray,  # (R, 3) int64, in place
    undecided_n: np.ndarray,  # (R,) int64, in place
    failed: np.ndarray,  # (R,) bool, in place
    hold: np.ndarray,  # (R,) float64, in place
    out: np.ndarray,  # (R,) out
    status: np.ndarray,  # (R,) int64 out
    valid: np.ndarray,  # (R,) bool out
    flags: np.ndarray,  # (R, 3) bool out
) -> None:
    y = np.empty(3)
    lk = np.empty(3, dtype=np.bool_)
    newly = np.empty(3, dtype=np.bool_)
    for r in range(w.shape[0]):
        for i in range(3):
            y[i] = float(w[r, i])
        for i in range(3):  # eq. 12-15: pair i compares channels i and i + 1
            flags[r, i] = abs(y[i] - y[(i + 1) % 3]) > threshold
        f1, f2, f3 = flags[r, 0], flags[r, 1], flags[r, 2]
        n_in = 3 - (int(isolated[r, 0]) + int(isolated[r, 1]) + int(isolated[r, 2]))
        three = n_in == 3 and not failed[r]
        two = n_in == 2 and not failed[r]
        # eq. 16-18 (corrected): channel c miscompares when exactly its two pairs flag
        lk[0] = f1 and f3 and not f2 and three
        lk[1] = f1 and f2 and not f3 and three
        lk[2] = f2 and f3 and not f1 and three
        any_lk = lk[0] or lk[1] or lk[2]
        for i in range(3):
            counts[r, i] = counts[r, i] + 1 if lk[i] else 0
            newly[i] = counts[r, i] >= persistence
        iso_idx = 0  # first channel isolated before this frame (0 if none)
        for i in range(3):
            if isolated[r, i] and not newly[i]:
                iso_idx = i
                break
        for i in range(3):
            if newly[i]:
                isolated_at[r, i] = frame
                isolated[r, i] = True
                counts[r, i] = 0
        no_majority = three and f1 and f2 and f3
        two_disagree = two and flags[r, (iso_idx + 1) % 3]
        undecided = no_majority or two_disagree
        undecided_n[r] = undecided_n[r] + 1 if undecided else 0
        if undecided_n[r] >= persistence:
            failed[r] = True
        lo = min(y[0], y[1])
        hi = max(y[0], y[1])
        mid = max(lo, min(hi, y[2]))
        n_now = 0
        acc = 0.0
        for i in range(3):
            if not isolated[r, i]:
                n_now += 1
                acc += y[i]
        mean_good = acc / max(n_now, 1) if n_now > 0 else 0.0
        o = mid if n_now == 3 else mean_good
        vouched = not undecided and not failed[r] and n_now >= 2
        if not vouched:
            o = hold[r]
        hold[r] = o
        out[r] = o
        valid[r] = vouched
        s = _NOMINAL
        if three and any_lk and n_now == 3:
            s = _CONFIRMING
        if n_now == 2:
            s = _DEGRADED
        if undecided:
            s = _HOLDING
        if failed[r]:
            s = _FAILED
        status[r] = s
