"""SensorMonitor: each fault kind on each sensor under the 21.6 Hz vibration, isolation logic."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from triplex.errors import ConfigError, DimensionError, ThresholdError
from triplex.quantizer import Quantizer
from triplex.sensors.monitor import (
    ADC_RAIL,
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
    """A second bias (the reading still moves: no in-lane check can say which of the two is
    wrong) after one isolation: FAILED within a few samples."""
    y = readings(rng, 6, 500, [("bias", i % 3, 100) for i in range(6)])
    for i in range(6):  # second fault on another sensor at step 300
        y[i, 300:, (i + 1) % 3] += 200e-6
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
    samples, the in-phase/quadrature signature does (comparison alone: the flat-line check,
    which sees any zero-output sensor after 20 samples, is off)."""
    runs, onset, horizon = 40, 150, 200
    cases = [("zero", 0, onset)] * runs
    y = readings(rng, runs, onset + horizon, cases, amplitude=8e-6)
    found = {}
    for name, harmonics in (("harmonic", (OMEGA, 2 * OMEGA)), ("bias", ())):
        cfg = SensorMonitorConfig(harmonics=harmonics, flatline_samples=0)
        r = run(SensorMonitor(cfg), y)[-1]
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
        ({"window": 0}, ConfigError, r"^window: expected an integer >= 1 .*got 0$"),
        ({"window": 2.5}, ConfigError, r"^window: expected an integer >= 1 .*got 2\.5$"),
        ({"dt": 0.0}, ThresholdError, "dt"),
        ({"noise_std": -1.0}, ThresholdError, "noise_std"),
        ({"false_alarm": 1.5}, ThresholdError, "false_alarm"),
        ({"threshold": -3.0}, ThresholdError, "threshold"),
        ({"harmonics": (7000.0,)}, ConfigError, "Nyquist"),
        ({"lsb": -1.0}, ConfigError, "lsb"),
        ({"persistence": 0}, ConfigError, "persistence"),
        ({"bias_process_noise": -1.0}, ConfigError, "bias_process_noise"),
        ({"range_limit": -1e-3}, ConfigError, "range_limit"),
        ({"range_limit": float("nan")}, ConfigError, "range_limit"),
        ({"range_samples": 0}, ConfigError, "range_samples"),
        ({"flatline_samples": -1}, ConfigError, "flatline_samples"),
        ({"flatline_samples": 2.5}, ConfigError, "flatline_samples"),
    ],
)
def test_invalid_config(kwargs: dict[str, object], error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match) as exc:
        SensorMonitorConfig(**kwargs)  # type: ignore[arg-type]
    assert type(exc.value) is error  # a window is a count: a ConfigError, not a ThresholdError


def test_update_checks_shapes() -> None:
    mon = SensorMonitor()
    with pytest.raises(DimensionError, match="y: expected last axis of size 3"):
        mon.update(np.zeros((2, 4)))
    mon.update(np.zeros((2, 3)))
    with pytest.raises(DimensionError, match="expected 2 runs"):
        mon.update(np.zeros((3, 3)))


# -- in-lane checks -----------------------------------------------------------------------------

IN_LANE_ONLY = {"threshold": 1e30, "variance_threshold": 1e30}  # comparison never alarms


def moving(rng: np.random.Generator, runs: int, steps: int) -> np.ndarray:
    """Three noisy, unquantised readings of Delta (runs, steps, 3): never equal twice in a row."""
    t = np.arange(steps) * DT
    phase = rng.uniform(0.0, 2.0 * np.pi, (runs, 1))
    delta = 1.8e-3 * np.sin(OMEGA * t + phase)
    return np.asarray(delta[:, :, None] + 5e-6 * rng.standard_normal((runs, steps, 3)))


