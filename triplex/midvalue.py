"""Mid-value select: the median of three (paper section 7.c)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from triplex._arrays import FloatArray, as_array

__all__ = ["mid_value_select"]


def mid_value_select(x: ArrayLike) -> FloatArray:
    """Return the median of the three values on the last axis, shape ``(...)``.

    A mid-value selector is not moved by any single failure, hardover or drift: the selected
    value always lies between the two good channels.

    >>> mid_value_select([[1.0, 9.0, 2.0], [-1.0, -3.0, 5.0]]).tolist()
    [2.0, -1.0]
    """
    a = as_array(x, "x", min_ndim=1, last=3)
    lo = np.minimum(a[..., 0], a[..., 1])
    hi = np.maximum(a[..., 0], a[..., 1])
    return np.asarray(np.maximum(lo, np.minimum(hi, a[..., 2])), dtype=np.float64)
