"""``reset(mask)``: every streaming part restarts some runs of a batch while the others go on.

Two properties per part: the runs that are not reset give exactly the numbers of a batch that
was never reset, and the reset runs start again from their initial state (to the sample where a
part has a window to refill).
"""

from __future__ import annotations

import numpy as np
import pytest

from faults import Fault, FaultInjector
from triplex.actuators.servovalve import TriplexServovalve
from triplex.errors import DimensionError
from triplex.loop.closed_loop import Disturbance, identification_config
from triplex.loop.config import OMEGA_B
from triplex.loop.control import DiscreteController
from triplex.loop.identification import HarmonicDemodulator, OnlineIdentifier
from triplex.system import reference_system
from triplex.system.channel import Channel
from triplex.system.config import servo_response
from triplex.system.node import VotingNode
from triplex.system.physics import Physics

DT = 5e-4
MASK = np.array([False, True])


def test_demodulator_restarts_a_run_and_refills_its_window_to_the_sample() -> None:
    w = 93
    t = np.arange(400) * DT
    x = np.stack([np.cos(OMEGA_B * t), 2.0 * np.sin(OMEGA_B * t)], axis=1)[:, :, None]
    ref = HarmonicDemodulator(DT, (OMEGA_B,), window=w)
    dem = HarmonicDemodulator(DT, (OMEGA_B,), window=w)
    ready_at = None
    for k in range(400):
        a, b = ref.update(x[k]), dem.update(x[k])
        if k == 199:
            dem.reset(mask=MASK)
        elif k > 199:
            assert np.array_equal(a.phasors[0], b.phasors[0])  # run 0 goes on untouched
            if np.isnan(b.phasors[1]).any():
                assert ready_at is None
            elif ready_at is None:
                ready_at = k
    assert ready_at == 199 + w  # the w samples after the reset, not one fewer
    assert np.allclose(dem.estimate().phasors[1, 0], [-2.0j], atol=1e-9)
    with pytest.raises(DimensionError, match="mask"):
        dem.reset(mask=[True])


def test_identifier_restart_goes_back_to_the_initial_gains_and_waits_for_its_window() -> None:
    cfg = identification_config(reference_system().loop, servo_response(reference_system().servo))
    rng = np.random.default_rng(2)
    f, d = rng.standard_normal((600, 2)) * 100.0, rng.standard_normal((600, 2)) * 1e-3
    ref, idf = OnlineIdentifier(cfg), OnlineIdentifier(cfg)
    for o in (ref, idf):
        o.reset(2)
    for k in range(600):
        a, b = ref.update(f[k], d[k]), idf.update(f[k], d[k])
        if k == 299:
            idf.reset(mask=MASK)
            assert np.array_equal(idf.gains[1], np.asarray(cfg.initial_gains))
            held = idf.gains[1].copy()
        elif k > 299:
            assert np.array_equal(a.gains[0], b.gains[0])
            if k < 299 + cfg.window_samples:
                assert np.array_equal(b.gains[1], held)  # no adaptation on a partial window
    assert not np.array_equal(idf.gains[1], held)  # and it adapts once the window is full


def test_functional_parts_reset_rows_to_their_initial_state() -> None:
    ctrl = DiscreteController(reference_system().loop.controller)
    x = np.arange(2 * ctrl.n_states, dtype=np.float64).reshape(2, -1)
    r = ctrl.reset(x, MASK)
    assert np.array_equal(r[0], x[0]) and np.array_equal(r[1], ctrl.initial_state(1)[0])
    sv = TriplexServovalve()
    s = sv.initial_state(2)
    for _ in range(30):
        s, _ = sv.step(s, [[800.0, 800.0, 800.0], [800.0, 800.0, -800.0]])
    r2 = sv.reset(s, MASK)
    fresh = sv.initial_state(1)
    for name in ("y", "q", "drift", "active", "miscompare_count", "shut_down_at"):
        assert np.array_equal(getattr(r2, name)[0], getattr(s, name)[0]), name
        assert np.array_equal(getattr(r2, name)[1], getattr(fresh, name)[0]), name
    assert r2.k == s.k


