"""Compiled step of :meth:`~triplex.system.node.VotingNode.step` (numba): one frame of the voting
node for runs ``lo..hi-1``, row by row (the same bits alone or in a batch).

It is the node's only implementation: per run, one voter row per gain word
(:func:`triplex.processors._voting_kernels._vote_row`, eq. 12-18 with ``|P|`` and the corrected
Boolean isolation), the voted word rounded half up, the corrected isolation ``L`` of eq. 16-18
(:func:`triplex.processors.parity.isolate`) of each word's flags, the processors' event count
(:func:`triplex._health_kernels._event_row`) and the status word
(:func:`triplex.system.words.status_word`'s bits: bit ``c`` a miscompare of channel ``c``,
bit ``3 + c`` its isolation).

``node_step(lo, hi, words, missing, threshold, persistence, frame, isolated, isolated_at,
by_omission, counts, om_counts, undecided, failed, hold, iso, ev_count, ev_since, ev_previous,
ev_tripped, window, events, enabled, out_frame, flagged, viso, status)``; ``B`` runs, ``n``
gain words, voter row ``r * n + i`` is word ``i`` of run ``r``:

- inputs: ``words`` (B, n, 3) int64 (checked words of ``bits`` bits), ``missing`` (B, 3) bool
  (the processors whose frame did not arrive);
- voter parameters: ``threshold`` float (LSB), ``persistence`` int, ``frame`` int (the voter's
  frame count: the caller adds one after each step);
- voter state (:class:`~triplex.processors.voting.MajorityVoter`, in place): ``isolated``
  (B n, 3) bool, ``isolated_at`` (B n, 3) int64, ``by_omission`` (B n, 3) bool, ``counts``,
  ``om_counts`` (B n, 3) int64, ``undecided`` (B n,) int64, ``failed`` (B n,) bool, ``hold``
  (B n,) float64;
- node state (in place): ``iso`` (B, 3) bool, the processors isolated on every word from this
  frame on (``force``);
- event counter (:class:`~triplex.health.EventCounter`, in place): ``ev_count``, ``ev_since``
  (B, 3) int64, ``ev_previous``, ``ev_tripped`` (B, 3) bool; parameters ``window`` int
  (samples), ``events`` int, ``enabled`` bool;
- outputs: ``out_frame`` (B, n + 1) int64 (the voted words, then the status word), ``flagged``
  (B, 3) bool (a miscompare ``L_c`` of any word, or the frame missing), ``viso`` (B, 3) bool
  (isolated on any word, latched), ``status`` (B,) int64 (the worst
  :class:`~triplex.processors.voting.VoterStatus`).
"""

from __future__ import annotations

import numba
import numpy as np

from triplex._health_kernels import _event_row
from triplex.processors._voting_kernels import _vote_row

__all__ = ["node_step"]

_ISOLATED_SHIFT = 3  # triplex.system.words: isolated bits after the three miscompare bits


@numba.njit(cache=True, nogil=True)
def node_step(
    lo: int, hi: int, words: np.ndarray, missing: np.ndarray, threshold: float,
    persistence: int, frame: int, isolated: np.ndarray, isolated_at: np.ndarray,
    by_omission: np.ndarray, counts: np.ndarray, om_counts: np.ndarray, undecided: np.ndarray,
    failed: np.ndarray, hold: np.ndarray, iso: np.ndarray, ev_count: np.ndarray,
    ev_since: np.ndarray, ev_previous: np.ndarray, ev_tripped: np.ndarray, window: int,
    events: int, enabled: bool, out_frame: np.ndarray, flagged: np.ndarray, viso: np.ndarray,
    status: np.ndarray,
) -> None:  # fmt: skip
    """One frame of the voting node for runs ``lo..hi-1`` (the module docstring)."""
    n = words.shape[1]
    y = np.empty(3)
    fl = np.empty(3, dtype=np.bool_)
    lk = np.empty(3, dtype=np.bool_)
    use = np.empty(3, dtype=np.bool_)
    mis = np.empty(3, dtype=np.bool_)
    ok = np.empty(3, dtype=np.bool_)
    trip = np.empty(3, dtype=np.bool_)
    for r in range(lo, hi):
        worst = 0
        for c in range(3):
            mis[c] = False
            viso[r, c] = False
        for i in range(n):
            vr = r * n + i
            for c in range(3):
                y[c] = float(words[r, i, c])
            o, s, _ = _vote_row(
                vr, r, y, missing, iso, threshold, persistence, frame, isolated, isolated_at,
                by_omission, counts, om_counts, undecided, failed, hold, fl, lk, use,
            )  # fmt: skip
            # a word: the mean of two may be half an LSB, rounded half up
            out_frame[r, i] = int(np.floor(o + 0.5))
            # the corrected isolation L of eq. 16-18 on this word's flags (a miscompare)
            mis[0] = mis[0] or (fl[0] and fl[2] and not fl[1])
            mis[1] = mis[1] or (fl[0] and fl[1] and not fl[2])
            mis[2] = mis[2] or (fl[1] and fl[2] and not fl[0])
            for c in range(3):
                viso[r, c] = viso[r, c] or isolated[vr, c]
            worst = max(worst, s)
        word = 0
        for c in range(3):
            flagged[r, c] = mis[c] or missing[r, c]
            ok[c] = not viso[r, c]
            word += int(mis[c]) << c
            word += int(viso[r, c]) << (c + _ISOLATED_SHIFT)
        out_frame[r, n] = word
        status[r] = worst
        # intermittent-fault accounting (triplex.health): a processor whose miscompares or
        # omissions keep coming back without confirming is isolated at its events-th event,
        # on every word from the next frame on (force), as an isolation on one word is
        _event_row(r, ev_count, ev_since, ev_previous, ev_tripped, window, events, enabled,
                   flagged[r], ok, trip)  # fmt: skip
        for c in range(3):
            iso[r, c] = viso[r, c] or trip[c]
