"""Fixed-point words: the 12-bit values the three channels exchange (paper section 7.b).

A :class:`Quantizer` models a converter (ADC or DAC) or a data link of ``bits`` bits over
``[-full_scale, +full_scale)``, in offset binary: 0.0 encodes to mid-scale ``2**(bits-1)``, the
most negative value to word 0, and the most positive representable value
``full_scale - lsb`` to ``2**bits - 1``. Encoding rounds to nearest (halves away from zero, as
``numpy.round`` does not: halves to even would bias a dither-free converter) and saturates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from triplex._arrays import FloatArray, IntArray, as_array, check_int, check_positive
from triplex.errors import ConfigError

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
        """Encode values to integer words in ``0..2**bits-1`` (round to nearest, saturate)."""
        a = as_array(x, "x")
        scaled = a / self.lsb
        codes = np.sign(scaled) * np.floor(np.abs(scaled) + 0.5) + self.mid_word
        return np.asarray(np.clip(codes, 0, self.max_word), dtype=np.int64)

    def decode(self, words: ArrayLike) -> FloatArray:
        """Decode integer words back to values; words out of ``0..2**bits-1`` are an error."""
        w = as_array(words, "words", dtype=np.int64, finite=False)
        if w.size and (int(w.min()) < 0 or int(w.max()) > self.max_word):
            raise ConfigError(f"words: expected integers in 0..{self.max_word}")
        return np.asarray((w - self.mid_word) * self.lsb, dtype=np.float64)

    def quantize(self, x: ArrayLike) -> FloatArray:
        """``decode(encode(x))``: the value a converter passes on."""
        return self.decode(self.encode(x))
