"""Parity equations, thresholds and Boolean isolation of plane 2 (paper section 7.b, eq. 12-18).

The three processors' values ``y = [y1, y2, y3]`` give three parity residuals (eq. 12-14)::

    P1 = y1 - y2,   P2 = y2 - y3,   P3 = y3 - y1

A residual is flagged when its *magnitude* exceeds the threshold. The paper's eq. 15 reads
``F = 1 if P > F_th``, which misses a negative deviation: with ``y1`` too low, ``P1 < 0`` is never
flagged and channel 1 is never isolated. :func:`parity_flags` uses ``|P| > F_th``.

Isolation (eq. 16-18) as printed is ``L1 = F1 & ~F2``, ``L2 = F2 & ~F3``, ``L3 = F3 & ~F1``. It
gives the right answer for every two-flag pattern (a faulty channel violates exactly the two
parity equations that contain it and leaves the third intact), but it also blames a channel when a
single flag is set: with only ``F1`` set, ``y1`` and ``y2`` differ by more than the threshold
while each agrees with ``y3``; the evidence is symmetric between channels 1 and 2 and eq. 16
blames channel 1 for no reason. :func:`isolate` therefore requires both of channel *k*'s parity
equations to be violated and the third to hold::

    L1 = F1 & F3 & ~F2,   L2 = F1 & F2 & ~F3,   L3 = F2 & F3 & ~F1

It agrees with eq. 16-18 on all eight patterns except the three single-flag ones, where it
isolates nobody (the full table is tested in ``tests/test_parity.py``). With all three flags set
no channel can be isolated: no two channels agree.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from triplex._arrays import BoolArray, FloatArray, as_array, check_positive

__all__ = ["isolate", "isolate_paper", "parity_flags", "parity_residuals"]


def parity_residuals(y: ArrayLike) -> FloatArray:
    """Parity residuals of eq. 12-14: ``(..., 3) -> (..., 3) = [y1-y2, y2-y3, y3-y1]``.

    >>> parity_residuals([1.0, 2.0, 4.0]).tolist()
    [-1.0, -2.0, 3.0]
    """
    a = as_array(y, "y", min_ndim=1, last=3)
    return np.asarray(a - np.roll(a, -1, axis=-1), dtype=np.float64)


def parity_flags(residuals: ArrayLike, threshold: float) -> BoolArray:
    """Failure flags of eq. 15 with the absolute value: ``|P| > threshold``, shape ``(..., 3)``.

    >>> parity_flags([-5.0, 0.5, 4.5], 1.0).tolist()
    [True, False, True]
    """
    p = as_array(residuals, "residuals", min_ndim=1, last=3)
    th = check_positive(threshold, "threshold")
    return np.asarray(np.abs(p) > th, dtype=np.bool_)


def _as_flags(flags: ArrayLike) -> BoolArray:
    f = as_array(flags, "flags", min_ndim=1, last=3, dtype=np.bool_, finite=False)
    return np.asarray(f, dtype=np.bool_)


def isolate(flags: ArrayLike) -> BoolArray:
    """Boolean isolation ``L`` (corrected eq. 16-18): channel *k* is faulty when both parity
    equations that contain it are violated and the third holds. Shape ``(..., 3)``.

    >>> isolate([[True, False, True], [True, False, False], [True, True, True]]).tolist()
    [[True, False, False], [False, False, False], [False, False, False]]
    """
    f = _as_flags(flags)
    f1, f2, f3 = f[..., 0], f[..., 1], f[..., 2]
    return np.stack([f1 & f3 & ~f2, f1 & f2 & ~f3, f2 & f3 & ~f1], axis=-1)


def isolate_paper(flags: ArrayLike) -> BoolArray:
    """Eq. 16-18 exactly as printed: ``L1 = F1 ~F2``, ``L2 = F2 ~F3``, ``L3 = F3 ~F1``.

    Kept for comparison only; it blames a channel on a single flag (see the module docstring).

    >>> isolate_paper([True, False, False]).tolist()
    [True, False, False]
    """
    f = _as_flags(flags)
    f1, f2, f3 = f[..., 0], f[..., 1], f[..., 2]
    return np.stack([f1 & ~f2, f2 & ~f3, f3 & ~f1], axis=-1)
