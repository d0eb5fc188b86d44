"""What crosses a channel boundary, and how it is framed when it travels as bytes.

Everything the three channels exchange is a 12-bit word array (unsigned, ``0..4095``), batched
over runs, with the index of the controller frame it belongs to:

==============  ============================  ======================================
frame           words per run                 from -> to
==============  ============================  ======================================
``SENSOR``      1 (the channel's ADC word)    each channel -> each channel (one per receiver)
``GAIN``        ``2 n`` (``K_op``, ``C_op``)  each processor -> the voting node
``VOTED``       ``2 n + 1``                   the voting node -> every channel
``COMMAND``     1 (the channel's DAC word)    each channel -> every servo lane
``RELAY``       12 (per sender: arrived,      each channel -> the other two (SM(1),
                the signed word)              :mod:`triplex.system.agreement`)
==============  ============================  ======================================

With the agreement on (``SystemConfig.agreement``) a ``SENSOR`` frame carries the signed
word (3 words per run: the word and its 24-bit code, :func:`~triplex.system.agreement.sign`).

In the batched engine the words cross as arrays within the call for frame ``k`` (the frame
index is that call's ``k``); in the process engine as framed bytes that carry it.

The last word of a ``VOTED`` frame is the node's status word (:data:`FLAG_BITS`: bit ``c`` set
when the node saw a miscompare of channel ``c``'s words, bit ``3 + c`` when it has isolated
``c``). The analog signals a channel reads from the physics (its sensor's output, the measured
force) are not words: they are what the channel's ADC and force sensor see.

**Omission.** A word that did not arrive (its sender is down, or its frame came late or failed
its CRC) reads ``0x000`` (:data:`OMITTED`) for every receiver, as the ``omission`` fault of the
paper's data links; the ordinary monitors then isolate the sender.

**Framing** (:func:`encode_frame`, :func:`decode_frame`): a header (magic ``b"TX"``, kind,
sender, receiver, sequence number = frame index, batch size, words per run), the words as
little-endian ``uint16`` ``(B, n)``, then one CRC-32 (IEEE 802.3, the polynomial of
:func:`zlib.crc32`) per run over that run's record (sequence number, kind, sender, receiver and
its words). A CRC per run keeps runs independent: a garbled run is an omission for that run only,
so a batch gives the numbers of its runs alone. A frame whose header does not match what the
receiver expects (another frame index, a stale frame) is an omission for every run.

>>> w = np.array([[2048], [17]])
>>> data = encode_frame(FrameKind.SENSOR, seq=5, sender=1, receiver=2, words=w)
>>> words, ok = decode_frame(data, FrameKind.SENSOR, seq=5, sender=1, receiver=2, batch=2, n=1)
>>> words.tolist(), ok.tolist()
([[2048], [17]], [True, True])
>>> bad = bytearray(data); bad[HEADER.size] ^= 0x01  # flip one bit of run 0's word
>>> words, ok = decode_frame(bytes(bad), FrameKind.SENSOR, 5, 1, 2, batch=2, n=1)
>>> words.tolist(), ok.tolist()
([[0], [17]], [False, True])
"""

from __future__ import annotations

import enum
import math
import struct
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from triplex._arrays import BoolArray, FloatArray, IntArray
from triplex.errors import TriplexError
from triplex.quantizer import Quantizer
from triplex.system._words_kernels import gain_decode_rows, gain_encode_rows

__all__ = [
    "FLAG_BITS",
    "HEADER",
    "NODE",
    "OMITTED",
    "WORD_BITS",
    "FrameKind",
    "GainCodec",
    "WordError",
    "check_words",
    "crc32_rows",
    "decode_frame",
    "encode_frame",
    "flagged_in_service",
    "garble_frame",
    "status_word",
]

WORD_BITS = 12
"""Bits of every word on the cross-channel data links."""

OMITTED = 0
"""What a receiver reads for a word that did not arrive: ``0x000``."""

NODE = 3
"""Sender / receiver index of the voting node in frame headers (channels are 0, 1, 2)."""

FLAG_BITS = 6
"""Bits used in the node's status word: miscompare of channel 0-2, then isolated 0-2."""

_ISOLATED_SHIFT = 3

HEADER = struct.Struct("<2sBBBIIH")
"""Frame header: magic, kind, sender, receiver, sequence number, batch size, words per run."""

