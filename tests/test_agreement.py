"""SM(1) on the sensor words (:mod:`triplex.system.agreement`): signing, the relayed copies and
the decision, against hand-made cases and, for one faulty channel, every healthy receiver
agreeing (the guarantee SM(1) gives with three channels)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from triplex.system.agreement import agree, relayed_copies, sign, verify
from triplex.system.words import OMITTED


def _one(copies: list[int], valid: list[bool]) -> tuple[int, bool]:
    """Receiver 0's decision on sender 0 from its copies addressed to receivers 1-3."""
    c = np.zeros((1, 1, 3, 3), dtype=np.int64)
    v = np.zeros((1, 1, 3, 3), dtype=bool)
    c[0, 0, 0], v[0, 0, 0] = copies, valid
    r = agree(c, v)
    return int(r.words[0, 0, 0]), bool(r.proven[0, 0, 0])


def test_copies_that_agree_prove_nothing() -> None:
    assert _one([100, 100, 100], [True] * 3) == (100, False)
    assert _one([100, 100, 7], [True, True, False]) == (100, False)  # an invalid copy is none


def test_two_valid_copies_that_differ_prove_the_sender_faulty() -> None:
    assert _one([100, 106, 100], [True] * 3) == (100, True)  # the median of three
    assert _one([100, 90, 106], [True] * 3) == (100, True)
    assert _one([106, 100, 0], [True, True, False]) == (100, True)  # of two, the lower
    assert _one([106, 0, 0], [True, False, False]) == (106, False)  # one copy: nothing to prove


def test_no_valid_copy_reads_omitted() -> None:
    c = np.full((1, 1, 3, 3), 5, dtype=np.int64)
    r = agree(c, np.zeros((1, 1, 3, 3), dtype=bool))
    assert r.words[0, 0].tolist() == [OMITTED] * 3 and not r.arrived.any()


def test_relayed_copies_need_the_sender_and_the_relay() -> None:
    received = np.arange(9, dtype=np.int64).reshape(1, 3, 3)  # [receiver, sender]
    omitted = np.array([[False, True, False]])  # channel 2 sends nothing this frame
    copies, valid = relayed_copies(received, omitted)
    assert copies[0, 0, 2, 1] == received[0, 1, 2]  # receiver 1 holds what 2 got from 3
    assert not valid[0, :, 1, :].any()  # sender 2 omitted: no copy of its word anywhere
    # receivers 1 and 3 lack channel 2's relay; receiver 2 holds its own copy
    assert not valid[0, 0, 0, 1] and not valid[0, 2, 0, 1] and valid[0, 1, 0, 1]
    assert valid[0, 0, 0, 0] and valid[0, 0, 0, 2]


def test_a_code_binds_the_word_the_sender_and_the_frame() -> None:
    s = sign(1, 40, np.array([2048, 17]))
    assert verify(1, 40, s).tolist() == [True, True]
    t = s.copy()
    t[0, 0] ^= 1  # the word changed
    assert verify(1, 40, t).tolist() == [False, True]
    assert not verify(0, 40, s).any() and not verify(1, 41, s).any()


@settings(max_examples=60)
@given(
    st.integers(0, 2),  # the faulty channel
    st.lists(st.integers(0, 4095), min_size=9, max_size=9),
    st.booleans(),  # faulty as a sender (two-faced) or as a relay (its frames lost)
)
def test_with_one_faulty_channel_the_healthy_receivers_agree(
    bad: int, words: list[int], two_faced: bool
) -> None:
    truth = np.array(words[:3], dtype=np.int64)
    received = np.repeat(truth[None, :], 3, axis=0)[None]  # (1, receiver, sender)
    omitted = np.zeros((1, 3), dtype=bool)
    if two_faced:
        received[0, :, bad] = words[3:6]  # each receiver its own word from the faulty sender
    else:
        omitted[0, bad] = True
        received[0, :, bad] = OMITTED
    r = agree(*relayed_copies(received, omitted))
    good = [i for i in range(3) if i != bad]
    assert np.array_equal(r.words[0, good[0]], r.words[0, good[1]])
    assert np.array_equal(r.proven[0, good[0]], r.proven[0, good[1]])
    for s in good:  # a healthy sender's word reaches every healthy receiver as it was sent
        assert all(r.words[0, i, s] == truth[s] for i in good)
        assert not r.proven[0, :, s].any()
    if two_faced:
        assert r.proven[0, good[0], bad] == (len(set(words[3:6])) > 1)


