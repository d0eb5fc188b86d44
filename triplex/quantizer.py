"""Fixed-point words: the 12-bit values the three channels exchange (paper section 7.b).

A :class:`Quantizer` models a converter (ADC or DAC) or a data link of ``bits`` bits over
``[-full_scale, +full_scale)``, in offset binary: 0.0 encodes to mid-scale ``2**(bits-1)``, the
most negative value to word 0, and the most positive representable value
``full_scale - lsb`` to ``2**bits - 1``. Encoding rounds to nearest (halves away from zero, as
``numpy.round`` does not: halves to even would bias a dither-free converter) and saturates.

Both directions are elementwise: any shape goes in and comes out (an empty array included).
:meth:`Quantizer.encode` takes any finite real value (a huge one saturates, as a converter
does); :meth:`Quantizer.decode` takes integer words only, as the voter
(:class:`triplex.processors.voting.MajorityVoter`) does: an integer array, or a float array of
whole numbers (a word passed through a float is still that word); 2.5 is an error, not floored.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from triplex._arrays import FloatArray, IntArray, as_input, as_words, check_int, check_positive
from triplex._quantizer_kernels import decode_array, encode_array

__all__ = ["Quantizer"]


@dataclass(frozen=True)
class Quantizer:
    """An offset-binary converter of ``bits`` bits over ``[-full_scale, full_scale)``.

    >>> q = Quantizer(bits=12, full_scale=5e-3)
    >>> int(q.encode(0.0)), int(q.encode(1.0)), int(q.encode(-1.0))
    (2048, 4095, 0)
    >>> float(q.decode(q.encode(1e-3))) == round(1e-3 / q.lsb) * q.lsb
    True
    """

    bits: int = 12
    full_scale: float = 1.0

    def __post_init__(self) -> None:
        check_int(self.bits, "bits", 1, 16)
        check_positive(self.full_scale, "full_scale")

    @property
    def lsb(self) -> float:
        """Weight of one least significant bit, ``2 * full_scale / 2**bits``."""
        return 2.0 * float(self.full_scale) / float(2**self.bits)

    @property
    def max_word(self) -> int:
        """The largest word, ``2**bits - 1``."""
        return int(2**self.bits - 1)

    @property
    def mid_word(self) -> int:
        """The word of 0.0, ``2**(bits-1)``."""
        return int(2 ** (self.bits - 1))

    def encode(self, x: ArrayLike) -> IntArray:
        """Encode values to integer words in ``0..2**bits-1`` (round to nearest, saturate).

        ``x``: real numbers of any shape; every finite value is legal (beyond the full scale it
        saturates); NaN and infinity are a :class:`~triplex.errors.NonFiniteError`, bool,
        complex, object and string arrays a :class:`~triplex.errors.DimensionError`."""
        a = np.asarray(as_input(x, "x", limit=math.inf, runs=False), dtype=np.float64, order="C")
        out = np.empty(a.shape, dtype=np.int64)
        encode_array(a.reshape(-1), self.lsb, self.mid_word, self.max_word, out.reshape(-1))
        return out

    def decode(self, words: ArrayLike) -> FloatArray:
        """Decode integer words back to values (any shape).

        ``words``: integers in ``0..2**bits-1``, as an integer array or a float array of whole
        numbers; a non-integer value (2.5) or a word out of range is a
        :class:`~triplex.errors.ConfigError`, NaN a :class:`~triplex.errors.NonFiniteError`,
        a bool, complex, object or string array a :class:`~triplex.errors.DimensionError`
        (:func:`triplex._arrays.as_words`, the voter's check)."""
        w = np.asarray(as_words(words, "words", self.bits, runs=False), dtype=np.int64, order="C")
        out = np.empty(w.shape, dtype=np.float64)
        decode_array(w.reshape(-1), self.mid_word, self.lsb, out.reshape(-1))
        return out

    def quantize(self, x: ArrayLike) -> FloatArray:
        """``decode(encode(x))``: the value a converter passes on."""
        return self.decode(self.encode(x))
