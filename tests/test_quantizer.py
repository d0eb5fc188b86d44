"""12-bit words: offset binary, saturating, round to nearest."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from triplex.errors import ConfigError, DimensionError, NonFiniteError, ThresholdError
from triplex.processors.voting import MajorityVoter
from triplex.quantizer import Quantizer


def test_offset_binary_layout() -> None:
    q = Quantizer(bits=12, full_scale=5e-3)
    assert q.lsb == 10e-3 / 4096
    assert int(q.encode(0.0)) == 2048
    assert int(q.encode(-5e-3)) == 0
    assert int(q.encode(5e-3 - q.lsb)) == 4095
    assert int(q.encode(1.0)) == 4095 and int(q.encode(-1.0)) == 0  # saturates
    assert float(q.decode(2048)) == 0.0
    assert float(q.decode(0)) == -5e-3


def test_round_to_nearest_halves_away_from_zero() -> None:
    q = Quantizer(bits=8, full_scale=128.0)  # lsb = 1.0
    assert q.lsb == 1.0
    assert q.encode([0.49, 0.5, 1.5, -0.5, -1.5, 2.51]).tolist() == [128, 129, 130, 127, 126, 131]


@given(
    bits=st.integers(1, 16),
    fs=st.floats(1e-6, 1e6),
    x=st.floats(-2.0, 2.0),
)
def test_error_is_at_most_half_an_lsb_inside_the_range(bits: int, fs: float, x: float) -> None:
    q = Quantizer(bits=bits, full_scale=fs)
    v = x * fs
    w = q.encode(v)
    assert 0 <= int(w) <= q.max_word
    lo, hi = -fs, fs - q.lsb
    if lo <= v <= hi:
        assert abs(float(q.decode(w)) - v) <= q.lsb / 2 * (1 + 1e-9)
    else:
        assert float(q.decode(w)) == (lo if v < lo else hi)


@given(bits=st.integers(1, 16), data=st.data())
def test_decode_encode_round_trip_on_words(bits: int, data: st.DataObject) -> None:
    q = Quantizer(bits=bits, full_scale=3.0)
    w = data.draw(st.integers(0, q.max_word))
    assert int(q.encode(q.decode(w))) == w


def test_batched_shapes() -> None:
    q = Quantizer()
    x = np.linspace(-1, 1, 24).reshape(2, 4, 3)
    assert q.encode(x).shape == (2, 4, 3)
    assert q.quantize(x).shape == (2, 4, 3)


@pytest.mark.parametrize(
    ("make", "error", "match"),
    [
        (lambda: Quantizer(bits=0), ConfigError, r"bits: expected an integer in 1\.\.16"),
        (lambda: Quantizer(bits=17), ConfigError, r"1\.\.16"),
        (lambda: Quantizer(bits=12.0), ConfigError, "integer"),  # type: ignore[arg-type]
        (lambda: Quantizer(full_scale=0.0), ThresholdError, "full_scale"),
        (lambda: Quantizer().encode([np.inf]), NonFiniteError, "finite"),
        (lambda: Quantizer().decode([4096]), ConfigError, r"0\.\.4095"),
        (lambda: Quantizer().decode([-1]), ConfigError, r"0\.\.4095"),
    ],
)
def test_bad_arguments(make: object, error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        make()  # type: ignore[operator]


ABOVE_MID = float(np.nextafter(2048.0, np.inf))  # the float just above a whole word
# decode's words and the voter's words: the same check (triplex._arrays.as_words)
BAD_WORDS = [
    ([2048.5], ConfigError, r"^words: expected integer words \(whole numbers\), got 2048\.5$"),
    ([ABOVE_MID], ConfigError, r"^words: expected integer words \(whole numbers\)"),
    ([4096.0], ConfigError, r"^words: expected integers in 0\.\.4095$"),
    ([-1.0], ConfigError, r"^words: expected integers in 0\.\.4095$"),
    ([1e300], ConfigError, r"^words: expected integers in 0\.\.4095$"),  # never cast first
    ([np.nan], NonFiniteError, "^words: expected integer words, got NaN or infinity"),
    ([np.inf], NonFiniteError, "^words: expected integer words, got NaN or infinity"),
    ([True], DimensionError, "^words: expected integer words, got an array of dtype bool"),
    ([2048 + 0j], DimensionError, "^words: expected integer words, .*complex128"),
    (["2048"], DimensionError, "^words: expected integer words, .*<U4"),
    (np.array([2048], dtype=object), DimensionError, "^words: expected integer words, .*object"),
]


@pytest.mark.parametrize(("words", "error", "match"), BAD_WORDS)
def test_decode_refuses_what_the_voter_refuses(words: object, error: type, match: str) -> None:
    with pytest.raises(error, match=match) as exc:
        Quantizer(bits=12).decode(words)  # type: ignore[arg-type]
    assert type(exc.value) is error
    with pytest.raises(error, match=match) as exc:
        MajorityVoter(5, 2).vote(np.broadcast_to(np.asarray(words), (1, 3)))
    assert type(exc.value) is error


def test_decode_takes_whole_numbers_in_any_integer_or_float_dtype() -> None:
    q = Quantizer(bits=12, full_scale=5e-3)
    ref = q.decode(np.array([0, 2048, 4095], dtype=np.int64))
    for dtype in (np.int16, np.uint16, np.int32, np.uint64, np.float32, np.float64):
        got = q.decode(np.array([0, 2048, 4095], dtype=dtype))
        assert got.dtype == np.float64 and got.tobytes() == ref.tobytes()
    assert ref.tolist() == [-5e-3, 0.0, 5e-3 - q.lsb]
    assert np.shape(q.decode(2048)) == () and float(q.decode(2048.0)) == 0.0  # 0-d stays 0-d
    assert q.decode(np.zeros((0, 3), dtype=np.int64)).shape == (0, 3)  # elementwise: empty ok