_MAGIC = b"TX"


class WordError(TriplexError, ValueError):
    """A word array is not what may cross a channel boundary (not integer, out of range)."""


class FrameKind(enum.IntEnum):
    """What a frame carries (see the module docstring)."""

    SENSOR = 1
    GAIN = 2
    VOTED = 3
    COMMAND = 4
    RELAY = 5


def check_words(words: ArrayLike, name: str = "words", bits: int = WORD_BITS) -> IntArray:
    """``words`` as an ``int64`` array, checked to be integers in ``0..2**bits - 1``.

    >>> check_words([[4096]])
    Traceback (most recent call last):
    ...
    triplex.system.words.WordError: words: expected 12-bit words (integers 0..4095), got max 4096
    """
    a = np.asarray(words)
    if a.dtype.kind not in "iu":
        if a.dtype.kind != "f" or not np.all(np.isfinite(a)) or not np.all(a == np.round(a)):
            raise WordError(f"{name}: expected integer {bits}-bit words, got dtype {a.dtype}")
    w = a.astype(np.int64)
    top = 2**bits - 1
    if w.size and int(w.min()) < 0:
        raise WordError(
            f"{name}: expected {bits}-bit words (integers 0..{top}), got min {int(w.min())}"
        )
    if w.size and int(w.max()) > top:
        raise WordError(
            f"{name}: expected {bits}-bit words (integers 0..{top}), got max {int(w.max())}"
        )
    return w


def status_word(flagged: BoolArray, isolated: BoolArray) -> IntArray:
    """The node's status word ``(B,)`` from its miscompare and isolation flags ``(B, 3)``.

    >>> status_word(np.array([[True, False, False]]), np.array([[False, False, True]])).tolist()
    [33]
    """
    bit = np.left_shift(1, np.arange(3))
    word = (np.asarray(flagged, dtype=np.int64) * bit).sum(axis=-1)
    word += (np.asarray(isolated, dtype=np.int64) * (bit << _ISOLATED_SHIFT)).sum(axis=-1)
    return np.asarray(word, dtype=np.int64)


def flagged_in_service(word: IntArray) -> BoolArray:
    """Channels ``(B, 3)`` the node's status word shows flagged and not isolated."""
    bit = np.left_shift(1, np.arange(3))
    w = np.asarray(word, dtype=np.int64)[..., None]
    return np.asarray(((w & bit) != 0) & ((w & (bit << _ISOLATED_SHIFT)) == 0), dtype=np.bool_)


def _crc_table() -> np.ndarray:
    table = np.arange(256, dtype=np.uint32)
    for _ in range(8):
        table = np.where(table & 1, (table >> 1) ^ np.uint32(0xEDB88320), table >> 1)
    return table.astype(np.uint32)


_TABLE = _crc_table()
_ZLIB_ROWS = 64  # rows up to which one zlib call a row beats the vectorised table


def crc32_rows(data: np.ndarray, prefix: bytes = b"") -> np.ndarray:
    """CRC-32 of ``prefix`` followed by every row of a ``uint8`` array ``(B, L)`` (equal to
    :func:`zlib.crc32` of ``prefix + row``). The common ``prefix`` is run once. Up to
    :data:`_ZLIB_ROWS` rows, each row is one :func:`zlib.crc32` call; above, the table is
    vectorised over rows (a loop over the ``L`` bytes, not over runs). Both are the same
    integers: a channel process's batch of a few runs paid about 90 us a frame for the
    vectorised loop's 2L numpy calls (measured by cProfile of the process engine)."""
    rows = np.asarray(data, dtype=np.uint8)
    start = zlib.crc32(prefix)
    if rows.shape[0] <= _ZLIB_ROWS:
        rows = np.ascontiguousarray(rows)
        return np.array([zlib.crc32(r, start) for r in rows], dtype=np.uint32)
    crc = np.full(rows.shape[0], start ^ 0xFFFFFFFF, dtype=np.uint32)
    for j in range(rows.shape[1]):
        crc = _TABLE[(crc ^ rows[:, j]) & np.uint32(0xFF)] ^ (crc >> np.uint32(8))
    return np.asarray(crc ^ np.uint32(0xFFFFFFFF), dtype=np.uint32)


def _prefix(kind: int, seq: int, sender: int, receiver: int) -> bytes:
    """The bytes every run's record starts with: sequence number, kind, sender, receiver."""
    return struct.pack("<IBBB", seq & 0xFFFFFFFF, kind, sender, receiver)


