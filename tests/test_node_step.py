"""The compiled steps of the voting node and the event accounting (issue 20: one implementation).

:meth:`VotingNode.step` is one compiled ``node_step``; :meth:`EventCounter.update` and
:meth:`PairEventLocator.update` compiled row steps. Each is checked bit for bit against the
composition it replaced (the voter, :func:`~triplex.processors.parity.isolate`, the rounding,
the numpy event counter and locator, :func:`~triplex.system.words.status_word`, kept here as
the references), for every run of a batch and for a run alone; refused inputs change nothing.
"""

from __future__ import annotations

import numpy as np
import pytest

from triplex.errors import ConfigError, DimensionError
from triplex.health import EventCounter, HealthConfig, PairEventLocator
from triplex.processors.parity import isolate
from triplex.processors.voting import MajorityVoter
from triplex.system import reference_system
from triplex.system.node import VotingNode
from triplex.system.words import status_word

DT = 5e-4
NEVER = np.iinfo(np.int64).max // 4


class _Counter:
    """The numpy :class:`EventCounter` the compiled step replaced (its update, verbatim)."""

    def __init__(self, config: HealthConfig, batch: int, units: int = 3) -> None:
        self.config, self.window = config, config.window_steps(DT)
        self.count = np.zeros((batch, units), dtype=np.int64)
        self.since = np.full((batch, units), np.iinfo(np.int64).max // 2, dtype=np.int64)
        self.previous = np.zeros((batch, units), dtype=np.bool_)
        self.tripped = np.zeros((batch, units), dtype=np.bool_)

    def update(self, f: np.ndarray, ok: np.ndarray) -> np.ndarray:
        if not self.config.enabled:
            self.previous = f.copy()
            return np.zeros_like(f)
        self.since += 1
        event = f & ~self.previous & ok
        chained = self.since <= self.window
        self.count = np.where(event, np.where(chained, self.count + 1, 1), self.count)
        self.since = np.where(event, 0, self.since)
        trip = event & (self.count >= self.config.events)
        self.count = np.where(trip, 0, self.count)
        self.previous = f.copy()
        self.tripped |= trip
        return trip


class _Locator:
    """The numpy :class:`PairEventLocator` the compiled step replaced (its update, verbatim)."""

    def __init__(self, config: HealthConfig, batch: int) -> None:
        self.config, self.window = config, config.window_steps(DT)
        self.previous = np.zeros((batch, 3), dtype=np.bool_)
        self.pair_since = np.full((batch, 3), NEVER, dtype=np.int64)
        self.count = np.zeros((batch, 3), dtype=np.int64)
        self.since = np.full((batch, 3), NEVER, dtype=np.int64)
        self.age = np.zeros((batch, 3), dtype=np.int64)
        self.pairs = np.zeros((batch, 3), dtype=np.int64)

    def update(self, a: np.ndarray, u: np.ndarray) -> np.ndarray:
        out = np.zeros(a.shape, dtype=np.bool_)
        event = a & ~self.previous & u
        self.previous = a.copy()
        if not self.config.enabled:
            return out
        self.pair_since += 1
        self.since += 1
        self.age += 1
        for s in range(3):
            mine, other, opposite = s, (s + 2) % 3, (s + 1) % 3
            ev = event[:, mine] | event[:, other]
            bits = event[:, mine] * (1 << mine) + event[:, other] * (1 << other)
            chained = self.since[:, s] <= self.window
            n = np.where(event[:, mine] & event[:, other], 2, 1)
            self.count[:, s] = np.where(ev, np.where(chained, self.count[:, s] + n, n),
                                        self.count[:, s])  # fmt: skip
            self.pairs[:, s] = np.where(ev, np.where(chained, self.pairs[:, s] | bits, bits),
                                        self.pairs[:, s])  # fmt: skip
            self.age[:, s] = np.where(ev & ~chained, 0, self.age[:, s])
            self.since[:, s] = np.where(ev, 0, self.since[:, s])
            both = self.pairs[:, s] == (1 << mine) | (1 << other)
            quiet = ~event[:, opposite] & (self.pair_since[:, opposite] > self.window)
            out[:, s] = ev & (self.count[:, s] >= self.config.events) & both & quiet & u.all(1)
        self.pair_since = np.where(event, 0, self.pair_since)
        hit = out.any(axis=1)
        self.count[hit] = 0
        self.pairs[hit] = 0
        self.since[hit] = NEVER
        return out


CONFIGS = [HealthConfig(events=2, window=4 * DT), HealthConfig(events=3, window=0.01),
           HealthConfig(enabled=False)]  # fmt: skip


@pytest.mark.parametrize("config", CONFIGS, ids=["2-events", "3-events", "disabled"])
def test_the_event_counter_step_is_the_numpy_counter(config: HealthConfig) -> None:
    rng = np.random.default_rng(5)
    b = 6
    c, ref = EventCounter(config, DT, b), _Counter(config, b)
    trips = 0
    for t in range(400):
        f = rng.random((b, 3)) < 0.3
        ok = rng.random((b, 3)) < 0.9
        got, want = c.update(f, ok), ref.update(f, ok)
        assert np.array_equal(got, want), t
        trips += int(want.sum())
        for name in ("count", "since", "previous", "tripped"):
            assert np.array_equal(getattr(c, name), getattr(ref, name)), (name, t)
    assert (trips > 0) == config.enabled


@pytest.mark.parametrize("config", CONFIGS, ids=["2-events", "3-events", "disabled"])
def test_the_pair_locator_step_is_the_numpy_locator(config: HealthConfig) -> None:
    rng = np.random.default_rng(6)
    b = 6
    loc, ref = PairEventLocator(config, DT, b), _Locator(config, b)
    located = 0
    for t in range(600):
        # a faulty sensor 1 in runs 0-2 (its pairs 0 and 2 alarm in turn), noise elsewhere
        a = rng.random((b, 3)) < 0.05
        a[:3, 0] |= (t % 7 == 0) & (rng.random(3) < 0.8)
        a[:3, 2] |= (t % 7 == 3) & (rng.random(3) < 0.8)
        u = rng.random((b, 3)) < 0.97
        got, want = loc.update(a, u), ref.update(a, u)
        assert np.array_equal(got, want), t
        located += int(want.sum())
        for name in ("previous", "pair_since", "count", "since", "age", "pairs"):
            assert np.array_equal(getattr(loc, name), getattr(ref, name)), (name, t)
    assert (located > 0) == config.enabled


class _Node:
    """The composition :meth:`VotingNode.step` was before it was compiled (the references:
    the voter, ``isolate``, the rounding, the numpy counter, ``status_word``)."""

    def __init__(self, batch: int, n: int) -> None:
        s = reference_system()
        self.b, self.n = batch, n
        self.voter = MajorityVoter(s.voter_threshold, s.voter_persistence, bits=s.gain_bits)
        self.iso = np.zeros((batch, 3), dtype=np.bool_)
        self.events = _Counter(s.health, batch)

    def step(self, words: np.ndarray, miss: np.ndarray) -> tuple[np.ndarray, ...]:
        b, n = self.b, self.n
        vote = self.voter.vote(
            words.reshape(b * n, 3), np.repeat(miss, n, axis=0), np.repeat(self.iso, n, axis=0)
        )
        voted = np.floor(vote.output.reshape(b, n) + 0.5).astype(np.int64)
        miscompare = isolate(vote.flags).reshape(b, n, 3).any(axis=1)
        lk = miscompare | miss
        viso = vote.isolated.reshape(b, n, 3).any(axis=1)
        self.iso = viso | self.events.update(lk, ~viso)
        status = vote.status.reshape(b, n).max(axis=1)
        frame = np.concatenate([voted, status_word(miscompare, viso)[:, None]], axis=1)
        return frame, lk, viso, status


def _frames(rng: np.random.Generator, b: int, n: int, t: int) -> tuple[np.ndarray, np.ndarray]:
    """Gain words near agreement with offsets, bit flips and bursts, and omissions."""
    base = 2048 + rng.integers(-300, 300, size=(b, n, 1))
    words = base + rng.integers(-10, 11, size=(b, n, 3))
    bad = rng.random((b, 3)) < (0.5 if t % 40 < 6 else 0.03)
    words += np.where(bad[:, None, :], rng.integers(-200, 200, size=(b, n, 3)), 0)
    words = np.clip(words, 0, 4095).astype(np.int64)
    words[:, :, 0] += (t % 9 == 0) * 1  # a half-LSB mean now and then
    miss = rng.random((b, 3)) < (0.4 if t % 50 < 4 else 0.02)
    return words, miss


def test_the_node_step_is_the_voter_isolate_counter_and_status_word() -> None:
    """Every output and the state, bit for bit, over frames with miscompares, omissions,
    isolations and FAILED runs; the status word is :func:`status_word`'s bits."""
    system = reference_system()
    b, n = 7, 4
    node, ref = VotingNode(system, b, n), _Node(b, n)
    rng = np.random.default_rng(11)
    seen = set()
    for t in range(300):
        if t == 150:  # a partial reset mid-way
            m = np.zeros(b, dtype=np.bool_)
            m[[1, 4]] = True
            node.reset(m)
            ref.voter.reset(np.repeat(m, n))
            ref.iso[m] = False
            for name in ("count", "previous", "tripped"):
                getattr(ref.events, name)[m] = 0
            ref.events.since[m] = np.iinfo(np.int64).max // 2
        words, miss = _frames(rng, b, n, t)
        out = node.step(words, miss)
        frame, lk, viso, status = ref.step(words, miss)
        assert np.array_equal(out.frame, frame), t
        assert np.array_equal(out.flagged, lk), t
        assert np.array_equal(out.isolated, viso), t
        assert np.array_equal(out.status, status), t
        assert np.array_equal(node._iso, ref.iso), t
        for name in ("isolated", "isolated_at", "counts", "om_counts", "undecided", "hold"):
            assert np.array_equal(getattr(node._voter, name), getattr(ref.voter, name)), name
        seen |= set(status.tolist())
    assert seen >= {0, 1, 2, 4, 5}  # nominal, confirming, degraded, holding, failed were met
    assert ref.events.tripped.any()  # and processors isolated by their count of events


def test_a_run_alone_is_its_row_in_a_batch() -> None:
    system = reference_system()
    b, n, pick = 5, 4, 3
    batch, alone = VotingNode(system, b, n), VotingNode(system, 1, n)
    rng = np.random.default_rng(12)
    for t in range(200):
        words, miss = _frames(rng, b, n, t)
        rb = batch.step(words, miss)
        ra = alone.step(words[pick : pick + 1], miss[pick : pick + 1])
        for f in rb._fields:
            assert np.array_equal(getattr(rb, f)[pick], getattr(ra, f)[0]), (f, t)


def test_a_refused_frame_changes_nothing_and_says_why() -> None:
    system = reference_system()
    node = VotingNode(system, 2, 4)
    good = np.full((2, 4, 3), 2048, dtype=np.int64)
    node.step(good)
    before = {k: np.copy(v) for k, v in vars(node._voter).items() if isinstance(v, np.ndarray)}
    frame = node._voter.frame
    bad = good.copy()
    bad[1, 2, 0] = 4096
    with pytest.raises(ConfigError, match=r"words: expected integers in 0\.\.4095"):
        node.step(bad)
    with pytest.raises(ConfigError, match="missing"):
        node.step(good, np.full((2, 3), 0.5))
    with pytest.raises(DimensionError, match=r"missing: expected shape \(2, 3\), got \(1, 3\)"):
        node.step(good, np.zeros((1, 3), dtype=np.bool_))
    assert node._voter.frame == frame
    for k, v in before.items():
        assert np.array_equal(getattr(node._voter, k), v), k
    # whole numbers as floats are words (the voter's rule), the same frame as integers
    a, b = VotingNode(system, 2, 4), VotingNode(system, 2, 4)
    assert np.array_equal(a.step(good.astype(float)).frame, b.step(good).frame)
