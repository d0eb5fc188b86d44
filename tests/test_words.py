"""Words and frames: what crosses a channel boundary, its CRC-32 and what a receiver reads."""

from __future__ import annotations

import zlib

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from triplex.errors import DimensionError, NonFiniteError
from triplex.system._words_kernels import gain_decode_rows, gain_encode_rows
from triplex.system.words import (
    _ZLIB_ROWS,
    HEADER,
    NODE,
    OMITTED,
    FrameKind,
    GainCodec,
    WordError,
    check_words,
    crc32_rows,
    decode_frame,
    encode_frame,
    garble_frame,
)

# rows on both sides of the switch from one zlib call a row to the vectorised table
_ROWS = st.one_of(st.integers(1, 8), st.integers(_ZLIB_ROWS - 1, _ZLIB_ROWS + 2))


@given(arrays(np.uint8, st.tuples(_ROWS, st.integers(0, 24))), st.binary(max_size=9))
def test_crc32_of_every_row_equals_zlib(rows: np.ndarray, prefix: bytes) -> None:
    got = crc32_rows(rows, prefix)
    assert got.dtype == np.uint32 and got.shape == (rows.shape[0],)
    assert [int(c) for c in got] == [zlib.crc32(prefix + r.tobytes()) for r in rows]


@given(
    arrays(np.int64, st.tuples(st.integers(1, 6), st.integers(1, 5)), elements=st.integers(0, 4095))
)
def test_a_frame_round_trips_every_word(words: np.ndarray) -> None:
    b, n = words.shape
    data = encode_frame(FrameKind.GAIN, 7, 2, NODE, words)
    assert len(data) == HEADER.size + b * (2 * n + 4)
    got, ok = decode_frame(data, FrameKind.GAIN, 7, 2, NODE, b, n)
    assert np.array_equal(got, words) and ok.all()


def test_check_words_bounds_exactly() -> None:
    assert check_words([[0, 4095]]).tolist() == [[0, 4095]]
    with pytest.raises(WordError, match="got max 4096"):
        check_words([[4096]])
    with pytest.raises(WordError, match="got min -1"):
        check_words([[-1]])
    with pytest.raises(WordError, match="integer"):
        check_words([[1.5]])
    assert check_words([[3.0]], bits=2).tolist() == [[3]]
    with pytest.raises(WordError, match=r"0\.\.3"):
        check_words([[4]], bits=2)
    with pytest.raises(WordError, match="shape"):
        encode_frame(FrameKind.SENSOR, 0, 0, 1, [1, 2])


def test_a_garbled_run_is_an_omission_for_that_run_only() -> None:
    words = np.array([[100, 200], [300, 400], [500, 600]])
    data = encode_frame(FrameKind.VOTED, 11, NODE, 1, words)
    bad = garble_frame(data, np.array([False, True, False]), n=2)
    assert bad != data
    got, ok = decode_frame(bad, FrameKind.VOTED, 11, NODE, 1, 3, 2)
    assert ok.tolist() == [True, False, True]
    assert got.tolist() == [[100, 200], [OMITTED, OMITTED], [500, 600]]


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("seq", 12),
        ("kind", FrameKind.GAIN),
        ("sender", 0),
        ("receiver", 2),
        ("batch", 3),
        ("n", 2),
    ],
)
def test_a_frame_that_is_not_the_expected_one_omits_every_run(field: str, value: int) -> None:
    words = np.array([[1], [2]])
    data = encode_frame(FrameKind.SENSOR, 11, 1, 1, words)
    expect = {"kind": FrameKind.SENSOR, "seq": 11, "sender": 1, "receiver": 1, "batch": 2, "n": 1}
    got, ok = decode_frame(data, **expect)  # type: ignore[arg-type]
    assert ok.all()
    expect[field] = value
    got, ok = decode_frame(data, **expect)  # type: ignore[arg-type]
    assert not ok.any() and (got == OMITTED).all()


def test_a_frame_that_did_not_arrive_or_is_cut_short_omits_every_run() -> None:
    data = encode_frame(FrameKind.COMMAND, 3, 0, NODE, np.array([[9], [8]]))
    for d in (None, b"", data[:-1], data + b"\x00"):
        got, ok = decode_frame(d, FrameKind.COMMAND, 3, 0, NODE, 2, 1)
        assert not ok.any() and (got == OMITTED).all()


