"""Array checks shared by every module.

One convention for shapes, stated once: **leading axes are batch axes**. A per-channel quantity
has the three channels on the last axis, shape ``(..., 3)``; a vector measurement has its
components on the last axis, ``(..., m)``. A scalar per run has shape ``(B,)`` (or ``(...)``).

The inputs of a streaming part's step go through one of three helpers, so that every part
refuses the same things the same way (``tests/test_contracts.py`` checks it for all of them):
:func:`as_input` (real numbers: no bool, complex, object or string arrays; finite; at most
:data:`MAX_MAGNITUDE` where a part's arithmetic squares them), :func:`as_words` (integer
words: whole numbers in range, no bool) and :func:`as_flags` (booleans, or numbers that are
exactly 0 or 1). Each costs a few vectorised passes over the array, no Python loop.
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


MAX_MAGNITUDE = 1e100
"""Largest magnitude a part that squares its inputs accepts (:func:`as_input`'s default).

A Kalman filter's log-likelihood, a GLR statistic, the identifier's normalised step square the
input (times a weight): at 1e300 they overflow to infinity and ``inf - inf`` turns the state
into NaN, silently. 1e100 squared is 1e200, far from overflow whatever the weights, and still
some 90 orders of magnitude beyond any physical reading of the system."""

_REAL_KINDS = "iuf"  # signed and unsigned integers, floats; not bool, complex, object, strings


def _kind(x: ArrayLike, name: str, what: str) -> NDArray[Any]:
    """``np.asarray(x)``, refusing arrays whose elements are not real numbers."""
    try:
        a = np.asarray(x)
    except (TypeError, ValueError) as e:
        raise DimensionError(f"{name}: expected {what}, got {type(x).__name__}") from e
    if a.dtype.kind not in _REAL_KINDS:
        raise DimensionError(f"{name}: expected {what}, got an array of dtype {a.dtype}")
    return a


def _check_runs(a: NDArray[Any], name: str) -> None:
    if a.ndim == 0 or a.shape[0] == 0:
        raise DimensionError(f"{name}: expected at least one run (B >= 1), got shape {a.shape}")


def as_input(
    x: ArrayLike,
    name: str,
    *,
    ndim: int | None = None,
    min_ndim: int | None = None,
    last: int | None = None,
    limit: float = MAX_MAGNITUDE,
    runs: bool = True,
) -> FloatArray:
    """A real-valued step input as float64, checked; errors name ``name``.

    Refused: arrays of bool, complex, object or strings (:class:`DimensionError`: a bool where
    a number is expected is a wiring mistake, and casting a complex drops its imaginary part),
    the shapes :func:`as_array` refuses, an empty batch when ``runs`` (axis 0 is the batch and
    needs ``B >= 1``), NaN, infinity and magnitudes above ``limit`` (:class:`NonFiniteError`;
    ``limit=math.inf`` accepts every finite value). One reduction ``max(abs(a)) <= limit``
    checks all three value conditions at once (NaN propagates through the maximum and
    compares false), ``isfinite`` when there is no limit.
    """
    a = as_array(
        _kind(x, name, "real numbers"), name, ndim=ndim, min_ndim=min_ndim, last=last,
        finite=False,
    )  # fmt: skip
    if runs:
        _check_runs(a, name)
    # max(|a|) is NaN if any element is (max propagates NaN), so one comparison checks all
    ok = np.isfinite(a).all() if limit == math.inf else np.abs(a).max(initial=0.0) <= limit
    if not ok:
        if not np.isfinite(a).all():
            raise NonFiniteError(f"{name}: expected finite values, got NaN or infinity")
        raise NonFiniteError(
            f"{name}: expected values of magnitude <= {limit:.6g}, got {float(np.abs(a).max()):.6g}"
        )
    return a


def as_words(
    x: ArrayLike,
    name: str,
    bits: int,
    *,
    ndim: int | None = None,
    last: int | None = None,
    runs: bool = True,
) -> IntArray:
    """Integer words of ``bits`` bits (``0..2**bits - 1``) as int64, checked; errors name ``name``.

    Integer arrays, and float arrays that hold whole numbers (a word that went through a float
    unchanged), are accepted; a non-integer value (2.5) is a :class:`ConfigError`, not floored;
    NaN or infinity a :class:`NonFiniteError`; bool, complex, object and string arrays a
    :class:`DimensionError`, like :func:`as_input`. Out-of-range words are a
    :class:`ConfigError` (checked before the cast, so 1e300 is never wrapped into range).
    """
    a = as_array(
        _kind(x, name, "integer words"), name, ndim=ndim, last=last, dtype=None, finite=False
    )
    if runs:
        _check_runs(a, name)
    top = 2**bits - 1
    if a.dtype.kind == "f":
        if not np.isfinite(a).all():
            raise NonFiniteError(f"{name}: expected integer words, got NaN or infinity")
        if not (a == np.floor(a)).all():
            bad = float(a[a != np.floor(a)].reshape(-1)[0])
            raise ConfigError(f"{name}: expected integer words (whole numbers), got {bad!r}")
    if a.size and (a.min() < 0 or a.max() > top):
        raise ConfigError(f"{name}: expected integers in 0..{top}")
    return np.asarray(a, dtype=np.int64, order="C")  # C-contiguous, 0-d stays 0-d


def as_flags(
    x: ArrayLike, name: str, *, ndim: int | None = None, last: int | None = None
) -> BoolArray:
    """Booleans, checked; errors name ``name``. A bool array, or numbers that are all exactly
    0 or 1 (a 0/1 mask), is accepted; any other number (0.5, 2, NaN) is a :class:`ConfigError`
    (``bool(0.5)`` would be a silent True); complex, object and string arrays a
    :class:`DimensionError`."""
    try:
        a = np.asarray(x)
    except (TypeError, ValueError) as e:
        raise DimensionError(f"{name}: expected booleans, got {type(x).__name__}") from e
    if a.dtype.kind != "b":
        if a.dtype.kind not in _REAL_KINDS:
            raise DimensionError(f"{name}: expected booleans, got an array of dtype {a.dtype}")
        if not ((a == 0) | (a == 1)).all():
            raise ConfigError(f"{name}: expected booleans (or numbers 0 and 1)")
    flags = as_array(a, name, ndim=ndim, last=last, dtype=np.bool_, finite=False)
    return np.asarray(flags, order="C")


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