def test_the_in_lane_defaults() -> None:
    """The defaults the docstring derives: the ADC rail, 30 and 20 samples. Of the 12-bit words
    over +/-5 mm the two rails are out of range (and word 1, |y| being symmetric), none other."""
    c = SensorMonitorConfig()
    assert (c.range_limit, c.range_samples, c.flatline_samples) == (ADC_RAIL, 30, 20)
    q = Quantizer(12, 5e-3)
    words = [0, 1, 2, 2047, 2048, 4093, 4094, 4095]
    out = np.abs(q.decode(words)) >= c.range_limit
    assert out.tolist() == [True, True, False, False, False, False, False, True]


@pytest.mark.parametrize("n", [5, 20])
def test_a_flat_line_is_isolated_at_exactly_flatline_samples(
    rng: np.random.Generator, n: int
) -> None:
    """A reading held from sample 50: for n - 1 samples (then moving again) nothing; for n
    samples the sensor is isolated at exactly 50 + n - 1, fault_onset 50 (comparison off: the
    flat-line check alone)."""
    y = moving(rng, 6, 150)
    for i in range(6):
        j, length = i % 3, (n - 1 if i < 3 else n)
        y[i, 50 : 50 + length, j] = y[i, 50, j]
    out = run(SensorMonitor(SensorMonitorConfig(flatline_samples=n, **IN_LANE_ONLY)), y)
    last, k = out[-1], 50 + n - 1
    assert not last.isolated[:3].any()
    assert not any(r.inlane_failed[:3].any() for r in out)
    for i in range(3, 6):
        j = i % 3
        assert last.isolated[i].tolist() == [c == j for c in range(3)]
        assert last.isolated_at[i, j] == k and last.fault_onset[i, j] == 50
        assert not out[k - 1].isolated[i].any() and not out[k - 1].inlane_failed[i].any()
        assert out[k].inlane_failed[i].tolist() == [c == j for c in range(3)]
        assert out[k].status[i] == SensorStatus.ONE_ISOLATED
        assert not out[k + 1].inlane_failed[i].any()  # moving again: the check passes


@pytest.mark.parametrize("where", ["at", "below", "above"])
def test_the_range_limit_at_just_below_and_just_above(rng: np.random.Generator, where: str) -> None:
    """|y| at, one float below and one float above range_limit, from sample 50: for
    range_samples - 1 samples nothing; for range_samples the sensor is isolated at exactly
    50 + range_samples - 1, fault_onset 50, unless below the limit. The reading alternates in
    sign so that it never is flat."""
    c = SensorMonitorConfig(**IN_LANE_ONLY)
    lim = c.range_limit
    x = {"at": lim, "below": np.nextafter(lim, 0.0), "above": np.nextafter(lim, 1.0)}[where]
    n = c.range_samples
    y = moving(rng, 2, 120)
    for i, length in enumerate((n - 1, n)):
        y[i, 50 : 50 + length, 1] = x * (-1.0) ** np.arange(length)
    out = run(SensorMonitor(c), y)
    last, k = out[-1], 50 + n - 1
    assert not last.isolated[0].any()
    if where == "below":
        assert not last.isolated.any() and not any(r.inlane_failed.any() for r in out)
        return
    assert last.isolated[1].tolist() == [False, True, False]
    assert last.isolated_at[1, 1] == k and last.fault_onset[1, 1] == 50
    assert not out[k - 1].isolated[1].any() and out[k].inlane_failed[1, 1]


def test_off_checks_see_nothing_and_with_no_range_check_a_rail_is_flat(
    rng: np.random.Generator,
) -> None:
    """0 disables a check. With the range check off a sensor at the rail reads the same word:
    the flat-line check sees it."""
    y = moving(rng, 2, 100)
    y[:, 20:, 0] = 0.0  # zero output
    y[:, 20:, 2] = -5e-3  # at the rail
    off = SensorMonitorConfig(range_limit=0.0, flatline_samples=0, **IN_LANE_ONLY)
    assert not run(SensorMonitor(off), y)[-1].isolated.any()
    flat_only = SensorMonitorConfig(range_limit=0.0, **IN_LANE_ONLY)
    last = run(SensorMonitor(flat_only), y)[-1]
    assert last.isolated_at.tolist() == [[39, -1, 39]] * 2
    range_only = SensorMonitorConfig(flatline_samples=0, **IN_LANE_ONLY)
    assert run(SensorMonitor(range_only), y)[-1].isolated_at.tolist() == [[-1, -1, 49]] * 2