def test_the_sequence_number_is_covered_by_the_crc() -> None:
    # A frame replayed with another sequence number in its header still fails: the CRC of each
    # run covers the sequence number, so a stale frame cannot pass for a fresh one.
    words = np.array([[5]])
    data = bytearray(encode_frame(FrameKind.SENSOR, 4, 0, 1, words))
    HEADER.pack_into(data, 0, b"TX", FrameKind.SENSOR, 0, 1, 5, 1, 1)
    _, ok = decode_frame(bytes(data), FrameKind.SENSOR, 5, 0, 1, 1, 1)
    assert not ok.any()


# -- the gain codec: its compiled steps ---------------------------------------------------------
REF = np.array([[-1.0e5, -800.0], [-5.0e4, -900.0], [0.0, 3.0]])


def _numpy_encode(c: GainCodec, g: np.ndarray) -> np.ndarray:
    """The expression :meth:`GainCodec.encode` was: ``(g - reference) / scale`` quantized."""
    return c.quantizer.encode((g - c.reference) / c.scale)


def _numpy_decode(c: GainCodec, w: np.ndarray) -> np.ndarray:
    """The expression :meth:`GainCodec.decode` was."""
    q = c.quantizer
    return np.asarray(c.reference + c.scale * (np.asarray(w, np.float64) - q.mid_word) * q.lsb)


@pytest.mark.parametrize("shape", [(3, 2), (1, 3, 2), (7, 3, 2), (2, 5, 3, 2), (0, 3, 2)])
def test_the_compiled_codec_gives_the_numpy_expressions_bits(shape: tuple[int, ...]) -> None:
    """Encode (gains within and far beyond the window, a zero reference, halves of an LSB
    exactly) and decode (integer words, the voter's float words, halves included) give the
    numpy expressions' words and gains bit for bit, in their shape: sums and products each
    rounded once, as numpy's."""
    c = GainCodec(REF, span=0.5, bits=12)
    rng = np.random.default_rng(7)
    g = REF * (1 + rng.normal(0, 0.4, shape)) + rng.normal(0, 1, shape)
    g.reshape(-1)[: min(2, g.size)] = [1e300, -1e300][: min(2, g.size)]
    a, b = c.encode(g), _numpy_encode(c, g)
    assert a.shape == b.shape and a.dtype == np.int64 and np.array_equal(a, b)
    w = rng.integers(0, 4096, shape)
    for words in (w, w + rng.choice([0.0, 0.5, 0.25], shape)):
        x, y = c.decode(words), _numpy_decode(c, words)
        assert x.shape == y.shape and x.tobytes() == y.tobytes()
    half = (np.arange(-40, 40) + 0.5) * c.quantizer.lsb
    g = REF + half[:, None, None] * c.scale
    np.testing.assert_array_equal(c.encode(g), _numpy_encode(c, g))


def test_the_codec_steps_take_a_row_range_and_the_codec_refuses_what_it_refused() -> None:
    """``gain_encode_rows``, ``gain_decode_rows`` on rows 1 .. 2 of 4 write those rows only;
    a NaN gain (counted by the step) and a complex one are refused by the codec as before."""
    c = GainCodec(REF, span=0.5, bits=12)
    q = c.quantizer
    g = np.tile(REF, (4, 1, 1)) * 1.1
    out = np.full((4, 3, 2), -7, dtype=np.int64)
    assert gain_encode_rows(1, 3, g, REF, c.scale, q.lsb, q.mid_word, q.max_word, out) == 0
    assert (out[[0, 3]] == -7).all() and np.array_equal(out[1:3], c.encode(g[1:3]))
    back = np.full((4, 3, 2), -7.0)
    gain_decode_rows(1, 3, out, REF, c.scale, float(q.mid_word), q.lsb, back)
    assert (back[[0, 3]] == -7.0).all() and np.array_equal(back[1:3], c.decode(out[1:3]))
    g[2, 0, 0] = np.nan
    assert gain_encode_rows(0, 4, g, REF, c.scale, q.lsb, q.mid_word, q.max_word, out) == 1
    with pytest.raises(NonFiniteError, match="finite"):
        c.encode(g)
    with pytest.raises(DimensionError, match="real numbers"):
        c.encode(REF + 1j)
