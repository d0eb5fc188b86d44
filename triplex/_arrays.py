"""Array checks shared by every module.

One convention for shapes, stated once: **leading axes are batch axes**. A per-channel quantity
has the three channels on the last axis, shape ``(..., 3)``; a vector measurement has its
components on the last axis, ``(..., m)``. A scalar per run has shape ``(B,)`` (or ``(...)``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from triplex._kernels import row_matmul as _row_matmul
from triplex.errors import ConfigError, DimensionError, NonFiniteError, ThresholdError

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]


def as_array(
    x: ArrayLike,
    name: str,
    *,
    ndim: int | None = None,
    min_ndim: int | None = None,
    last: int | None = None,
    dtype: Any = np.float64,
    finite: bool = True,
) -> NDArray[Any]:
    """Convert ``x`` to an array and check it, naming ``name`` in any error.

    ``ndim`` is an exact number of dimensions, ``min_ndim`` a minimum, ``last`` the required size
    of the last axis. ``finite`` rejects NaN and infinity (float dtypes only).
    """
    try:
        a = np.asarray(x, dtype=dtype)
    except (TypeError, ValueError) as e:
        raise DimensionError(f"{name}: expected a numeric array, got {type(x).__name__}") from e
    if ndim is not None and a.ndim != ndim:
        raise DimensionError(f"{name}: expected {ndim} dimension(s), got shape {a.shape}")
    if min_ndim is not None and a.ndim < min_ndim:
        raise DimensionError(
            f"{name}: expected at least {min_ndim} dimension(s), got shape {a.shape}"
        )
    if last is not None and (a.ndim == 0 or a.shape[-1] != last):
        raise DimensionError(f"{name}: expected last axis of size {last}, got shape {a.shape}")
    if finite and a.dtype.kind == "f" and not np.isfinite(a).all():
        raise NonFiniteError(f"{name}: expected finite values, got NaN or infinity")
    return a


def check_positive(value: float, name: str) -> float:
    """Return ``value`` as a float if it is finite and > 0, else raise :class:`ThresholdError`."""
    try:
        v = float(value)
    except (TypeError, ValueError) as e:
        raise ThresholdError(f"{name}: expected a positive number, got {value!r}") from e
    if not np.isfinite(v) or v <= 0.0:
        raise ThresholdError(f"{name}: expected a finite number > 0, got {value!r}")
    return v


def check_number(value: float, name: str, *, lo: float | None = None) -> float:
    """Return ``value`` as a float if it is finite (and ``>= lo``), else raise
    :class:`ConfigError` naming ``name``."""
    what = "a finite number" if lo is None else f"a finite number >= {lo:g}"
    try:
        v = float(value)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"{name}: expected {what}, got {value!r}") from e
    if not math.isfinite(v) or (lo is not None and v < lo):
        raise ConfigError(f"{name}: expected {what}, got {value!r}")
    return v


def check_int(value: int, name: str, lo: int, hi: int | None = None) -> int:
    """Return ``value`` if it is an integer in ``[lo, hi]``, else raise :class:`ConfigError`."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ConfigError(f"{name}: expected an integer, got {value!r}")
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        rng = f">= {lo}" if hi is None else f"in {lo}..{hi}"
        raise ConfigError(f"{name}: expected an integer {rng}, got {v}")
    return v


def row_matmul(x: FloatArray, m: FloatArray) -> FloatArray:
    """``x @ m.T`` for a batch ``x`` (B, n) and a matrix ``m`` (p, n), row by row.

    BLAS picks different kernels (and summation orders) for different batch sizes, so
    ``x @ m.T`` of one run can differ in the last bits from the same run inside a batch. This
    product (a compiled kernel, :mod:`triplex._kernels`) sums each row in the same order
    whatever ``B`` is: a run gives bit-identical numbers alone or in a batch.
    """
    return np.asarray(_row_matmul(x, m), dtype=np.float64)


def row_dot(x: FloatArray, v: FloatArray) -> FloatArray:
    """``x @ v`` for a batch ``x`` (B, n) and a vector ``v`` (n,), row by row (see
    :func:`row_matmul`)."""
    return np.asarray((x * v[None, :]).sum(axis=-1), dtype=np.float64)