def test_two_flat_sensors_leave_simplex_and_a_third_failed(rng: np.random.Generator) -> None:
    """Two sensors flat from sample 30 (comparison off): both isolated at 49, the third is used
    alone (SIMPLEX: selected and every value are its reading, valid); the third flat from 80:
    FAILED at 99, latched, not valid."""
    y = moving(rng, 1, 140)
    y[0, 30:, 0] = y[0, 30, 0]
    y[0, 30:, 1] = y[0, 30, 1]
    y[0, 80:, 2] = y[0, 80, 2]
    mon = SensorMonitor(SensorMonitorConfig(**IN_LANE_ONLY))
    out = run(mon, y)
    assert out[48].status[0] == SensorStatus.ALL_GOOD
    for k in (49, 70, 98):
        r = out[k]
        assert r.status[0] == SensorStatus.SIMPLEX and r.valid[0]
        assert r.selected[0] == y[0, k, 2] and r.values[0].tolist() == [y[0, k, 2]] * 3
        assert not r.can_isolate[0] and not r.can_detect[0]
    assert out[-1].isolated_at.tolist() == [[49, 49, 99]]
    assert mon.failed_at.tolist() == [99]
    assert out[98].status[0] == SensorStatus.SIMPLEX
    assert all(r.status[0] == SensorStatus.FAILED and not r.valid[0] for r in out[99:])
    assert "own range and flat-line checks" in capability(SensorStatus.SIMPLEX)


@pytest.mark.parametrize("kind", ["zero", "stuck", "rail"])
def test_a_second_fault_its_own_check_sees_leaves_simplex(
    rng: np.random.Generator, kind: str
) -> None:
    """One sensor biased and isolated by comparison at 100, then another reads zero, stuck or
    -5 mm (the rail) from 300: the remaining pair disagrees, and the monitor waits for the
    second's own check instead of declaring FAILED: isolated at exactly 319 (a stuck reading
    froze at 299's value: 318; the rail after range_samples: 329), and the third is used
    alone. While it waits, the one still moving is used and valid is false."""
    y = moving(rng, 3, 400)
    onset = {"zero": 300, "stuck": 299, "rail": 300}[kind]
    at = {"zero": 319, "stuck": 318, "rail": 329}[kind]
    for i in range(3):
        first, second, third = i, (i + 1) % 3, (i + 2) % 3
        y[i, 100:, first] += 200e-6
        y[i, 300:, second] = {"zero": 0.0, "stuck": y[i, 299, second], "rail": -5e-3}[kind]
    mon = SensorMonitor()
    out = run(mon, y)
    for i in range(3):
        first, second, third = i, (i + 1) % 3, (i + 2) % 3
        assert out[-1].isolated_at[i].tolist() == [
            100 if j == first else at if j == second else -1 for j in range(3)
        ]
        assert out[-1].fault_onset[i, second] == onset
        assert out[at - 1].status[i] == SensorStatus.ONE_ISOLATED
        assert out[at].status[i] == SensorStatus.SIMPLEX and out[at].valid[i]
        # the remaining pair exceeds from 300 (a stuck reading, frozen at 299's, may take a
        # sample or two more); the flat (or out-of-range) one is suspect from its second flat
        # sample (its first out of range) in the pair's alarm and the one still moving is
        # used; after failed_persistence (4) steps of the pair exceeding the monitor waits for
        # the check, not valid meanwhile
        ex = next(k for k in range(300, at) if out[k].pair_alarm[i, second])
        assert ex == 300 or (kind == "stuck" and ex <= 302)
        assert not out[ex - 1].pair_alarm[i, second]
        use = ex + 1 if kind == "zero" else ex
        assert out[use - 1].selected[i] != y[i, use - 1, third]
        for k in range(use, at):
            assert out[k].selected[i] == y[i, k, third], k
            assert out[k].valid[i] == (k < ex + 3), k
        assert out[-1].selected[i] == y[i, -1, third]
    assert (mon.failed_at == -1).all()