def test_voting_node_restart_is_a_fresh_node_for_that_run() -> None:
    system = reference_system()
    node, fresh = VotingNode(system, 2, 4), VotingNode(system, 1, 4)
    bad = np.array([[2048, 2048, 2600]] * 4)
    for _ in range(6):
        node.step(np.stack([bad, bad]))
    node.reset(MASK)
    good = np.array([[2048, 2049, 2050]] * 4)
    for _ in range(3):
        a, b = node.step(np.stack([good, good])), fresh.step(good[None])
        assert np.array_equal(a.frame[1], b.frame[0]) and np.array_equal(
            a.isolated[1], b.isolated[0]
        )
        assert a.isolated[0].tolist() == [False, False, True]  # run 0 keeps its isolation


def _drive(ch: Channel, k: int, delta: np.ndarray, noise: np.ndarray) -> tuple[np.ndarray, ...]:
    """One frame of a channel bank on its own (channel 1's gain words stand for the vote):
    every word it sent, and whether each channel has isolated sensor 2."""
    b = ch.batch
    words = ch.sense(k, delta, noise, np.zeros_like(noise), np.zeros(b, dtype=np.bool_))
    gains, report = ch.process(k, words.transpose(0, 2, 1), 100.0 * delta)
    voted = np.concatenate([gains[:, :, 0], np.zeros((b, 1), dtype=np.int64)], axis=1)
    cmd = ch.command(k, voted)
    sent = np.concatenate([words.reshape(b, -1), gains.reshape(b, -1), cmd], axis=1)
    return sent, report.sensor_isolated[:, :, 1]


def test_channel_restart_gives_a_fresh_channels_words_and_leaves_the_other_run() -> None:
    system = reference_system()
    # Run 1's sensor 2 reads zero from 0.01 s until the restart at 0.1 s (frame 200): its
    # channels have isolated it by then.
    inj = FaultInjector([Fault("sensor", 2, "zero", at=[np.inf, 0.01], until=[np.inf, 0.1])], 2)
    ch, ref = Channel(system, 2, inj), Channel(system, 2, inj)
    fresh = Channel(system, 1, FaultInjector([], 1))
    rng = np.random.default_rng(5)
    t = np.arange(400) * DT
    delta = 1.8e-3 * np.sin(OMEGA_B * t)
    noise = rng.standard_normal((400, 2, 3))
    for k in range(200):
        _, iso = _drive(ch, k, np.full(2, delta[k]), noise[k])
        _drive(ref, k, np.full(2, delta[k]), noise[k])
    assert iso.tolist() == [[False] * 3, [True] * 3]
    ch.reset(MASK, 200)
    for j, k in enumerate(range(200, 260)):
        (a, iso), (r, _) = (
            _drive(ch, k, np.full(2, delta[k]), noise[k]),
            _drive(ref, k, np.full(2, delta[k]), noise[k]),
        )
        f, _ = _drive(fresh, j, np.full(1, delta[k]), noise[k][1:])
        assert np.array_equal(a[0], r[0]), k  # run 0 goes on untouched
        assert np.array_equal(a[1], f[0]), k  # run 1 sends what a fresh channel sends
        assert not iso[1].any()


def test_physics_restart_puts_a_run_at_rest_and_restarts_its_noise_stream() -> None:
    system = reference_system()
    dist = Disturbance.sine(1000.0, OMEGA_B)
    ph = Physics(system, [7, 8], dist, FaultInjector([], 2), 1200)
    ref = Physics(system, [7, 8], dist, FaultInjector([], 2), 1200)
    fresh = Physics(system, [8], dist, FaultInjector([], 1), 1200)
    cmd = np.full((2, 3), 2048, dtype=np.int64)
    none = np.zeros((2, 3), dtype=np.bool_)
    for k in range(700):  # past one block of 512 draws
        ph.sense(k), ref.sense(k)
        ph.actuate(k, cmd, none), ref.actuate(k, cmd, none)
    ph.reset(MASK)
    assert np.array_equal(ph.x[1], np.zeros_like(ph.x[1]))
    for j, k in enumerate(range(700, 1100)):
        a, r, f = ph.sense(k), ref.sense(k), fresh.sense(j)
        assert np.array_equal(a.noise[0], r.noise[0]) and np.array_equal(a.f_t[0], r.f_t[0])
        assert np.array_equal(a.noise[1], f.noise[0]), k
        assert np.array_equal(a.fault_noise[1], f.fault_noise[0]), k
        ph.actuate(k, cmd, none), ref.actuate(k, cmd, none)
        fresh.actuate(j, cmd[:1], none[:1])
