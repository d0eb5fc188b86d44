"""Importance sampling of the whole system (:func:`triplex.simulate`'s ``tilt``): the physics'
tilted noise streams are the draws :mod:`triplex.rare` weighs, bit for bit; each run's
``log_weight``; and a weighted false-alarm estimate inside the brute-force interval."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from triplex.errors import ConfigError
from triplex.rare import Tilt, binomial_estimate, run_log_weights, tilted_normals, weighted_estimate
from triplex.system import reference_system, simulate
from triplex.system.physics import _Streams

TILT = Tilt.shift_over(20, 45, [0.8, -0.3, 0.0]).mirrored().defensive(0.25)


def test_the_streams_tilt_block_by_block_as_the_whole_run() -> None:
    """Blocks of 16 frames, the tilt's interval across three of them: every draw the same bits
    as the run's whole draws tilted at once."""
    seeds = [3, 4, np.random.SeedSequence(9, spawn_key=(2, 5))]
    st = _Streams(seeds, 3, block=16, fault_draws=False, tilt=TILT)
    got = np.stack([st.draw(k)[0] for k in range(50)], axis=1)
    want = tilted_normals(seeds, 50, 3, TILT)
    assert np.array_equal(got.view(np.int64), want.z.view(np.int64))
    assert np.array_equal(st.component, want.component)
    assert set(st.component.tolist()) <= set(range(TILT.components))


def test_a_tilted_simulation_reports_each_runs_exact_log_weight() -> None:
    system = reference_system()
    seeds = [11, 12, 13, 14]
    r = simulate(system, duration=0.03, seeds=seeds, tilt=TILT)
    n = round(0.03 / system.loop.controller.dt)
    want = run_log_weights(seeds, n, TILT)
    assert np.array_equal(r.metrics["log_weight"].view(np.int64), want.view(np.int64))
    alone = simulate(system, duration=0.03, seeds=[13], tilt=TILT)
    for k, v in alone.metrics.items():
        assert np.array_equal(v.view(np.int64), r.metrics[k][2:3].view(np.int64)), k
    plain = simulate(system, duration=0.03, seeds=seeds)
    assert "log_weight" not in plain.metrics
    # the tilt changed the draws, and with them the runs
    assert not np.array_equal(plain.metrics["peak_displacement_m"],
                              r.metrics["peak_displacement_m"])  # fmt: skip


def test_bad_tilts_are_one_line_errors() -> None:
    system = reference_system()
    with pytest.raises(
        ConfigError, match=r"tilt: expected a triplex.rare.Tilt, a SignatureTilt or None"
    ):
        simulate(system, duration=0.01, tilt="shift")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"tilt: expected the three sensors' noise \(width 3\)"):
        simulate(system, duration=0.01, tilt=Tilt.shift_over(0, 5, [1.0]))
    with pytest.raises(ConfigError, match=r"the run's 20 frames, got width 3 up to frame 45"):
        simulate(system, duration=0.01, tilt=TILT)


def _false_alarm(m: dict[str, np.ndarray]) -> np.ndarray:
    return np.any([m[f"sensor.{c}.false_alarms"] > 0 for c in (1, 2, 3)], axis=0)


def test_the_weighted_false_alarm_estimate_is_inside_the_brute_force_interval() -> None:
    """Plane 1's false alarms in 0.2 s runs, its pairs' per-step rate raised to 0.1 (about
    12 % of runs alarm): 1000 runs by brute force, 500 others with sensor 1's noise shifted by
    0.3 sigma (both signs) over the last 60 frames; each estimate lies inside the other's 95 %
    interval, and more of the tilted runs alarm. (At this rate the tilt buys little; the point
    is that the weights make the tilted runs tell the untilted probability.)"""
    ref = reference_system()
    system = dataclasses.replace(ref, monitor=dataclasses.replace(ref.monitor, false_alarm=0.1))
    n = round(0.2 / ref.loop.controller.dt)
    brute = _false_alarm(simulate(system, duration=0.2, seeds=range(1000)).metrics)
    bf = binomial_estimate(int(brute.sum()), brute.size)
    tilt = Tilt.shift_over(n - 60, n, [0.3, 0.0, 0.0]).mirrored().defensive(0.2)
    r = simulate(system, duration=0.2, seeds=range(10_000, 10_500), tilt=tilt)
    hit = _false_alarm(r.metrics)
    est = weighted_estimate(r.metrics["log_weight"], hit)
    assert bf.interval[0] <= est.p <= bf.interval[1], (est, bf)
    assert est.interval[0] <= bf.p <= est.interval[1], (est, bf)
    assert hit.mean() > brute.mean()
