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
_NOMINAL, _CONFIRMING, _DEGRADED, _SIMPLEX, _HOLDING, _FAILED = 0, 1, 2, 3, 4, 5


@numba.njit(cache=True, nogil=True, inline="always")
def _vote_row(
    r: int, rm: int, y: np.ndarray, missing: np.ndarray, force: np.ndarray, threshold: float,
    persistence: int, frame: int, isolated: np.ndarray, isolated_at: np.ndarray,
    by_omission: np.ndarray, counts: np.ndarray, om_counts: np.ndarray,
    undecided_n: np.ndarray, failed: np.ndarray, hold: np.ndarray, fl: np.ndarray,
    lk: np.ndarray, use: np.ndarray,
) -> tuple[float, int, bool]:  # fmt: skip
    """One voter row ``r`` (its state) on the words ``y`` (3,) float, with the ``missing`` and
    ``force`` flags of row ``rm`` (the node's run: the same for every gain word of it); writes
    the parity flags of eq. 15 to ``fl`` (3,) (``lk``, ``use``: (3,) scratch) and returns
    ``(output, status, valid)``."""
    for i in range(3):
        if force[rm, i] and not isolated[r, i]:
            isolated[r, i] = True
            isolated_at[r, i] = frame
            counts[r, i] = 0
        # a word missing for `persistence` frames isolates its channel as omitted: it
        # announced itself, and it never counts as a disagreement against the others
        om_counts[r, i] = om_counts[r, i] + 1 if missing[rm, i] else 0
        if om_counts[r, i] >= persistence and not isolated[r, i]:
            isolated[r, i] = True
            isolated_at[r, i] = frame
            by_omission[r, i] = True
            counts[r, i] = 0
        use[i] = not isolated[r, i] and not missing[rm, i]
    for i in range(3):  # eq. 12-15 on the words that arrived: pair i is channels i, i + 1
        j = (i + 1) % 3
        fl[i] = use[i] and use[j] and abs(y[i] - y[j]) > threshold
    f1, f2, f3 = fl[0], fl[1], fl[2]
    n_use = int(use[0]) + int(use[1]) + int(use[2])
    three = n_use == 3 and not failed[r]
    # eq. 16-18 (corrected): channel c miscompares when exactly its two pairs flag
    lk[0] = f1 and f3 and not f2 and three
    lk[1] = f1 and f2 and not f3 and three
    lk[2] = f2 and f3 and not f1 and three
    any_lk = lk[0] or lk[1] or lk[2]
    for i in range(3):
        counts[r, i] = counts[r, i] + 1 if lk[i] else 0
        if counts[r, i] >= persistence:
            isolated_at[r, i] = frame
            isolated[r, i] = True
            counts[r, i] = 0
    no_majority = three and f1 and f2 and f3
    # two words to compare (one channel isolated or missing): disagreeing, they blame neither
    two_disagree = n_use == 2 and not failed[r] and (f1 or f2 or f3)
    n_in = 0
    n_now = 0
    acc = 0.0
    for i in range(3):
        if not isolated[r, i]:
            n_in += 1
            if not missing[rm, i]:
                n_now += 1
                acc += y[i]
    # one channel left and the other two isolated (at least one by its own omission, as a
    # comparison never isolates with two left): it runs alone, vouched by their announcement
    simplex = n_in == 1 and n_now == 1
    undecided = no_majority or two_disagree
    undecided_n[r] = undecided_n[r] + 1 if undecided else 0
    if undecided_n[r] >= persistence or n_in == 0:
        failed[r] = True
    lo = min(y[0], y[1])
    hi = max(y[0], y[1])
    mid = max(lo, min(hi, y[2]))
    o = mid if n_now == 3 else (acc / n_now if n_now > 0 else 0.0)
    vouched = not undecided and not failed[r] and (n_now >= 2 or simplex)
    if not vouched:
        o = hold[r]
    hold[r] = o
    s = _NOMINAL
    if n_in == 3 and (any_lk or n_now < 3):
        s = _CONFIRMING
    if n_in == 2:
        s = _DEGRADED
    if simplex:
        s = _SIMPLEX
    if not vouched:
        s = _HOLDING
    if failed[r]:
        s = _FAILED
    return o, s, vouched


@numba.njit(cache=True, nogil=True)
def vote_step(
    w: np.ndarray,  # (R, 3) int64 words
    missing: np.ndarray,  # (R, 3) bool: the word did not arrive (an omission announces itself)
    force: np.ndarray,  # (R, 3) bool: isolate now (the node: isolated on another word)
    threshold: float,
    persistence: int,
    frame: int,
    isolated: np.ndarray,  # (R, 3) bool, in place
    isolated_at: np.ndarray,  # (R, 3) int64, in place
    by_omission: np.ndarray,  # (R, 3) bool, in place: isolated because its word stopped
    counts: np.ndarray,  # (R, 3) int64, in place
    om_counts: np.ndarray,  # (R, 3) int64, in place
    undecided_n: np.ndarray,  # (R,) int64, in place
    failed: np.ndarray,  # (R,) bool, in place
    hold: np.ndarray,  # (R,) float64, in place
    out: np.ndarray,  # (R,) out
    status: np.ndarray,  # (R,) int64 out
    valid: np.ndarray,  # (R,) bool out
    flags: np.ndarray,  # (R, 3) bool out
) -> None:
    """One frame of :meth:`MajorityVoter.vote` for every row (:func:`_vote_row`)."""
    y = np.empty(3)
    lk = np.empty(3, dtype=np.bool_)
    use = np.empty(3, dtype=np.bool_)
    for r in range(w.shape[0]):
        for i in range(3):
            y[i] = float(w[r, i])
        out[r], status[r], valid[r] = _vote_row(
            r, r, y, missing, force, threshold, persistence, frame, isolated, isolated_at,
            by_omission, counts, om_counts, undecided_n, failed, hold, flags[r], lk, use,
        )  # fmt: skip
