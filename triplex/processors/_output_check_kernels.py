"""Compiled kernel of :meth:`~triplex.processors.output_check.GainOutputCheck.read_back`
(numba): the words a processor sent read back against those it intended, row by row, the state
arrays updated in place.

Integer words and counters only, so the kernel gives exactly the bits of the numpy expressions
it replaces (``tests/test_output_check.py`` runs both on random streams): about 3 ms of a 78 ms
frame at B = 10,000 (30,000 processors; issue 20's profile).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["read_back_step"]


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