def test_two_identical_faults_at_the_same_sample_end_failed_explicitly(
    rng: np.random.Generator,
) -> None:
    """Sensors 1 and 2 read zero from sample 200: they agree and outvote sensor 3 at once
    (eq. 11, latched); 20 samples on both fail their flat-line check: no sensor left, FAILED
    at 219, never a silent wrong choice."""
    y = moving(rng, 2, 300)
    y[:, 200:, :2] = 0.0
    mon = SensorMonitor()
    out = run(mon, y)
    assert (out[-1].isolated_at[:, 2] <= 201).all()
    assert out[-1].isolated_at[:, :2].tolist() == [[219, 219]] * 2
    assert mon.failed_at.tolist() == [219, 219]
    assert (out[218].status == SensorStatus.ONE_ISOLATED).all()
    assert (out[219].status == SensorStatus.FAILED).all() and not out[219].valid.any()


def test_reset_restarts_the_in_lane_runs(rng: np.random.Generator) -> None:
    """A reading flat from sample 20 in both runs; run 0 reset at 30 (after 11 flat samples):
    its run starts again, so it is isolated 20 samples after the reset, run 1 at 39."""
    y = moving(rng, 2, 80)
    y[:, 20:, 1] = y[:, 20:21, 1]
    mon = SensorMonitor(SensorMonitorConfig(**IN_LANE_ONLY))
    run(mon, y[:, :31])
    mon.reset(np.array([True, False]))
    out = run(mon, y[:, 31:])
    assert out[-1].isolated_at[:, 1].tolist() == [31 + 19, 39]


def test_every_sensor_at_the_rail_is_delta_beyond_their_range_not_a_fault(
    rng: np.random.Generator,
) -> None:
    """Run 0: all three at the rail for 200 samples (Delta beyond the sensors' range: the
    start-up transient, a manoeuvre with passive isolation): not counted, nothing isolated.
    Run 1: two at the rail from sample 50, the third within range: both isolated at exactly
    50 + range_samples - 1, the third used alone. Run 2: the third is stuck within range from
    40 and fails its flat-line check at 59; from then on it no longer counts as the one within
    range, so the two at the rail since 50 (10 samples counted) are not isolated."""
    rail = float(Quantizer(12, 5e-3).decode(4095))
    y = moving(rng, 3, 300)
    y[0, 50:250, :] = rail
    y[1:, 50:, :2] = rail
    y[2, 40:, 2] = y[2, 40, 2]
    c = SensorMonitorConfig(**IN_LANE_ONLY)
    out = run(SensorMonitor(c), y)
    last, k = out[-1], 50 + c.range_samples - 1
    assert not last.isolated[0].any() and (last.status[0] == SensorStatus.ALL_GOOD)
    assert (
        last.isolated_at[1].tolist() == [k, k, -1] and last.fault_onset[1, :2].tolist() == [50] * 2
    )
    assert last.isolated_by_check[1].tolist() == [True, True, False]
    assert not out[k - 1].isolated[1].any()
    assert out[k].status[1] == SensorStatus.SIMPLEX and out[k].selected[1] == y[1, k, 2]
    assert last.isolated_at[2].tolist() == [-1, -1, 59]
    assert last.status[2] == SensorStatus.ONE_ISOLATED