def encode_frame(
    kind: FrameKind | int, seq: int, sender: int, receiver: int, words: ArrayLike
) -> bytes:
    """Frame the words ``(B, n)`` (12-bit) for one frame index ``seq`` (see the module
    docstring)."""
    w = check_words(words)
    if w.ndim != 2:
        raise WordError(f"words: expected shape (B, n), got {w.shape}")
    b, n = w.shape
    payload = np.ascontiguousarray(w.astype("<u2")).view(np.uint8).reshape(b, 2 * n)
    crc = crc32_rows(payload, _prefix(int(kind), seq, sender, receiver)).astype("<u4")
    head = HEADER.pack(_MAGIC, int(kind), sender, receiver, seq & 0xFFFFFFFF, b, n)
    return head + payload.tobytes() + crc.tobytes()


def garble_frame(data: bytes, runs: BoolArray, n: int) -> bytes:
    """The frame with one bit flipped in the first word of every run where ``runs`` is true
    (what a ``garble`` channel fault does to the bytes it sends)."""
    buf = np.frombuffer(data, dtype=np.uint8).copy()
    idx = HEADER.size + np.flatnonzero(np.asarray(runs)) * 2 * n
    buf[idx] ^= 0x01
    return buf.tobytes()


def decode_frame(
    data: bytes | None,
    kind: FrameKind | int,
    seq: int,
    sender: int,
    receiver: int,
    batch: int,
    n: int,
) -> tuple[IntArray, BoolArray]:
    """Words ``(B, n)`` and ``ok`` ``(B,)`` from a frame; an omitted run reads :data:`OMITTED`.

    ``data`` None (nothing arrived by the deadline), a header that is not the expected one, or a
    wrong length omit every run; a CRC mismatch omits that run.
    """
    none = (np.full((batch, n), OMITTED, dtype=np.int64), np.zeros(batch, dtype=np.bool_))
    size = HEADER.size + batch * (2 * n + 4)
    if data is None or len(data) != size:
        return none
    if HEADER.unpack_from(data) != (
        _MAGIC,
        int(kind),
        sender,
        receiver,
        seq & 0xFFFFFFFF,
        batch,
        n,
    ):
        return none
    body = np.frombuffer(data, dtype=np.uint8, count=batch * 2 * n, offset=HEADER.size)
    payload = body.reshape(batch, 2 * n)
    crc = np.frombuffer(data, dtype="<u4", count=batch, offset=HEADER.size + batch * 2 * n)
    ok = crc32_rows(payload, _prefix(int(kind), seq, sender, receiver)) == crc
    words = payload.copy().view("<u2").astype(np.int64)
    return np.where(ok[:, None], words, OMITTED), np.asarray(ok, dtype=np.bool_)