@pytest.mark.parametrize("n", [1, 4])
def test_batched_rows_are_independent(n: int) -> None:
    rng = np.random.default_rng(n)
    received = rng.integers(0, 4096, (n, 3, 3))
    omitted = rng.random((n, 3)) < 0.3
    whole = agree(*relayed_copies(received, omitted))
    for b in range(n):
        one = agree(*relayed_copies(received[b : b + 1], omitted[b : b + 1]))
        assert np.array_equal(one.words[0], whole.words[b])
        assert np.array_equal(one.proven[0], whole.proven[b])


def _agree_numpy(copies: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, ...]:
    """The decision as numpy expressions (the implementation before the compiled kernel)."""
    w, ok = copies.astype(np.int64), valid.astype(np.bool_)
    n_ok = ok.sum(axis=-1)
    lo = np.where(ok, w, np.iinfo(np.int64).max).min(axis=-1)
    hi = np.where(ok, w, -1).max(axis=-1)
    mid = np.where(ok, w, 0).sum(axis=-1) - lo - hi
    word = np.where(n_ok == 3, mid, lo)
    return np.where(n_ok > 0, word, OMITTED), (n_ok >= 2) & (lo != hi), n_ok > 0


def test_the_compiled_decision_is_the_numpy_one_on_every_pattern() -> None:
    """Every validity pattern of three copies (8) times every order of three words with ties
    (values 0, 1, 4095 and repeats: 27), as one batch; both give the same words and flags."""
    vals = np.array([0, 1, 4095])
    words = np.array(np.meshgrid(vals, vals, vals, indexing="ij")).reshape(3, -1).T  # (27, 3)
    masks = np.array(np.meshgrid(*[[False, True]] * 3, indexing="ij")).reshape(3, -1).T  # (8, 3)
    c = np.repeat(words, len(masks), axis=0).reshape(-1, 3, 3, 3)  # 216 groups = 27 x 8
    v = np.tile(masks, (len(words), 1)).reshape(-1, 3, 3, 3)
    r = agree(c, v)
    ref = _agree_numpy(c, v)
    assert c.reshape(-1, 3).shape[0] == 216
    for got, want in zip((r.words, r.proven, r.arrived), ref, strict=True):
        assert got.shape == want.shape and np.array_equal(got, want)
    # proofs: 6 triples of three different words, by 4 masks of >= 2 valid copies each; 18
    # with exactly two equal, by the full mask and the 2 pairs holding the odd word
    assert r.proven.sum() == 6 * 4 + 18 * 3
    assert r.arrived.sum() == 27 * 7 and (r.words[~r.arrived] == OMITTED).all()


def test_the_compiled_relay_is_the_numpy_one() -> None:
    rng = np.random.default_rng(4)
    received = rng.integers(0, 4096, (300, 3, 3))
    omitted = rng.random((300, 3)) < 0.3
    copies, valid = relayed_copies(received.transpose(0, 2, 1), omitted)  # a strided input
    by_addressee = np.transpose(received.transpose(0, 2, 1), (0, 2, 1))
    want = np.broadcast_to(by_addressee[:, None, :, :], (300, 3, 3, 3))
    own = np.eye(3, dtype=np.bool_)[None, :, None, :]
    want_valid = ~omitted[:, None, :, None] & (own | ~omitted[:, None, None, :])
    assert np.array_equal(copies, want) and np.array_equal(valid, want_valid)
    assert valid.dtype == np.bool_ and copies.dtype == np.int64
