"""Compiled kernels of SM(1)'s relay and decision (:mod:`triplex.system.agreement`).

Integer arithmetic on 12-bit words and flags only, so the kernels give exactly the bits of the
numpy expressions they replace (``tests/test_agreement.py`` compares them on every pattern of
valid copies): the batched engine called those once per frame on ``(B, 3, 3, 3)`` arrays, about
9 ms of a 78 ms frame at B = 10,000 (issue 20's profile).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["agree_groups", "agree_rows", "relay_copies", "relay_rows"]


@numba.njit(cache=True, nogil=True, inline="always")
def _agree_one(w: np.ndarray, ok: np.ndarray, omitted: int) -> tuple[int, bool, bool]:
    """One group of copies ``w`` (3,) with their validity ``ok`` (3,): the agreed word, proven,
    arrived (see :func:`agree_groups`)."""
    n_ok = 0
    lo = np.iinfo(np.int64).max
    hi = -1
    total = 0
    for a in range(3):
        if ok[a]:
            x = w[a]
            n_ok += 1
            total += x
            lo = min(lo, x)
            hi = max(hi, x)
    if n_ok == 0:
        word = omitted
    elif n_ok == 3:
        word = total - lo - hi
    else:
        word = lo
    return word, n_ok >= 2 and lo != hi, n_ok > 0


@numba.njit(cache=True, nogil=True)
def agree_groups(
    w: np.ndarray,  # (G, 3) int64: one receiver's copies of one sender's word, by addressee
    ok: np.ndarray,  # (G, 3) bool: the copy reached the receiver with a valid code
    omitted: int,
    words: np.ndarray,  # (G,) int64 out: the agreed word (``omitted`` if no valid copy)
    proven: np.ndarray,  # (G,) bool out: two valid copies differ
    arrived: np.ndarray,  # (G,) bool out: at least one valid copy
) -> None:
    """Per group: the valid copies' common value, or their median (of three the middle, of two
    the lower) when they differ (``proven``); see :func:`~triplex.system.agreement.agree`."""
    for g in range(w.shape[0]):
        words[g], proven[g], arrived[g] = _agree_one(w[g], ok[g], omitted)


@numba.njit(cache=True, nogil=True)
def agree_rows(
    lo: int,
    hi: int,
    copies: np.ndarray,  # (B, n, 3, 3) int64: receiver, sender, addressee
    valid: np.ndarray,  # (B, n, 3, 3) bool
    omitted: int,
    words: np.ndarray,  # (B, n, 3) int64 out
    proven: np.ndarray,  # (B, n, 3) bool out
    arrived: np.ndarray,  # (B, n, 3) bool out
) -> None:
    """:func:`agree_groups` on the runs ``lo..hi-1`` of ``(B, n, 3, 3)`` copies (the frame
    kernel's chunk)."""
    for b in range(lo, hi):
        for i in range(copies.shape[1]):
            for s in range(3):
                words[b, i, s], proven[b, i, s], arrived[b, i, s] = _agree_one(
                    copies[b, i, s], valid[b, i, s], omitted
                )


@numba.njit(cache=True, nogil=True)
def relay_rows(
    lo: int,
    hi: int,
    received: np.ndarray,  # (B, 3, 3) int64: receiver, sender
    omitted: np.ndarray,  # (B, 3) bool: channels whose frames did not arrive
    copies: np.ndarray,  # (B, 3, 3, 3) int64 out: receiver, sender, addressee
    valid: np.ndarray,  # (B, 3, 3, 3) bool out
) -> None:
    """Receiver ``i``'s copy of sender ``s``'s word addressed to ``a`` is what ``a`` received;
    it holds it if the sender's frame arrived and, for ``a != i``, ``a``'s relay did (runs
    ``lo..hi-1``)."""
    for b in range(lo, hi):
        for i in range(3):
            for s in range(3):
                for a in range(3):
                    copies[b, i, s, a] = received[b, a, s]
                    valid[b, i, s, a] = not omitted[b, s] and (a == i or not omitted[b, a])


@numba.njit(cache=True, nogil=True)
def relay_copies(
    received: np.ndarray,  # (B, 3, 3) int64: receiver, sender
    omitted: np.ndarray,  # (B, 3) bool: channels whose frames did not arrive
    copies: np.ndarray,  # (B, 3, 3, 3) int64 out: receiver, sender, addressee
    valid: np.ndarray,  # (B, 3, 3, 3) bool out
) -> None:
    """:func:`relay_rows` on every run."""
    relay_rows(0, received.shape[0], received, omitted, copies, valid)
