"""Intermittent-fault accounting (:mod:`triplex.health`) and fault bursts (:mod:`faults`).

The counter's boundaries are pinned to the sample: the ``events``-th event exactly ``window``
after the one before isolates, one sample later it starts the count again; ``events - 1``
events never isolate; an isolated unit's flags are no events; a flag that stays up is one
event. Bursts are placed to the sample (one sample wide, at ``at + n every``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings

from faults import Fault, FaultError, FaultInjector
from triplex.claims.space import CONFIRMATION, FaultCase
from triplex.errors import ConfigError, DimensionError
from triplex.health import EventCounter, HealthConfig, PairEventLocator
from triplex.system import reference_system, simulate
from triplex.system.node import VotingNode
from triplex.system.simulation import Simulation
from triplex.system.words import flagged_in_service
from triplex.testing.strategies import asymmetric_cases, burst_cases

DT = 5e-4


def _trips(flags: list[int], events: int = 3, window: float = 0.01, **kw: object) -> list[int]:
    """The samples at which unit 0 is isolated, fed ``flags`` (one per sample)."""
    c = EventCounter(HealthConfig(events=events, window=window), DT, batch=1)
    out = []
    for k, f in enumerate(flags):
        if c.update([[bool(f), False, False]])[0, 0]:
            out.append(k)
    return out


def _pulses(starts: list[int], n: int, width: int = 1) -> list[int]:
    x = [0] * n
    for s in starts:
        for j in range(width):
            x[s + j] = 1
    return x


def test_window_in_samples() -> None:
    assert HealthConfig(window=0.01).window_steps(DT) == 20
    assert HealthConfig(window=1.0).window_steps(DT) == 2000


def test_the_nth_event_exactly_window_after_the_one_before_isolates() -> None:
    # window 0.01 s = 20 samples: events at 0, 20, 40 chain (each exactly 20 after the last)
    assert _trips(_pulses([0, 20, 40], 60)) == [40]


def test_one_sample_beyond_the_window_starts_the_count_again() -> None:
    assert _trips(_pulses([0, 20, 41], 60)) == []  # 21 after: the third is a first again
    assert _trips(_pulses([0, 21, 41, 61], 80)) == [61]  # 0 alone; 21, 41, 61 chain
    assert _trips(_pulses([0, 19, 38], 60)) == [38]  # within: isolated at the third


def test_one_event_fewer_never_isolates_and_one_more_is_not_needed() -> None:
    assert _trips(_pulses([0, 5], 40)) == []
    assert _trips(_pulses([0, 5, 10], 40)) == [10]
    assert _trips(_pulses([0, 5, 10, 15], 40), events=4) == [15]
    assert _trips(_pulses([0, 5, 10], 40), events=4) == []


def test_a_flag_that_stays_up_is_one_event_and_its_width_does_not_matter() -> None:
    assert _trips([1] * 200) == []
    assert _trips(_pulses([0, 10, 20], 60, width=5)) == [20]  # counted at each rising edge
    assert _trips(_pulses([0, 10, 20], 60, width=1)) == [20]


def test_an_isolated_unit_counts_no_more_and_is_not_isolated_twice() -> None:
    c = EventCounter(HealthConfig(events=2, window=0.01), DT, batch=2)
    up = np.ones((2, 3), dtype=bool)
    up[1, 0] = False  # run 1's unit 0 is out of service: its flags are no events
    got = []
    for f in _pulses([0, 2, 4, 6], 10):
        got.append(c.update(np.array([[f, 0, 0], [f, 0, 0]], dtype=bool), up)[:, 0].tolist())
    assert [k for k, g in enumerate(got) if g[0]] == [2, 6]  # count restarts after a trip
    assert not any(g[1] for g in got)
    assert c.tripped[0, 0] and not c.tripped[1, 0]


def test_units_and_runs_count_apart() -> None:
    c = EventCounter(HealthConfig(events=2, window=0.01), DT, batch=2)
    seen = []
    for k in range(8):
        f = np.zeros((2, 3), dtype=bool)
        f[0, 1] = k in (0, 4)
        f[1, 2] = k in (1, 3)
        f[0, 2] = k == 6  # one event of another unit does not complete unit 1's chain
        seen.append(np.argwhere(c.update(f)).tolist())
    assert [k for k, s in enumerate(seen) if s] == [3, 4]
    assert seen[3] == [[1, 2]] and seen[4] == [[0, 1]]


def test_disabled_counts_nothing() -> None:
    c = EventCounter(HealthConfig(enabled=False), DT, batch=1)
    assert not any(c.update([[k % 2 == 0, 0, 0]]).any() for k in range(50))


def test_reset_forgets_a_chain() -> None:
    c = EventCounter(HealthConfig(events=2, window=0.01), DT, batch=2)
    c.update([[1, 0, 0], [1, 0, 0]])
    c.update([[0, 0, 0], [0, 0, 0]])
    c.reset(np.array([True, False]))
    assert c.update([[1, 0, 0], [1, 0, 0]])[:, 0].tolist() == [False, True]


def test_the_bound_in_seconds() -> None:
    cfg = HealthConfig(events=3, window=1.0)
    assert cfg.bound(0.5) == 1.0
    assert cfg.bound(1.0) == 2.0
    assert cfg.bound(1.0 + 1e-9) == math.inf


@pytest.mark.parametrize(
    ("kw", "msg"),
    [
        ({"events": 1}, "events: expected"),
        ({"events": 2.5}, "events"),
        ({"window": 0.0}, "window"),
        ({"window": math.inf}, "window"),
        ({"enabled": 1}, "enabled"),
    ],
)
def test_bad_configuration_is_refused_by_name(kw: dict[str, object], msg: str) -> None:
    with pytest.raises(ConfigError, match=msg):
        HealthConfig(**kw)  # type: ignore[arg-type]


def test_bad_flags_are_refused_by_name() -> None:
    c = EventCounter(HealthConfig(), DT, batch=2)
    with pytest.raises(DimensionError, match=r"^flags: expected shape"):
        c.update(np.zeros((3, 3), dtype=bool))
    with pytest.raises(DimensionError, match=r"^in_service: expected shape"):
        c.update(np.zeros((2, 3), dtype=bool), np.ones((2, 2), dtype=bool))


# -- bursts ---------------------------------------------------------------------------------


def _on(f: Fault, n: int = 4000) -> list[int]:
    c = FaultInjector([f], 1).faults[0]
    return [k for k in range(n) if c.active(k * DT)[0]]


def test_one_sample_bursts_land_on_their_samples() -> None:
    f = Fault("actuator", 1, "hardover", at=0.35, until=1.0, every=0.15, width=DT, polarity=1)
    assert _on(f) == [700, 1000, 1300, 1600, 1900]
    assert float(f.bursts) == 5.0  # type: ignore[arg-type]


def test_a_burst_lasts_its_width_and_until_ends_the_pattern() -> None:
    f = Fault("controller", 2, "omission", at=0.1, until=0.201, every=0.05, width=1e-3)
    assert _on(f) == [200, 201, 300, 301, 400, 401]
    assert float(f.bursts) == 3.0  # type: ignore[arg-type]
    g = Fault("controller", 2, "omission", at=0.1, every=0.05, width=1.5e-3)
    assert _on(g, 320) == [200, 201, 202, 300, 301, 302]
    assert float(g.bursts) == math.inf  # type: ignore[arg-type]


def test_bursts_per_run() -> None:
    f = Fault("sensor", 1, "bias", at=[0.0, np.inf], every=[0.01, 0.02], width=DT, size=1e-5)
    c = FaultInjector([f], 2).faults[0]
    on = np.array([c.active(k * DT) for k in range(50)])
    assert np.flatnonzero(on[:, 0]).tolist() == [0, 20, 40]
    assert not on[:, 1].any()


@pytest.mark.parametrize(
    ("kw", "msg"),
    [
        ({"every": 0.1}, "bursts need both every and width"),
        ({"width": 0.1}, "bursts need both every and width"),
        ({"every": 0.1, "width": 0.1}, "width expected < every"),
        ({"every": 0.0, "width": 0.0}, "every expected a non-zero"),
        ({"every": -1.0, "width": 0.1}, "every expected >= 0"),
    ],
)
def test_bad_bursts_are_refused_by_name(kw: dict[str, float], msg: str) -> None:
    with pytest.raises(FaultError, match=msg):
        Fault("controller", 1, "omission", at=0.5, **kw)


def test_process_faults_cannot_burst() -> None:
    with pytest.raises(FaultError, match="every/width are not allowed"):
        Fault("channel", 1, "kill", at=0.5, every=0.1, width=0.01)
    assert _on(Fault("channel", 1, "garble", at=0.0, every=0.01, width=DT), 50) == [0, 20, 40]


# -- the bounded hold (triplex.system.channel) ------------------------------------------------


class _Words:
    """The voted gain words of every frame (what the processors' adaptation shows)."""

    def __init__(self) -> None:
        self.w: list[np.ndarray] = []

    def record(self, frame: Any) -> None:
        self.w.append(frame.node.frame[:, :4].copy())

    def changes(self) -> list[int]:
        w = np.array(self.w)[:, 0, :]
        return (np.flatnonzero(np.any(w[1:] != w[:-1], axis=1)) + 1).tolist()


def _voted(
    release_frames: int | None, fault: Fault | None = None, never_steady: bool = True
) -> _Words:
    """The voted gain words of every frame, ``fault`` injected, the hold released
    ``release_frames`` frames after the flag (0.5 s if None); with ``never_steady`` a held row
    never counts enough steady windows to resume on them (only the release frees it), while
    every row still adapts on its steady windows."""
    import triplex.system.channel as channel

    system = dataclasses.replace(
        reference_system(), identify_release=0.5 if release_frames is None else release_frames * DT
    )
    rec = _Words()
    before = channel.IDENTIFY_STEADY_UPDATES
    channel.IDENTIFY_STEADY_UPDATES = 10**9 if never_steady else before
    try:
        faults = [] if fault is None else [fault]
        with Simulation(system, faults, 0.96, [3], recorders=[rec]) as sim:
            sim.run()
    finally:
        channel.IDENTIFY_STEADY_UPDATES = before
    return rec


def _voted_changes(release_frames: int | None) -> list[int]:
    """Frames at which the voted words change; with ``release_frames``, servo lane 2 hardover
    for one frame at 0.4 s (frame 800): a lane miscompare that never confirms."""
    glitch = Fault("actuator", 2, "hardover", at=0.4, until=0.4 + DT, polarity=1)
    return _voted(release_frames, None if release_frames is None else glitch).changes()


def test_a_flag_that_never_confirms_releases_the_hold_exactly_at_identify_release() -> None:
    free = _voted_changes(None)
    # the identifier updates once per blade period: frames 692 + 93 j (the voted words
    # change in the frame of the update), from the first steady window on (878)
    assert free[:4] == [878, 971, 1064, 1157]
    # the flag is seen at frame 800; its hold ends at the first update at or after
    # 800 + release: 1808 with 1008 frames; one frame more and it waits for the next update
    at = _voted_changes(1008)
    assert [k for k in at if 800 < k][:2] == [1808, 1901] and 1715 not in at
    later = _voted_changes(1009)
    assert [k for k in later if 800 < k][:1] == [1901] and 1808 not in later
    assert [k for k in at if k < 800] == [k for k in free if k < 800]  # before: untouched


def test_an_omitted_gain_frame_holds_nothing() -> None:
    """A gain frame that did not arrive is never voted (the node knows it is missing), so it
    cannot reach the loop and holds no adaptation: processor 2's frame omitted at frame 800
    leaves every voted word of every frame as fault-free (the two others agree), while the
    node still counts the omission (``NodeReport.flagged``, toward the processor's health)
    and its status word shows no miscompare."""
    free = np.array(_voted(1008).w)
    rec = _voted(1008, Fault("controller", 2, "omission", at=0.4, until=0.4 + DT))
    assert np.array_equal(np.array(rec.w), free)
    system = reference_system()
    node = VotingNode(system, 1, 4)
    words = np.full((1, 4, 3), 2048, dtype=np.int64)
    out = node.step(words, np.array([[False, True, False]]))
    assert out.flagged.tolist() == [[False, True, False]]
    assert not flagged_in_service(out.frame[:, 4]).any()
    words[0, :, 1] += 25  # a miscompare over the 24-LSB threshold is in the status word
    out = node.step(words, np.array([[False, False, False]]))
    assert flagged_in_service(out.frame[:, 4]).tolist() == [[False, True, False]]
    words[0, :, 1] -= 1  # exactly at the threshold: none
    out = VotingNode(system, 1, 4).step(words, np.array([[False, False, False]]))
    assert not out.flagged.any() and not flagged_in_service(out.frame[:, 4]).any()


# -- in the system: plane 2's node and plane 3's lanes ----------------------------------------


def _burst_run(plane: str, kind: str, spacing: int, window: int = 100) -> dict[str, float]:
    """Three one-sample bursts ``spacing`` frames apart from frame 700 (0.35 s), with the
    accounting's window ``window`` frames: the run's metrics."""
    system = dataclasses.replace(reference_system(), health=HealthConfig(window=window * DT))
    f = Fault(plane, 2, kind, at=0.35, until=0.35 + 2 * spacing * DT + DT, every=spacing * DT,
              width=DT)  # fmt: skip
    return simulate(system, [f], duration=0.6, seeds=[4]).run(0)


@pytest.mark.parametrize(
    ("plane", "kind", "lag"),
    [("controller", "omission", 1), ("actuator", "loss_of_command", 0)],
)
def test_three_events_exactly_window_apart_isolate_at_the_third(
    plane: str, kind: str, lag: int
) -> None:
    # the node isolates on every word from the next frame (lag 1); a lane is shut at the sample
    m = _burst_run(plane, kind, spacing=100)
    assert m[f"{plane}.2.isolated"] == 1
    assert m[f"{plane}.2.isolated_at"] == pytest.approx((700 + 200 + lag) * DT, abs=1e-9)
    for c in (1, 3):
        assert m[f"{plane}.{c}.isolated"] == 0


@pytest.mark.parametrize(
    ("plane", "kind"), [("controller", "omission"), ("actuator", "loss_of_command")]
)
def test_three_events_one_frame_further_apart_isolate_nothing(plane: str, kind: str) -> None:
    m = _burst_run(plane, kind, spacing=101)
    assert all(m[f"{plane}.{c}.isolated"] == 0 for c in (1, 2, 3))
    assert m[f"{plane}.2.detected_at"] == pytest.approx(0.35, abs=1e-9)  # each one was seen


# -- plane 1: eq. 11 over the window -----------------------------------------------------------


def _located(alarms: list[tuple[int, int, int]], window: float = 0.01) -> list[tuple[int, int]]:
    """(sample, sensor) located, fed one row of pair alarms (1,2), (2,3), (3,1) per sample."""
    loc = PairEventLocator(HealthConfig(events=3, window=window), DT, batch=1)
    out = []
    for k, a in enumerate(alarms):
        hit = loc.update([a], [[True, True, True]])
        out += [(k, int(s)) for s in np.flatnonzero(hit[0])]
    return out


Z = (0, 0, 0)


def test_a_sensor_whose_two_pairs_alarm_in_turn_is_located_at_the_third_event() -> None:
    # sensor 2 (index 1) is in pairs (1,2) and (2,3): alarms of one, then the other
    seq = [(1, 0, 0), Z, (0, 1, 0), Z, (1, 0, 0), Z]
    assert _located(seq) == [(4, 1)]
    assert _located(seq[:4]) == []  # two events are not enough


def test_one_pair_alone_locates_nothing_and_the_third_pair_vetoes() -> None:
    assert _located([(1, 0, 0), Z] * 5) == []  # one pair: either of its two sensors
    assert _located([(1, 0, 0), Z, (0, 1, 0), Z, (0, 0, 1), Z, (1, 0, 0), Z]) == []


def test_pair_events_beyond_the_window_do_not_chain() -> None:
    # window 0.01 s = 20 samples: the third event 20 samples after the second still counts
    on = [Z] * 60
    for k, a in ((0, (1, 0, 0)), (20, (0, 1, 0)), (40, (1, 0, 0))):
        on[k] = a
    assert _located(on) == [(40, 1)]
    on[40], on[41] = Z, (1, 0, 0)  # 21 after: the first chain has lapsed
    assert _located(on) == []


# -- the strategies draw the same space ----------------------------------------------------------


@settings(max_examples=40)
@given(burst_cases())
def test_every_drawn_burst_pattern_is_a_valid_fault(f: FaultCase) -> None:
    fault = f.fault()
    assert fault.every is not None and fault.width is not None
    assert 2 <= f.bursts <= 50
    assert 0.005 <= float(fault.every) <= 0.5 and DT <= float(fault.width) < float(fault.every)
    assert float(fault.width) <= max(DT, CONFIRMATION[f.plane])


@settings(max_examples=40)
@given(asymmetric_cases())
def test_every_drawn_byzantine_sender_offsets_one_or_two_receivers(f: FaultCase) -> None:
    offsets = [f.param(f"to{j}") for j in (1, 2, 3)]
    assert 1 <= sum(o != 0 for o in offsets) <= 2
    assert all(o == 0 or 1 <= abs(o) <= 1000 for o in offsets)
    f.fault()  # valid


def test_a_third_pair_alarm_just_before_the_chain_vetoes_it() -> None:
    # two faults at once (a stuck sensor 1 and a biased sensor 2, found by the claims search):
    # pair (1,2) alarms first, then (3,1) and (2,3) in turn; sensor 3 is in (2,3) and (3,1)
    # but pair (1,2)'s alarm just before says it is not sensor 3's fault alone
    seq = [(1, 0, 0), Z, (0, 0, 1), Z, (0, 1, 0), Z, (0, 0, 1), Z]
    assert _located(seq) == []


def test_nothing_is_located_without_three_sensors_in_use() -> None:
    loc = PairEventLocator(HealthConfig(events=3, window=0.01), DT, batch=1)
    hits = [
        loc.update([a], [[True, True, False]]).any()
        for a in ((1, 0, 0), Z, (0, 1, 0), Z, (1, 0, 0), Z)
    ]
    assert not any(hits)
