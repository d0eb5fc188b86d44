"""Words and frames: what crosses a channel boundary, its CRC-32 and what a receiver reads."""

from __future__ import annotations

import zlib

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from triplex.system.words import (
    HEADER,
    NODE,
    OMITTED,
    FrameKind,
    WordError,
    check_words,
    crc32_rows,
    decode_frame,
    encode_frame,
    garble_frame,
)


@given(arrays(np.uint8, st.tuples(st.integers(1, 8), st.integers(0, 24))), st.binary(max_size=9))
def test_crc32_of_every_row_equals_zlib(rows: np.ndarray, prefix: bytes) -> None:
    got = crc32_rows(rows, prefix)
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
