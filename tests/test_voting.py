"""Plane 2: the majority-voting node (TSM-001..004 and beyond)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, precondition, rule

from triplex.errors import ConfigError, DimensionError, ThresholdError
from triplex.processors.voting import MajorityVoter, VoterStatus

TH = 10
# Word triples realising each flag pattern (F1, F2, F3) at threshold 10.
PATTERN_WORDS = {
    (0, 0, 0): [100, 100, 100],
    (1, 0, 0): [100, 115, 107],
    (0, 1, 0): [107, 100, 115],
    (0, 0, 1): [115, 107, 100],
    (1, 1, 0): [100, 200, 100],
    (0, 1, 1): [100, 100, 200],
    (1, 0, 1): [200, 100, 100],
    (1, 1, 1): [100, 200, 300],
}
# Status on the first frame, three channels in service, persistence 3.
STATUS_THREE = {
    (0, 0, 0): VoterStatus.NOMINAL,
    (1, 0, 0): VoterStatus.NOMINAL,
    (0, 1, 0): VoterStatus.NOMINAL,
    (0, 0, 1): VoterStatus.NOMINAL,
    (1, 1, 0): VoterStatus.CONFIRMING,
    (0, 1, 1): VoterStatus.CONFIRMING,
    (1, 0, 1): VoterStatus.CONFIRMING,
    (1, 1, 1): VoterStatus.HOLDING,
}


def test_flag_patterns_are_what_they_claim() -> None:
    for pattern, words in PATTERN_WORDS.items():
        r = MajorityVoter(TH, 3).vote([words])
        assert tuple(int(f) for f in r.flags[0]) == pattern


@pytest.mark.parametrize("pattern", list(PATTERN_WORDS))
def test_status_truth_table_three_in_service(pattern: tuple[int, int, int]) -> None:
    v = MajorityVoter(TH, 3)
    r = v.vote([PATTERN_WORDS[pattern]])
    assert VoterStatus(int(r.status[0])) is STATUS_THREE[pattern]
    words = np.array(PATTERN_WORDS[pattern], dtype=float)
    if STATUS_THREE[pattern] is VoterStatus.HOLDING:
        assert not r.valid[0]
        assert r.output[0] == 2048.0  # nothing vouched yet: the mid-scale word (value 0.0)
    else:
        assert r.valid[0]
        assert r.output[0] == np.median(words)  # TSM-002: no fail -> mid value
    assert not r.isolated.any()


# With channel 3 isolated only pair (1,2), flag F1, still means anything.
@pytest.mark.parametrize("pattern", list(PATTERN_WORDS))
def test_status_truth_table_one_isolated(pattern: tuple[int, int, int]) -> None:
    v = MajorityVoter(TH, 2)
    for _ in range(2):
        r = v.vote([[500, 500, 900]])
    assert r.isolated[0].tolist() == [False, False, True]
    last = r.output[0]
    assert last == 500.0
    r = v.vote([PATTERN_WORDS[pattern]])
    w = np.array(PATTERN_WORDS[pattern], dtype=float)
    if pattern[0]:  # the last two disagree: hold (TSM-004), not valid
        assert VoterStatus(int(r.status[0])) is VoterStatus.HOLDING
        assert r.output[0] == last and not r.valid[0]
    else:
        assert VoterStatus(int(r.status[0])) is VoterStatus.DEGRADED
        assert r.output[0] == (w[0] + w[1]) / 2  # TSM-003: mean of the other two
        assert r.valid[0]
    assert r.isolated[0].tolist() == [False, False, True]  # latched whatever comes


def test_isolation_needs_persistence_and_latches() -> None:
    v = MajorityVoter(TH, persistence=4)
    bad = [[1000, 1002, 3000]]
    for k in range(3):
        r = v.vote(bad)
        assert not r.isolated.any(), k
        assert r.output[0] == 1002.0  # mid value while confirming
    v.vote([[1000, 1002, 1001]])  # the miscompare goes away: the count restarts
    for _ in range(3):
        r = v.vote(bad)
        assert not r.isolated.any()
    r = v.vote(bad)
    assert r.isolated[0].tolist() == [False, False, True]
    assert r.isolated_at[0].tolist() == [-1, -1, 7]
    r = v.vote([[1000, 1002, 1001]])  # channel 3 healthy again: still isolated
    assert r.isolated[0].tolist() == [False, False, True]
    assert r.output[0] == 1001.0


def test_second_disagreement_fails_safe_and_latches() -> None:
    v = MajorityVoter(TH, persistence=2)
    for _ in range(2):
        v.vote([[1000, 1004, 3000]])
    r = v.vote([[1000, 1004, 3000]])
    assert r.output[0] == 1002.0 and VoterStatus(int(r.status[0])) is VoterStatus.DEGRADED
    r = v.vote([[1000, 1500, 3000]])  # the last two disagree: who is right is unknowable
    assert VoterStatus(int(r.status[0])) is VoterStatus.HOLDING and r.output[0] == 1002.0
    r = v.vote([[1000, 1500, 3000]])
    assert VoterStatus(int(r.status[0])) is VoterStatus.FAILED and not r.valid[0]
    r = v.vote([[1000, 1000, 1000]])  # even agreement later: no longer vouched
    assert VoterStatus(int(r.status[0])) is VoterStatus.FAILED and r.output[0] == 1002.0


def test_transient_disagreement_of_last_two_recovers() -> None:
    v = MajorityVoter(TH, persistence=3)
    for _ in range(3):
        v.vote([[1000, 1004, 3000]])
    r = v.vote([[1000, 1500, 3000]])
    assert VoterStatus(int(r.status[0])) is VoterStatus.HOLDING
    r = v.vote([[1000, 1006, 3000]])
    assert VoterStatus(int(r.status[0])) is VoterStatus.DEGRADED and r.output[0] == 1003.0


good_word = st.integers(min_value=200, max_value=3800)


@given(
    base=good_word,
    spread=st.integers(min_value=-TH // 2, max_value=TH // 2),
    offset=st.integers(min_value=2 * TH + 1, max_value=1500),
    sign=st.sampled_from([-1, 1]),
    faulty=st.integers(min_value=0, max_value=2),
    persistence=st.integers(min_value=1, max_value=6),
)
def test_one_faulty_channel_is_isolated_and_output_is_good(
    base: int, spread: int, offset: int, sign: int, faulty: int, persistence: int
) -> None:
    goods = [base, base + spread]
    lo, hi = min(goods), max(goods)
    bad = hi + offset if sign > 0 else lo - offset
    bad = int(np.clip(bad, 0, 4095))
    if min(abs(bad - lo), abs(bad - hi)) <= 2 * TH:
        bad = hi + offset if bad < lo else lo - offset  # clipped too close: go the other way
    words = goods[:]
    words.insert(faulty, bad)
    v = MajorityVoter(TH, persistence)
    for k in range(persistence):
        r = v.vote([words])
        assert lo <= r.output[0] <= hi  # the mid value is a good value while confirming
        assert r.valid[0]
        assert r.isolated[0].any() == (k == persistence - 1)
    expected = np.zeros(3, dtype=bool)
    expected[faulty] = True
    assert r.isolated[0].tolist() == expected.tolist()
    assert r.output[0] == (goods[0] + goods[1]) / 2
    assert lo <= r.output[0] <= hi


def test_batch_of_one_equals_batch_of_many(rng: np.random.Generator) -> None:
    frames, batch = 40, 500
    words = rng.integers(1990, 2110, size=(frames, batch, 3))
    # Give some runs a faulty channel from a random frame on.
    fault_at = rng.integers(0, frames, size=batch)
    ch = rng.integers(0, 3, size=batch)
    for t in range(frames):
        hit = t >= fault_at
        words[t, hit, ch[hit]] += 900
    big = MajorityVoter(20, 3)
    big_out = [big.vote(words[t]) for t in range(frames)]
    for b in rng.choice(batch, size=12, replace=False):
        one = MajorityVoter(20, 3)
        for t in range(frames):
            r = one.vote(words[t, b : b + 1])
            assert r.output[0] == big_out[t].output[b]
            assert r.status[0] == big_out[t].status[b]
            assert r.isolated[0].tolist() == big_out[t].isolated[b].tolist()


def test_reset_equals_fresh() -> None:
    v = MajorityVoter(TH, 1)
    v.vote([[0, 0, 4000]])
    v.reset()
    r = v.vote([[100, 101, 102]])
    assert not r.isolated.any() and r.output[0] == 101.0


@pytest.mark.parametrize(
    ("make", "error", "match"),
    [
        (lambda: MajorityVoter(0, 3), ThresholdError, "threshold"),
        (lambda: MajorityVoter(-2, 3), ThresholdError, "threshold"),
        (lambda: MajorityVoter(5, 0), ConfigError, "persistence"),
        (lambda: MajorityVoter(5, 2.5), ConfigError, "persistence"),  # type: ignore[arg-type]
        (lambda: MajorityVoter(5, 2, bits=17), ConfigError, "bits"),
        (lambda: MajorityVoter(5, 2).vote([[1, 2]]), DimensionError, "last axis of size 3"),
        (lambda: MajorityVoter(5, 2).vote([1, 2, 3]), DimensionError, "2 dimension"),
        (lambda: MajorityVoter(5, 2).vote([[1, 2, 4096]]), ConfigError, r"0\.\.4095"),
        (lambda: MajorityVoter(5, 2).vote([[1, 2, -1]]), ConfigError, r"0\.\.4095"),
        (lambda: MajorityVoter(5, 2).vote([[1.5, 2, 3]]), ConfigError, "integer"),
    ],
)
def test_bad_arguments(make: object, error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        make()  # type: ignore[operator]


def test_batch_size_cannot_change_silently() -> None:
    v = MajorityVoter(5, 2)
    v.vote([[1, 2, 3], [1, 2, 3]])
    with pytest.raises(DimensionError, match="batch size 2"):
        v.vote([[1, 2, 3]])


class VoterMachine(RuleBasedStateMachine):
    """Any sequence of frames: the invariants of a voting node that users rely on."""

    def __init__(self) -> None:
        super().__init__()
        self.voter = MajorityVoter(TH, 2)
        self.result: object | None = None
        self.prev_isolated = np.zeros(3, dtype=bool)
        self.prev_output: float | None = None
        self.words = np.zeros(3)

    def _feed(self, words: list[int]) -> None:
        self.words = np.array(words, dtype=float)
        self.result = self.voter.vote([words])

    @rule(base=good_word, d=st.lists(st.integers(-TH // 2, TH // 2), min_size=3, max_size=3))
    def agree(self, base: int, d: list[int]) -> None:
        self._feed([base + x for x in d])

    @rule(base=good_word, ch=st.integers(0, 2), off=st.integers(3 * TH, 150))
    def one_bad(self, base: int, ch: int, off: int) -> None:
        w = [base, base, base]
        w[ch] += off
        self._feed(w)

    @rule(w=st.lists(st.integers(0, 4095), min_size=3, max_size=3))
    def anything(self, w: list[int]) -> None:
        self._feed(w)

    @invariant()
    def isolation_latches_and_is_single_before_failure(self) -> None:
        if self.result is None:
            return
        r = self.result
        iso = r.isolated[0]  # type: ignore[attr-defined]
        assert (iso | ~self.prev_isolated).all()  # never un-isolates
        assert iso.sum() <= 1  # a voter can only ever isolate one channel
        self.prev_isolated = iso.copy()

    @precondition(lambda self: self.result is not None)
    @invariant()
    def output_never_uses_an_isolated_channel(self) -> None:
        r = self.result
        out = float(r.output[0])  # type: ignore[attr-defined]
        iso = r.isolated[0]  # type: ignore[attr-defined]
        if r.valid[0]:  # type: ignore[attr-defined]
            if iso.any():
                assert out == self.words[~iso].mean()
            else:
                assert out == np.median(self.words)
        else:
            assert self.prev_output is None or out == self.prev_output
            assert VoterStatus(int(r.status[0])) in (  # type: ignore[attr-defined]
                VoterStatus.HOLDING,
                VoterStatus.FAILED,
            )
        self.prev_output = out


TestVoterMachine = VoterMachine.TestCase


def test_reset_with_a_mask_clears_only_those_runs() -> None:
    v = MajorityVoter(threshold=8, persistence=2)
    for _ in range(2):
        r = v.vote([[2048, 2050, 2600], [2048, 2050, 2600]])
    assert r.isolated[:, 2].tolist() == [True, True]
    v.reset([True, False])
    r = v.vote([[2048, 2050, 2052], [2048, 2050, 2052]])
    assert r.isolated.tolist() == [[False, False, False], [False, False, True]]
    assert [VoterStatus(int(s)).name for s in r.status] == ["NOMINAL", "DEGRADED"]
    assert r.isolated_at[1, 2] == 1 and r.isolated_at[0, 2] == -1
    with pytest.raises(DimensionError, match="mask"):
        v.reset([True])


def test_an_omission_isolates_its_channel_after_persistence_frames_and_never_counts() -> None:
    """A missing word is left out of the comparison (the two that arrived are averaged) and
    isolates its channel as omitted at exactly the persistence-th missing frame."""
    v = MajorityVoter(threshold=8, persistence=3)
    v.vote([[1000, 1002, 1004]])
    miss = [[True, False, False]]
    for _ in range(2):
        r = v.vote([[0, 1002, 1004]], missing=miss)
        assert not r.isolated.any() and r.valid[0] and r.output[0] == 1003.0
        assert VoterStatus(int(r.status[0])) is VoterStatus.CONFIRMING
        assert not r.flags.any()  # the 0x000 word is not compared
    r = v.vote([[0, 1002, 1004]], missing=miss)
    assert r.isolated.tolist() == [[True, False, False]] and r.by_omission[0, 0]
    assert VoterStatus(int(r.status[0])) is VoterStatus.DEGRADED and r.output[0] == 1003.0
    # it arrives again: the isolation latches
    r = v.vote([[1000, 1002, 1004]])
    assert r.isolated[0, 0] and r.output[0] == 1003.0


def test_a_word_that_comes_back_before_persistence_is_not_isolated() -> None:
    v = MajorityVoter(threshold=8, persistence=3)
    for missing in (True, True, False, True, True, False):
        r = v.vote([[1000, 1002, 1004]], missing=[[missing, False, False]])
    assert not r.isolated.any() and VoterStatus(int(r.status[0])) is VoterStatus.NOMINAL


def test_two_omissions_leave_the_last_sender_running_alone_not_isolated() -> None:
    """The paper's scheme would compare the last sender with two 0x000 words and isolate it."""
    v = MajorityVoter(threshold=8, persistence=3)
    v.vote([[1000, 1002, 1004]])
    miss = [[True, True, False]]
    for _ in range(2):
        r = v.vote([[0, 0, 1004]], missing=miss)
        assert VoterStatus(int(r.status[0])) is VoterStatus.HOLDING and not r.valid[0]
        assert r.output[0] == 1002.0  # the last vouched value
        assert not r.isolated.any()
    r = v.vote([[0, 0, 1004]], missing=miss)
    assert r.isolated.tolist() == [[True, True, False]]
    assert VoterStatus(int(r.status[0])) is VoterStatus.SIMPLEX and r.valid[0]
    assert r.output[0] == 1004.0
    # all three gone: failed, and said so
    r = v.vote([[0, 0, 0]], missing=[[True, True, True]])
    r = v.vote([[0, 0, 0]], missing=[[True, True, True]])
    r = v.vote([[0, 0, 0]], missing=[[True, True, True]])
    assert VoterStatus(int(r.status[0])) is VoterStatus.FAILED and r.output[0] == 1004.0


def test_with_two_left_a_miscompare_blames_neither() -> None:
    v = MajorityVoter(threshold=8, persistence=2)
    v.vote([[1000, 1002, 1600]])
    r = v.vote([[1000, 1002, 1600]])
    assert r.isolated.tolist() == [[False, False, True]]
    for _ in range(2):
        r = v.vote([[1000, 1100, 1600]])
    assert r.isolated.tolist() == [[False, False, True]]
    assert VoterStatus(int(r.status[0])) is VoterStatus.FAILED and r.output[0] == 1001.0


def test_force_isolates_at_once() -> None:
    v = MajorityVoter(threshold=8, persistence=4)
    r = v.vote([[1000, 1002, 1004]], force=[[False, True, False]])
    assert r.isolated.tolist() == [[False, True, False]] and r.isolated_at[0, 1] == 0
    assert r.output[0] == 1002.0 and not r.by_omission.any()
