"""Compiled arithmetic of :class:`~triplex.quantizer.Quantizer` (numba): its only
implementation, one value at a time, for the class's arrays and for any compiled step that
converts (an ADC, a DAC, a gain word).

``encode_value(x, lsb, mid, top)``: the word of a finite value ``x``: ``x / lsb`` rounded to
nearest with halves away from zero (``sign(s) floor(|s| + 1/2)``), plus ``mid``, saturated to
``0..top``; every step exact or rounded once as numpy's elementwise expressions were, so the
words are the same. ``decode_word(w, mid, lsb)``: ``(w - mid) lsb``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["decode_array", "decode_word", "encode_array", "encode_value"]


@numba.njit(cache=True, nogil=True, inline="always")
def encode_value(x: float, lsb: float, mid: int, top: int) -> int:
    """The word of ``x`` (finite): round to nearest, halves away from zero, saturate."""
    s = x / lsb
    sign = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
    code = sign * math.floor(abs(s) + 0.5) + mid
    code = min(max(code, 0.0), float(top))
    return int(code)


@numba.njit(cache=True, nogil=True, inline="always")
def decode_word(w: int, mid: int, lsb: float) -> float:
    """The value of word ``w``."""
    return float(w - mid) * lsb


@numba.njit(cache=True, nogil=True)
def encode_array(x: np.ndarray, lsb: float, mid: int, top: int, out: np.ndarray) -> None:
    """:func:`encode_value` of every element of ``x`` (1-D float64) into ``out`` (1-D int64)."""
    for i in range(x.shape[0]):
        out[i] = encode_value(x[i], lsb, mid, top)


@numba.njit(cache=True, nogil=True)
def decode_array(w: np.ndarray, mid: int, lsb: float, out: np.ndarray) -> None:
    """:func:`decode_word` of every element of ``w`` (1-D int64) into ``out`` (1-D float64)."""
    for i in range(w.shape[0]):
        out[i] = decode_word(w[i], mid, lsb)