@dataclass(frozen=True)
class GainCodec:
    """The 12-bit words a processor sends for its HDC gains, relative to the design gains.

    ``reference`` (n, 2) are the design ``[K_op, C_op]`` per harmonic; a word codes
    ``x = (g / g_ref - 1) / span`` over ``[-1, 1)`` in offset binary.

    Why relative: a 12-bit word over the full range of a gain would limit the notch (a step of
    ``1/4096`` of the range leaves a residual transmitted force of order ``LSB * |Delta|``). With
    ``span = 0.5`` (the default) a word covers +/-50 % of the design gain and one LSB is 0.024 %
    of it. The identifier cannot be voted outside that window: the words saturate, which also
    bounds what a runaway processor can command.

    >>> c = GainCodec(np.array([[-1.0e5, -800.0]]), span=0.5, bits=12)
    >>> w = c.encode(np.array([[[-1.0e5, -800.0]]]))
    >>> w.tolist(), c.decode(w).tolist()
    ([[[2048, 2048]]], [[[-100000.0, -800.0]]])
    """

    reference: FloatArray
    span: float = 0.5
    bits: int = 12

    def __post_init__(self) -> None:
        # load the compiled steps now: a channel's process loads them as it starts, not
        # within its first frame's deadline
        none, one = np.zeros((0, 1, 1)), np.ones((1, 1))
        gain_encode_rows(0, 0, none, one, one, 1.0, 1, 1, np.zeros((0, 1, 1), dtype=np.int64))
        gain_decode_rows(0, 0, none, one, one, 1.0, 1.0, none)

    @property
    def quantizer(self) -> Quantizer:
        """The offset-binary quantizer of the normalised gain."""
        return Quantizer(bits=self.bits, full_scale=1.0)

    @property
    def scale(self) -> FloatArray:
        """Gain per unit of ``x``: ``span * |g_ref|`` (1 where the design gain is 0)."""
        mag = np.abs(self.reference)
        return np.asarray(self.span * np.where(mag > 0, mag, 1.0), dtype=np.float64)

    def encode(self, gains: FloatArray) -> IntArray:
        """Gains ``(..., n, 2)`` to words of the same shape (saturating).

        The compiled :func:`~triplex.system._words_kernels.gain_encode_rows`; gains numpy would
        not subtract from the reference in float64 (a complex, a string array; integers or
        ``float32`` with a reference of that type) go through numpy's expression, as do
        non-finite ones, so that they raise (or round) as they did."""
        g = np.asarray(gains)
        ref, scale, lsb, mid, top = self._steps()
        if g.dtype.kind in "biuf" and np.result_type(g.dtype, ref.dtype) == np.float64:
            x, r, s = _rows(g, ref, scale)
            out = np.empty(x.shape, dtype=np.int64)
            if not gain_encode_rows(0, x.shape[0], x, r, s, lsb, mid, top, out):
                return out.reshape(np.broadcast_shapes(g.shape, ref.shape))
        return self.quantizer.encode((gains - self.reference) / self.scale)

    def decode(self, words: Any) -> FloatArray:
        """Words (integers, or the voter's float output in word units) back to gains (the
        compiled :func:`~triplex.system._words_kernels.gain_decode_rows`)."""
        w = np.asarray(words, dtype=np.float64)
        ref, scale, lsb, mid, _ = self._steps()
        x, r, s = _rows(w, ref, scale)
        out = np.empty(x.shape)
        gain_decode_rows(0, x.shape[0], x, r, s, float(mid), lsb, out)
        return out.reshape(np.broadcast_shapes(w.shape, ref.shape))

    def _steps(self) -> tuple[np.ndarray, FloatArray, float, int, int]:
        """The reference (as given), :attr:`scale`, and the quantizer's ``lsb``, ``mid_word``,
        ``max_word``: what the steps take, worked out at the first call (a frozen codec)."""
        steps = self.__dict__.get("_cached_steps")
        if steps is None:
            q = self.quantizer
            steps = (np.asarray(self.reference), self.scale, q.lsb, q.mid_word, q.max_word)
            object.__setattr__(self, "_cached_steps", steps)
        return steps


def _rows(
    x: np.ndarray, reference: np.ndarray, scale: FloatArray
) -> tuple[np.ndarray, FloatArray, FloatArray]:
    """``x`` (as float64) broadcast against the reference as rows ``(R, A, B)`` of the
    reference's shape ``(A, B)`` (a 1-D reference is ``(1, B)``, a scalar ``(1, 1)``), and the
    reference and scale as ``(A, B)`` float64, every array C-contiguous (the kernels' input)."""
    k = reference.ndim
    a = math.prod(reference.shape[:-1]) if k >= 2 else 1
    b = reference.shape[-1] if k >= 1 else 1
    if a * b and x.ndim >= k and x.shape[x.ndim - k :] == reference.shape:  # the usual case
        xs = np.ascontiguousarray(x, dtype=np.float64).reshape(-1, a, b)
        ref = np.ascontiguousarray(reference, dtype=np.float64).reshape(a, b)
        return xs, ref, np.ascontiguousarray(scale, dtype=np.float64).reshape(a, b)
    shape = np.broadcast_shapes(x.shape, reference.shape)
    tail = shape[len(shape) - k :]
    a = math.prod(tail[:-1]) if k >= 2 else 1
    b = tail[-1] if k >= 1 else 1
    rows = math.prod(shape[: len(shape) - k])
    xs = np.ascontiguousarray(np.broadcast_to(x, shape), dtype=np.float64).reshape(rows, a, b)
    ref = np.ascontiguousarray(np.broadcast_to(reference, tail), dtype=np.float64).reshape(a, b)
    sc = np.ascontiguousarray(np.broadcast_to(scale, tail), dtype=np.float64).reshape(a, b)
    return xs, ref, sc
