"""SensorMonitor: each fault kind on each sensor under the 21.6 Hz vibration, isolation logic."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from triplex.errors import ConfigError, DimensionError, ThresholdError
from triplex.quantizer import Quantizer
from triplex.sensors.monitor import (
    SensorMonitor,
    SensorMonitorConfig,
    SensorStatus,
    capability,
    isolation_logic,
)

DT, OMEGA = 5e-4, 135.72
KINDS = ("bias", "zero", "stuck", "drift", "noise")


def readings(
    rng: np.random.Generator,
    runs: int,
    steps: int,
    faults: list[tuple[str, int, int]] | None = None,
    *,
    amplitude: float = 1.8e-3,
    transient: float = 0.0,
) -> np.ndarray:
    """Three quantised sensors (runs, steps, 3) of Delta(t); ``faults`` per run (kind, sensor,
    onset) or None; a common slow transient of peak ``transient`` (a 3 g manoeuvre)."""
    t = np.arange(steps) * DT
    phase = rng.uniform(0.0, 2.0 * np.pi, (runs, 1))
    delta = amplitude * np.sin(OMEGA * t + phase) + 0.1 * amplitude * np.sin(2 * OMEGA * t)
    delta = delta + transient * 2.0 * (np.exp(-t / 0.2) - np.exp(-t / 0.05)) / 1.05
    y = delta[:, :, None] + 5e-6 * rng.standard_normal((runs, steps, 3))
    q = Quantizer(12, 5e-3)
    for i, (kind, s, onset) in enumerate(faults or []):
        f = slice(onset, None)
        if kind == "bias":
            y[i, f, s] += 40e-6
        elif kind == "drift":
            y[i, f, s] += 0.05 * (t[f] - t[onset])  # 25 um per 10 samples
        elif kind == "noise":
            y[i, f, s] += 50e-6 * rng.standard_normal(steps - onset)
        elif kind == "intermittent":
            y[i, f, s] += 60e-6 * ((np.arange(steps - onset) // 40) % 2 == 0)
    y = q.quantize(y)
    for i, (kind, s, onset) in enumerate(faults or []):
        if kind == "zero":
            y[i, onset:, s] = 0.0
        elif kind == "stuck":
            y[i, onset:, s] = y[i, onset - 1, s]
    return y


def run(mon: SensorMonitor, y: np.ndarray) -> list:  # type: ignore[type-arg]
    return [mon.update(y[:, k]) for k in range(y.shape[1])]


def test_each_fault_kind_on_each_sensor_is_isolated(rng: np.random.Generator) -> None:
    cases = [(k, s, 150) for k, s in itertools.product((*KINDS, "intermittent"), range(3))]
    cases = cases * 3
    y = readings(rng, len(cases), 400, cases)
    out = run(SensorMonitor(), y)
    last = out[-1]
    for i, (kind, s, onset) in enumerate(cases):
        assert last.isolated[i].tolist() == [j == s for j in range(3)], (kind, s)
        delay = int(last.isolated_at[i, s]) - onset
        assert 0 <= delay <= 10, (kind, s, delay)
        assert last.status[i] == SensorStatus.ONE_ISOLATED
        # the replaced reading is the mean of the two good ones, from the isolating step on
        k = int(last.isolated_at[i, s])
        good = [j for j in range(3) if j != s]
        np.testing.assert_allclose(out[k].values[i, s], y[i, k, good].mean())
        assert out[k - 1].status[i] in (SensorStatus.ALL_GOOD, SensorStatus.DISAGREEMENT_UNRESOLVED)


def test_fault_free_with_manoeuvre_transient_isolates_nothing(rng: np.random.Generator) -> None:
    y = readings(rng, 40, 1500, transient=3e-3)
    # averaged over runs (random vibration phases) the common transient of about 3 mm remains
    assert np.ptp(y[:, :, 0].mean(axis=0)) > 2.5e-3
    mon = SensorMonitor()
    for k in range(y.shape[1]):
        r = mon.update(y[:, k])
        assert (r.status == SensorStatus.ALL_GOOD).all()
        np.testing.assert_array_equal(r.values, y[:, k])
    assert not r.isolated.any()


def test_second_fault_after_isolation_is_reported_failed(rng: np.random.Generator) -> None:
    y = readings(rng, 6, 500, [("bias", i % 3, 100) for i in range(6)])
    for i in range(6):  # second fault on another sensor at step 300
        y[i, 300:, (i + 1) % 3] = 0.0
    mon = SensorMonitor()
    out = run(mon, y)
    r = out[-1]
    assert ((mon.failed_at >= 300) & (mon.failed_at <= 305)).all()
    for i in range(6):
        first = i % 3
        assert r.isolated[i].tolist() == [j == first for j in range(3)]
        assert r.status[i] == SensorStatus.FAILED
        assert not r.valid[i] and not r.can_detect[i] and not r.can_isolate[i]
        s299 = out[299]
        assert s299.status[i] == SensorStatus.ONE_ISOLATED and s299.valid[i]
        assert s299.can_detect[i] and not s299.can_isolate[i]
    assert "cannot isolate" in capability(SensorStatus.ONE_ISOLATED)


@pytest.mark.parametrize("fp", [1, 2, 4, 7])
def test_failed_needs_the_remaining_pair_to_exceed_failed_persistence_steps(fp: int) -> None:
    """After one isolation, FAILED (latched) lands exactly failed_persistence - 1 steps after
    the remaining pair starts exceeding: a second fault large enough to exceed from its first
    sample, no noise, so the step is exact."""
    steps = 400
    t = np.arange(steps) * DT
    y = np.repeat((1.8e-3 * np.sin(OMEGA * t))[None, :, None], 3, axis=2)
    y[:, 100:, 0] += 200e-6  # sensor 1: isolated at once
    y[:, 300:, 1] += 200e-6  # sensor 2: pair (2,3) exceeds from step 300 on
    mon = SensorMonitor(SensorMonitorConfig(failed_persistence=fp))
    out = run(mon, y)
    assert out[100].isolated.tolist() == [[True, False, False]]
    assert mon.failed_at.tolist() == [300 + fp - 1]
    assert out[300 + fp - 2].status[0] == SensorStatus.ONE_ISOLATED  # one step short: not yet
    assert out[300 + fp - 1].status[0] == SensorStatus.FAILED


def test_two_simultaneous_faults_are_unresolved_not_isolated(rng: np.random.Generator) -> None:
    y = readings(rng, 3, 300)
    y[:, 100:, 0] += 80e-6
    y[:, 100:, 1] -= 80e-6  # all three pairs disagree
    out = run(SensorMonitor(), y)
    assert not out[-1].isolated.any()
    assert (out[-1].status == SensorStatus.DISAGREEMENT_UNRESOLVED).all()
    assert not out[-1].valid.any()


def test_one_pair_alone_alarming_leaves_the_mid_value_vouched_for() -> None:
    """Sensors 1 and 2 off by +/-4 um, no noise: pair (1,2) sees 8 um and alarms, the pairs with
    sensor 3 see 4 um and do not. One of sensors 1, 2 is suspect, sensor 3 agrees with both:
    the mid value (sensor 3's reading) is good, and valid stays true; not when all three pairs
    alarm (the test above)."""
    steps = 300
    t = np.arange(steps) * DT
    y = np.repeat((1.8e-3 * np.sin(OMEGA * t))[None, :, None], 3, axis=2)
    y[:, 100:, 0] += 4e-6
    y[:, 100:, 1] -= 4e-6
    out = run(SensorMonitor(), y)
    last = out[-1]
    assert last.pair_alarm.tolist() == [[True, False, False]]
    assert last.status[0] == SensorStatus.DISAGREEMENT_UNRESOLVED
    assert not last.isolated.any()
    assert last.valid.all()
    assert last.selected[0] == y[0, -1, 2]  # the mid value: sensor 3, between the other two
    first = next(k for k, r in enumerate(out) if r.pair_alarm.any())
    assert all(r.valid.all() for r in out[first:])


@pytest.mark.parametrize("pattern", list(itertools.product([False, True], repeat=3)))
def test_isolation_truth_table(pattern: tuple[bool, bool, bool]) -> None:
    # pairs (1,2), (2,3), (3,1): sensor 1 <-> pairs 0 and 2, sensor 2 <-> 0, 1, sensor 3 <-> 1, 2
    expected = {(True, False, True): 0, (True, True, False): 1, (False, True, True): 2}
    assert int(isolation_logic([pattern])[0]) == expected.get(pattern, -1)


def test_harmonic_signature_catches_small_zero_output_that_bias_glr_misses(
    rng: np.random.Generator,
) -> None:
    """With a vibration of 8 um (about one pair-noise std) a zero-output sensor turns the pair
    difference into a zero-mean sinusoid: the constant-bias GLR rarely sees it within 200
    samples, the in-phase/quadrature signature does."""
    runs, onset, horizon = 40, 150, 200
    cases = [("zero", 0, onset)] * runs
    y = readings(rng, runs, onset + horizon, cases, amplitude=8e-6)
    found = {}
    for name, harmonics in (("harmonic", (OMEGA, 2 * OMEGA)), ("bias", ())):
        r = run(SensorMonitor(SensorMonitorConfig(harmonics=harmonics)), y)[-1]
        assert not r.isolated[:, 1:].any()
        found[name] = float(r.isolated[:, 0].mean())
    assert found["harmonic"] >= 0.9
    assert found["bias"] <= 0.6


def test_batch_of_one_equals_batched(rng: np.random.Generator) -> None:
    cases = [("bias", 1, 50), ("zero", 2, 60), ("stuck", 0, 70), ("noise", 1, 40)]
    y = readings(rng, 4, 150, cases)
    big = run(SensorMonitor(), y)[-1]
    for i in range(4):
        one = run(SensorMonitor(), y[i : i + 1])[-1]
        np.testing.assert_array_equal(one.isolated[0], big.isolated[i])
        np.testing.assert_array_equal(one.isolated_at[0], big.isolated_at[i])
        np.testing.assert_allclose(one.values[0], big.values[i])


def test_reset_readmits_sensors(rng: np.random.Generator) -> None:
    y = readings(rng, 2, 200, [("bias", 0, 50), ("bias", 1, 50)])
    mon = SensorMonitor()
    run(mon, y)
    mon.reset(np.array([True, False]))
    r = mon.update(y[:, 0])  # healthy sample: run 0 starts clean, run 1 keeps its isolation
    assert r.isolated.tolist() == [[False, False, False], [False, True, False]]
    mon.reset()
    assert mon.n_updates == 0


def test_filter_that_tracks_a_bias_caps_the_information() -> None:
    mon = SensorMonitor(SensorMonitorConfig(bias_process_noise=1e-12))
    whole = SensorMonitor()
    info = mon.information[:, 0, 0]  # bias component of C(a)
    info_whole = whole.information[:, 0, 0]
    assert info[-1] < 0.5 * info_whole[-1]
    assert info[-1] - info[-11] < 0.2 * (info_whole[-1] - info_whole[-11])


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"window": 0}, ThresholdError, "window"),
        ({"dt": 0.0}, ThresholdError, "dt"),
        ({"noise_std": -1.0}, ThresholdError, "noise_std"),
        ({"false_alarm": 1.5}, ThresholdError, "false_alarm"),
        ({"threshold": -3.0}, ThresholdError, "threshold"),
        ({"harmonics": (7000.0,)}, ConfigError, "Nyquist"),
        ({"lsb": -1.0}, ConfigError, "lsb"),
        ({"persistence": 0}, ConfigError, "persistence"),
        ({"bias_process_noise": -1.0}, ConfigError, "bias_process_noise"),
    ],
)
def test_invalid_config(kwargs: dict[str, object], error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        SensorMonitorConfig(**kwargs)  # type: ignore[arg-type]


def test_update_checks_shapes() -> None:
    mon = SensorMonitor()
    with pytest.raises(DimensionError, match="y: expected last axis of size 3"):
        mon.update(np.zeros((2, 4)))
    mon.update(np.zeros((2, 3)))
    with pytest.raises(DimensionError, match="expected 2 runs"):
        mon.update(np.zeros((3, 3)))
