"""Compiled kernel of :meth:`~triplex.processors.output_check.GainOutputCheck.read_back`
(numba): the words a processor sent read back against those it intended, row by row, the state
arrays updated in place.

Integer words and counters only, so the kernel gives exactly the bits of the numpy expressions
it replaces (``tests/test_output_check.py`` runs both on random streams): about 3 ms of a 78 ms
frame at B = 10,000 (30,000 processors; issue 20's profile).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from triplex._kernels import cabs, cmul

__all__ = ["plausible_step", "read_back_step", "small_gain_ratio"]


@numba.njit(cache=True, nogil=True)
def read_back_step(
    meant: np.ndarray,  # (R, n) int64: the intended words
    now: np.ndarray,  # (R, n) int64: the words sent
    skip: np.ndarray,  # (R,) bool: an omission kept the frame off the bus
    wrap_frames: int,
    stuck_frames: int,
    stuck_lsb: int,
    top: int,
    differs_for: np.ndarray,  # (R,) int64, in place
    unchanged: np.ndarray,  # (R, n) int64, in place
    intended_then: np.ndarray,  # (R, n) int64, in place
    sent: np.ndarray,  # (R, n) int64, in place
    wrapped: np.ndarray,  # (R,) bool, in place (latched)
    stuck: np.ndarray,  # (R,) bool, in place (latched)
) -> None:
    """One frame of the read-back (see the method): ``wrapped`` after ``wrap_frames`` frames in
    a row with a sent word not the intended one (0: off); ``stuck`` when a word sent unchanged
    for ``stuck_frames`` frames (0: off) is off the rails while the intended one moved at least
    ``stuck_lsb`` since the sent one last changed."""
    n = meant.shape[1]
    for r in range(meant.shape[0]):
        if skip[r]:
            if wrap_frames > 0:
                wrapped[r] = wrapped[r] or differs_for[r] >= wrap_frames
            continue
        if wrap_frames > 0:
            differs = False
            for j in range(n):
                if now[r, j] != meant[r, j]:
                    differs = True
            differs_for[r] = differs_for[r] + 1 if differs else 0
            wrapped[r] = wrapped[r] or differs_for[r] >= wrap_frames
        hit = False
        for j in range(n):
            if now[r, j] != sent[r, j]:
                unchanged[r, j] = 0
                intended_then[r, j] = meant[r, j]
            else:
                unchanged[r, j] += 1
            sent[r, j] = now[r, j]
            if (
                stuck_frames > 0
                and unchanged[r, j] >= stuck_frames
                and abs(meant[r, j] - intended_then[r, j]) >= stuck_lsb
                and now[r, j] > 0
                and now[r, j] < top
            ):
                hit = True
        stuck[r] = stuck[r] or hit


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _small_gain_row(
    words: np.ndarray, r: int, q: np.ndarray, design: np.ndarray, reference: np.ndarray,
    scale: np.ndarray, mid: float, lsb: float,
) -> float:  # fmt: skip
    """:meth:`SmallGainBound.ratio` of row ``r``: the words decoded as the codec decodes them
    (``reference + scale * (w - mid) * lsb``), less the design gains, summed against ``q``
    (W, 2 n) in the order of the gains, the largest ``abs`` over the grid (NaN wins)."""
    m = words.shape[1]
    d = np.empty(m)
    for p in range(m):
        d[p] = (reference[p] + scale[p] * (float(words[r, p]) - mid) * lsb) - design[p]
    best = math.nan
    for w in range(q.shape[0]):
        ar = 0.0
        ai = 0.0
        for p in range(m):
            pr, pi = cmul(d[p], 0.0, q[w, p].real, q[w, p].imag)
            ar = ar + pr
            ai = ai + pi
        v = cabs(ar, ai)
        if w == 0 or (not math.isnan(best) and (math.isnan(v) or v > best)):
            best = v
    return best


@numba.njit(cache=True, nogil=True, error_model="numpy")
def small_gain_ratio(
    words: np.ndarray, q: np.ndarray, design: np.ndarray, reference: np.ndarray,
    scale: np.ndarray, mid: float, lsb: float, out: np.ndarray,
) -> None:  # fmt: skip
    """:meth:`SmallGainBound.ratio` of every row of ``words`` (R, 2 n) int64 into ``out`` (R,)."""
    for r in range(words.shape[0]):
        out[r] = _small_gain_row(words, r, q, design, reference, scale, mid, lsb)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def plausible_step(
    lo: int, hi: int,
    checked: np.ndarray, ratio: np.ndarray, implausible: np.ndarray,
    q: np.ndarray, design: np.ndarray, reference: np.ndarray, scale: np.ndarray, mid: float,
    lsb: float, limit: float,
    intended: np.ndarray,
) -> None:  # fmt: skip
    """One frame of :meth:`GainOutputCheck.plausible` for rows ``lo .. hi - 1``: the ratio of
    the intended words (R, 2 n) int64 recomputed where they moved from ``checked`` (R, 2 n)
    int64 (in place, with ``ratio`` (R,) float64), ``implausible`` (R,) bool latched above
    ``limit``. ``q`` (W, 2 n) complex128, ``design``, ``reference``, ``scale`` (2 n,) float64,
    ``mid``, ``lsb``: :class:`SmallGainBound`'s and its codec's parameters."""
    m = intended.shape[1]
    for r in range(lo, hi):
        moved = False
        for j in range(m):
            if intended[r, j] != checked[r, j]:
                moved = True
        if moved:
            ratio[r] = _small_gain_row(intended, r, q, design, reference, scale, mid, lsb)
            for j in range(m):
                checked[r, j] = intended[r, j]
        implausible[r] = implausible[r] or ratio[r] > limit
