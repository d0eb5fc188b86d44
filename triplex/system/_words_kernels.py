"""Compiled steps of :class:`~triplex.system.words.GainCodec` (numba): a processor's gains to
its 12-bit gain words and back, one value at a time, over a row range; the class's only
implementation, and what a compiled frame kernel calls.

A word codes ``x = (g - reference) / scale`` with the quantizer of ``x`` over ``[-1, 1)``
(:func:`triplex._quantizer_kernels.encode_value`: round to nearest, halves away from zero,
saturate); a word ``w`` (an integer, or the voter's float output in word units) decodes to
``reference + scale * (w - mid) * lsb``, in that order (``(scale (w - mid)) lsb``, then the
reference added): the numpy expressions these steps replaced, each operation rounded once as
there, so the same bits.

Arguments (``R`` rows, a row's gains ``(A, B)``: ``(n, 2)`` for ``[K_op, C_op]`` per harmonic):

- :func:`gain_encode_rows` ``(lo, hi, gains, reference, scale, lsb, mid, top, out) -> int``:
  rows ``lo .. hi - 1`` of ``gains`` (R, A, B) float64 into ``out`` (R, A, B) int64;
  ``reference``, ``scale`` (A, B) float64 (:attr:`GainCodec.scale`), ``lsb`` float, ``mid``,
  ``top`` int the quantizer's (``2 / 2**bits``, ``2**(bits - 1)``, ``2**bits - 1``). Returns
  how many ``x`` were not finite (their word is 0): ``GainCodec.encode`` then raises as the
  quantizer does.
- :func:`gain_decode_rows` ``(lo, hi, words, reference, scale, mid, lsb, out) -> None``: rows
  ``lo .. hi - 1`` of ``words`` (R, A, B) int64 or float64 into ``out`` (R, A, B) float64;
  ``mid`` float, ``lsb`` float.
- :func:`gain_encode_value`, :func:`gain_decode_value`: one value (``reference``, ``scale`` the
  value's own), inlined into other kernels (the fail-silent processor's identified plant).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from triplex._quantizer_kernels import encode_value

__all__ = ["gain_decode_rows", "gain_decode_value", "gain_encode_rows", "gain_encode_value"]


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def gain_encode_value(
    g: float, reference: float, scale: float, lsb: float, mid: int, top: int
) -> int:
    """The word of gain ``g``: ``(g - reference) / scale`` quantized (finite, else -1)."""
    x = (g - reference) / scale
    if not math.isfinite(x):
        return -1
    return encode_value(x, lsb, mid, top)


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def gain_decode_value(w: float, reference: float, scale: float, mid: float, lsb: float) -> float:
    """The gain of word ``w``: ``reference + scale * (w - mid) * lsb``."""
    return reference + scale * (w - mid) * lsb


@numba.njit(cache=True, nogil=True, error_model="numpy")
def gain_encode_rows(
    lo: int, hi: int, gains: np.ndarray, reference: np.ndarray, scale: np.ndarray, lsb: float,
    mid: int, top: int, out: np.ndarray,
) -> int:  # fmt: skip
    """:meth:`GainCodec.encode` of rows ``lo .. hi - 1`` (see the module docstring)."""
    bad = 0
    for r in range(lo, hi):
        for i in range(gains.shape[1]):
            for j in range(gains.shape[2]):
                w = gain_encode_value(gains[r, i, j], reference[i, j], scale[i, j], lsb, mid, top)
                if w < 0:
                    bad += 1
                    w = 0
                out[r, i, j] = w
    return bad


@numba.njit(cache=True, nogil=True, error_model="numpy")
def gain_decode_rows(
    lo: int, hi: int, words: np.ndarray, reference: np.ndarray, scale: np.ndarray, mid: float,
    lsb: float, out: np.ndarray,
) -> None:  # fmt: skip
    """:meth:`GainCodec.decode` of rows ``lo .. hi - 1`` (see the module docstring)."""
    for r in range(lo, hi):
        for i in range(words.shape[1]):
            for j in range(words.shape[2]):
                out[r, i, j] = gain_decode_value(
                    float(words[r, i, j]), reference[i, j], scale[i, j], mid, lsb
                )
