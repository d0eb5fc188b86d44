"""The fault-handling gaps that the claims search found, each closed and tested for its class
(not for one seed): many runs in one batch, kinds, sizes, channels and onsets drawn at random."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import triplex
from triplex import Fault
from triplex.sensors.monitor import SensorMonitorConfig

# Each kind's size, log-uniform from far below to above its minimum detectable size
# (scenarios/min-detectable.yaml: bias 5e-6 m, noise 1e-5 m, drift 1e-4 m/s).
NEAR = {"bias": ("size", 5e-7, 2e-5), "noise": ("std", 1e-6, 3e-5), "drift": ("rate", 2e-5, 1e-3)}


def _single_sensor_faults(rng: np.random.Generator, n: int) -> tuple[list[Fault], np.ndarray]:
    """One sensor fault per run (a random kind of NEAR, channel, size, sign and onset), as one
    list of faults over the batch: a fault's onset is inf in the runs it is not in."""
    kinds = list(NEAR)
    which = rng.integers(0, len(kinds), n)
    channel = rng.integers(1, 4, n)
    onset = rng.uniform(0.5, 0.9, n)
    faults = []
    for i, kind in enumerate(kinds):
        param, lo, hi = NEAR[kind]
        size = np.exp(rng.uniform(math.log(lo), math.log(hi), n))
        if kind != "noise":
            size *= rng.choice([-1.0, 1.0], n)
        for c in (1, 2, 3):
            at = np.where((which == i) & (channel == c), onset, np.inf)
            faults.append(Fault("sensor", c, kind, at=at, **{param: size}))
    return faults, channel


# Batch sizes of the Monte Carlo tests here: a small batch by default, the full one with -m slow
# (the suite's time is mostly per frame and per run at these sizes).
def _sizes(small: int, full: int) -> list[object]:
    return [small, pytest.param(full, marks=pytest.mark.slow)]


@pytest.mark.parametrize("n", _sizes(24, 96))
def test_a_near_threshold_single_sensor_fault_never_costs_active_isolation(n: int) -> None:
    """While two sensors agree and the third is suspect (one pair alone alarming), the mid
    value is used: no fail-passive, no healthy sensor isolated, active isolation kept."""
    rng = np.random.default_rng(20261215)
    faults, channel = _single_sensor_faults(rng, n)
    res = triplex.simulate(triplex.reference_system(), faults, duration=1.5, seeds=range(n))
    m = res.metrics
    assert np.isnan(m["system.failsafe_at"]).all(), np.flatnonzero(
        ~np.isnan(m["system.failsafe_at"])
    )
    for c in (1, 2, 3):
        assert not (m[f"sensor.{c}.isolated"][channel != c] == 1).any()
    assert np.all(m["sensor.failed_at"] != m["sensor.failed_at"])  # NaN: plane 1 never failed
    assert m["isolation_db"].min() > 60.0, m["isolation_db"].min()


def _two_of_three(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per run: the first faulty channel, the second, and the healthy one (1-based)."""
    perm = np.array([rng.permutation(3) + 1 for _ in range(n)])
    return perm[:, 0], perm[:, 1], perm[:, 2]


@pytest.mark.parametrize("n", _sizes(12, 48))
def test_two_processor_omissions_never_isolate_the_one_still_sending(n: int) -> None:
    """Omissions announce themselves: two processors that stop sending 0 to 50 ms apart are
    isolated as omitted, and the third runs alone (SIMPLEX), keeping active isolation."""
    rng = np.random.default_rng(7)
    first, second, healthy = _two_of_three(rng, n)
    t1 = rng.uniform(0.5, 0.9, n)
    t2 = t1 + rng.choice([0.0, 0.0005, 0.003], n, p=[0.25, 0.25, 0.5]) * (rng.random(n) < 0.5)
    t2 = np.where(rng.random(n) < 0.3, t1 + rng.uniform(0.0, 0.05, n), t2)
    faults = []
    for c in (1, 2, 3):
        at = np.where(first == c, t1, np.where(second == c, t2, np.inf))
        faults.append(Fault("controller", c, "omission", at=at))
    m = triplex.simulate(triplex.reference_system(), faults, duration=1.5, seeds=range(n)).metrics
    for c in (1, 2, 3):
        iso = m[f"controller.{c}.isolated"]
        assert (iso[healthy == c] == 0).all()
        assert (iso[healthy != c] == 1).all()
    assert (m["controller.status"] == triplex.VoterStatus.SIMPLEX).all()
    assert np.isnan(m["system.failsafe_at"]).all()
    assert m["isolation_db"].min() > 60.0, m["isolation_db"].min()


@pytest.mark.parametrize("n", _sizes(12, 48))
def test_with_two_processors_left_a_second_fault_blames_neither_and_is_not_silent(n: int) -> None:
    """A second processor fault (offsets of 60-400 LSB, beyond the 24 LSB threshold, 0 to
    500 ms after the first, never the same word as the first): the healthy processor is never
    isolated; the faulty ones are both isolated or the plane says FAILED (holding the last
    vouched gains)."""
    rng = np.random.default_rng(11)
    first, second, healthy = _two_of_three(rng, n)
    t1 = rng.uniform(0.5, 0.7, n)
    t2 = t1 + np.where(rng.random(n) < 0.25, 0.0, rng.uniform(0.0, 0.5, n))
    size1 = rng.choice([-1, 1], n) * rng.integers(60, 400, n)
    size2 = rng.choice([-1, 1], n) * rng.integers(60, 400, n)
    # never (nearly) the same word at the same time: two faults that agree within the voter's
    # threshold outvote the healthy processor by comparison alone (the identical-simultaneous
    # class, a limit of comparison that these tests do not claim)
    same = (t2 == t1) & (np.abs(size2 - size1) <= 2 * 24)
    size2 = np.where(same, -size2, size2)
    faults = []
    for c in (1, 2, 3):
        at1 = np.where(first == c, t1, np.inf)
        at2 = np.where(second == c, t2, np.inf)
        faults.append(Fault("controller", c, "offset", at=at1, size=size1))
        faults.append(Fault("controller", c, "offset", at=at2, size=size2))
    m = triplex.simulate(triplex.reference_system(), faults, duration=1.5, seeds=range(n)).metrics
    status = m["controller.status"]
    for c in (1, 2, 3):
        assert (m[f"controller.{c}.isolated"][healthy == c] == 0).all()
    both = np.ones(n, dtype=bool)
    for c in (1, 2, 3):
        both &= (m[f"controller.{c}.isolated"] == 1) | (healthy == c)
    failed = status == triplex.VoterStatus.FAILED
    assert (both | failed).all()
    assert np.isfinite(m["controller.failed_at"][failed]).all()


@pytest.mark.slow
def test_isolation_is_measured_at_the_rotor_speed_actually_flown() -> None:
    """A rotor 0.3-0.5 % off its nominal speed excites at its own frequency: isolation_db is
    measured there (it was NaN: nothing at exactly omega_b). Slow and fast, 0.3 and 0.5 % off
    (one 2 s simulation each)."""
    nominal = triplex.simulate(triplex.reference_system(), [], duration=2.0, seeds=[1, 2])
    for off in (0.997, 1.005):
        dist = [triplex.Harmonic(1000.0, 135.72 * off)]
        r = triplex.simulate(triplex.reference_system(), [], 2.0, [1, 2], disturbance=dist)
        db = r.metrics["isolation_db"]
        assert np.isfinite(db).all() and db.min() > 85.0, (off, db)
    assert nominal.metrics["isolation_db"].min() > 85.0


def test_the_isolation_fit_removes_a_ramp_and_a_curvature_in_the_window() -> None:
    """A load ramped through the window (and its curvature) no longer leaks into the harmonic:
    the fitted amplitude of a 1 N (and a 1 mN) harmonic under a 900 N ramp is exact to 1e-6."""
    from triplex.system.recorders import _windowed_fit

    w = 135.72
    t = np.arange(4000) * 5e-4
    ramp = 900.0 * np.clip((t - 1.2) / 1.0, 0, 1) + 50.0 * (t - 1.0) ** 2
    y = np.stack([1.0 * np.cos(w * t + 0.3) + ramp, 1e-3 * np.sin(w * t) + ramp])
    t0, t1 = np.full(2, 1.5), np.full(2, 1.5 + 60 * 2 * np.pi / w)
    amp = _windowed_fit(y, t, w, t0, t1)
    assert amp == pytest.approx([1.0, 1e-3], rel=1e-6)
    # the same harmonic and a trend the window does not see whole: the old offset-only fit
    # was off by the ramp's projection on the sine (tens of dB at 1e-3)
    basis_old = np.stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    m = (t >= t0[1]) & (t < t1[1])
    c = np.linalg.lstsq(basis_old[:, m].T, y[1, m], rcond=None)[0]
    assert np.hypot(c[1], c[2]) > 10 * 1e-3


def test_two_open_coils_in_quick_succession_never_shut_the_good_lane_down() -> None:
    """Two latent open coils 0 to 50 ms apart: each lane checks its coil current against its own
    demand, and while a lane fails that check the flows are compared with the model of a
    healthy lane, not their mid value (which two open coils make zero): the good lane stays."""
    rng = np.random.default_rng(5)
    n = 36
    first, second, healthy = _two_of_three(rng, n)
    t1 = rng.uniform(0.6, 0.9, n)
    t2 = t1 + np.where(rng.random(n) < 0.25, 0.0, rng.uniform(0.0, 0.05, n))
    faults = [
        Fault(
            "actuator",
            c,
            "open_coil",
            at=np.where(first == c, t1, np.where(second == c, t2, np.inf)),
        )
        for c in (1, 2, 3)
    ]
    m = triplex.simulate(triplex.reference_system(), faults, duration=1.5, seeds=range(n)).metrics
    shut = np.zeros(n, dtype=int)
    for c in (1, 2, 3):
        assert (m[f"actuator.{c}.isolated"][healthy == c] == 0).all(), c
        shut += (m[f"actuator.{c}.isolated"] == 1) & (healthy != c)
    # both are shut down (the good lane carrying alone makes the model's flow large, and the
    # starved lanes miscompare against it), and the status says two lanes are down
    assert (shut == 2).all(), shut
    assert (m["actuator.status"] == triplex.ServoStatus.TWO_LANES_DOWN).all()


@pytest.mark.parametrize("amplitude", [200.0, 408.0])
def test_a_loss_of_command_at_a_small_demand_is_shut_down_with_a_processor_fault_too(
    amplitude: float,
) -> None:
    """A loss of command announces itself in its own lane (the command wrap-around), at the
    smallest disturbance users fly (200 N: a command of about 37 N, whose flows alone stay under
    the lane monitor's threshold) and with a processor fault in another plane 0-100 ms away:
    the lane is flagged and shut down within the declared 20 ms, no other lane is, and active
    isolation is kept (the class of
    ``scenarios/counterexample-faults-in-different-planes.yaml``, 24.5 dB before the fix)."""
    rng = np.random.default_rng(int(amplitude))
    n = 32
    lane = rng.integers(1, 4, n)
    at = rng.uniform(0.5, 0.9, n)
    proc = rng.integers(1, 4, n)
    p_at = np.where(rng.random(n) < 0.75, at + rng.uniform(-0.1, 0.1, n), np.inf)
    size = rng.choice([-1, 1], n) * rng.integers(60, 400, n)
    faults = [
        Fault("actuator", c, "loss_of_command", at=np.where(lane == c, at, np.inf))
        for c in (1, 2, 3)
    ]
    faults += [
        Fault("controller", c, "offset", at=np.where(proc == c, p_at, np.inf), size=size)
        for c in (1, 2, 3)
    ]
    dist = triplex.Disturbance(harmonics=(triplex.Harmonic(amplitude, 135.72),))
    res = triplex.simulate(
        triplex.reference_system(), faults, duration=1.5, seeds=range(n), disturbance=dist
    )
    m = res.metrics
    for c in (1, 2, 3):
        mine = lane == c
        assert (m[f"actuator.{c}.isolated"][mine] == 1).all(), c
        assert (m[f"actuator.{c}.isolated"][~mine] == 0).all(), c
        assert (m[f"actuator.{c}.isolated_at"][mine] - at[mine] <= 0.02).all(), c
    assert (m["actuator.status"] == triplex.ServoStatus.ONE_LANE_DOWN).all()
    assert np.isnan(m["system.failsafe_at"]).all()
    assert m["isolation_db"].min() > 40.0, m["isolation_db"].min()


# Plane 1's in-lane checks (range, flat line): one batch, three classes of runs.
N_SINGLE, N_SECOND = 12, 6


@pytest.fixture(scope="module", params=_sizes(16, 48))
def inlane(request: pytest.FixtureRequest) -> dict[str, np.ndarray]:
    """One batch: ``n_pair`` runs (16 by default, 48 with ``-m slow``) with two sensors failing
    identically (zero or stuck, the same kind), at the same sample in half of them and 1 frame
    to 50 ms apart in the others; ``N_SINGLE`` runs with one zero, stuck or +6 mm (beyond the
    ADC's rail) sensor; ``N_SECOND`` runs with a 10-sigma bias, isolated by comparison, then a
    zero-output sensor 150 ms later. Channels and onsets at random. Returns the metrics and
    each run's truth."""
    n_pair = request.param
    rng = np.random.default_rng(2027)
    n = n_pair + N_SINGLE + N_SECOND
    pair, single, second = (
        np.arange(n) < n_pair,
        (np.arange(n) >= n_pair) & (np.arange(n) < n_pair + N_SINGLE),
        np.arange(n) >= n_pair + N_SINGLE,
    )
    first, other, healthy = _two_of_three(rng, n)
    kind = np.where(rng.random(n) < 0.5, "zero", "stuck")
    kind[single] = np.resize(["zero", "stuck", "range"], N_SINGLE)
    # onsets on the frame grid (k * dt, as the simulation's clock): the gap in frames is exact
    k1 = rng.integers(800, 1200, n)
    same = pair & (np.arange(n) % 2 == 0)
    gap = np.where(rng.random(n) < 0.3, rng.integers(1, 3, n), rng.integers(3, 101, n))
    gap = np.where(same, 0, gap)  # 0 (the same frame), 1 or 2 frames, 1.5-50 ms
    t1, t2 = k1 * 5e-4, (k1 + gap) * 5e-4
    t1[second], t2[second] = 0.4, 0.55
    faults = []
    for c in (1, 2, 3):
        for k in ("zero", "stuck"):
            at = np.where((first == c) & (kind == k) & ~second, t1, np.inf)
            at = np.where((other == c) & (kind == k) & pair, t2, at)
            at = np.where((other == c) & second & (k == "zero"), t2, at)
            faults.append(Fault("sensor", c, k, at=at))
        faults.append(Fault("sensor", c, "bias", at=np.where(
            (first == c) & (kind == "range") & single, t1, np.inf), size=6e-3))  # fmt: skip
        faults.append(Fault("sensor", c, "bias", at=np.where(
            (first == c) & second, t1, np.inf), size=5e-5))  # fmt: skip
    # 1.5 s: the isolation is measured over the last 0.5 s, from 0.45 s after the second fault
    # (the gains take that long to settle after it: 59 dB over 0.7-1.2 s, 87-93 dB over 1.1-1.6)
    m = triplex.simulate(triplex.reference_system(), faults, duration=1.5, seeds=range(n)).metrics
    iso = np.stack([m[f"sensor.{c}.isolated"] == 1 for c in (1, 2, 3)], axis=1)
    return {
        "iso": iso, "status": m["sensor.status"], "failed_at": m["sensor.failed_at"],
        "failsafe_at": m["system.failsafe_at"], "db": m["isolation_db"], "pair": pair,
        "single": single, "second": second, "same": same, "first": first, "other": other,
        "healthy": healthy, "gap": gap, "n_pair": n_pair,
    }  # fmt: skip


def _column(c: np.ndarray) -> np.ndarray:
    """One-hot ``(B, 3)`` of the 1-based channels ``c``."""
    return np.asarray(c[:, None] == np.arange(1, 4), dtype=bool)


def test_two_sensors_failing_identically_are_never_outvoting_silently(
    inlane: dict[str, np.ndarray],
) -> None:
    """Two sensors that fail identically (zero or stuck) outvote the healthy one by comparison
    alone. With the in-lane checks every run ends with both faulty sensors isolated, and:

    - at the same sample: the two agreeing faulty sensors single out the healthy one at once
      (eq. 11: both its pairs alarm); within a few samples both alarm against the analytical
      sensor with jumps at that isolation while the outvoted one is quiet: comparison was
      outvoted, it is re-admitted and the two isolated (``_revise``), ``SIMPLEX`` on it;
    - 0-50 ms apart (a frame or more): ``SIMPLEX`` on the healthy sensor: the first is isolated
      by comparison at its onset; when the second goes flat the remaining pair disagrees, the
      monitor waits for the flat-line check instead of declaring FAILED, and it isolates the
      second: the healthy one carries alone, active isolation kept.

    So in every one of the ``n_pair`` runs: exactly the two faulty ones isolated, SIMPLEX, never
    fail-passive (before the outvoted sensor was re-admitted on alarms, some same-sample runs
    were FAILED:
    ``scenarios/limit-sensor-zero-zero-same-sample.yaml``).
    """
    d = inlane
    p = d["pair"]
    faulty = _column(d["first"]) | _column(d["other"])
    simplex = d["status"] == triplex.SensorStatus.SIMPLEX
    assert p.sum() == d["n_pair"] and (p & d["same"]).sum() == d["n_pair"] // 2
    assert simplex[p].all()
    assert (d["iso"][p] == faulty[p]).all()  # exactly the faulty two
    assert np.isnan(d["failsafe_at"][p]).all() and np.isnan(d["failed_at"][p]).all()
    assert (d["gap"][p & ~d["same"]] == 1).any()  # one frame apart is enough


def test_a_single_zero_stuck_or_out_of_range_sensor_is_isolated_alone(
    inlane: dict[str, np.ndarray],
) -> None:
    """One zero-output, stuck or +6 mm sensor (past the ADC's rail), two healthy ones: exactly
    that sensor is isolated, the two others carry on (ONE_ISOLATED, no fail-passive)."""
    d = inlane
    s = d["single"]
    assert (d["iso"][s] == _column(d["first"])[s]).all()
    assert (d["status"][s] == triplex.SensorStatus.ONE_ISOLATED).all()
    assert np.isnan(d["failsafe_at"][s]).all() and np.isnan(d["failed_at"][s]).all()


def test_a_second_zero_sensor_after_one_isolated_by_comparison_leaves_simplex(
    inlane: dict[str, np.ndarray],
) -> None:
    """A 10-sigma bias isolated by comparison, then a zero-output sensor 150 ms later: the
    remaining pair disagrees (comparison cannot say which); the zero one fails its flat-line
    check and is isolated, the healthy one is used alone (SIMPLEX), and active isolation is
    kept: no fail-passive, more than 60 dB."""
    d = inlane
    s = d["second"]
    assert (d["iso"][s] == (_column(d["first"]) | _column(d["other"]))[s]).all()
    assert (d["status"][s] == triplex.SensorStatus.SIMPLEX).all()
    assert np.isnan(d["failsafe_at"][s]).all() and np.isnan(d["failed_at"][s]).all()
    assert d["db"][s].min() > 60.0, d["db"][s]


@pytest.mark.parametrize("n", _sizes(8, 24))
def test_two_gain_words_stuck_at_once_are_withheld_and_the_third_runs_alone(n: int) -> None:
    """Two processors whose gain words stick at the same frame (random pair, onsets 0.35-0.7 s
    while the identification still moves the gains): by comparison alone their two equal
    words outvote the healthy processor, which the node isolates (every run here; in the
    24-run batch the isolation fell to 35-63 dB). Each processor reads back what it sent: at the
    identifier's next update both see their word stuck while their intended one moves and
    withhold their gain frames; the node isolates both by omission and the healthy one runs
    alone (SIMPLEX), active isolation kept."""
    rng = np.random.default_rng(13)
    first, second, healthy = _two_of_three(rng, n)
    at = rng.integers(700, 1400, n) * 5e-4  # on the frame grid
    faults = [
        Fault("controller", c, "stuck", at=np.where((first == c) | (second == c), at, np.inf))
        for c in (1, 2, 3)
    ]
    ok = triplex.reference_system()
    off = dataclasses.replace(ok, stuck_frames=0, wrap_frames=0)  # the node's comparison alone
    for system, inlane_check in ((ok, True), (off, False)):
        m = triplex.simulate(system, faults, duration=1.5, seeds=range(n)).metrics
        iso = np.stack([m[f"controller.{c}.isolated"] == 1 for c in (1, 2, 3)], axis=1)
        if not inlane_check:
            assert iso[np.arange(n), healthy - 1].all()  # the gap: the healthy one goes
            continue
        assert (iso == ~_column(healthy)).all()
        assert (m["controller.status"] == triplex.VoterStatus.SIMPLEX).all()
        assert np.isnan(m["system.failsafe_at"]).all()
        assert m["isolation_db"].min() > 60.0, m["isolation_db"].min()


@pytest.mark.slow  # about 20 s; the sensor matrix's zero cells measure the same pairs
def test_a_zero_and_a_reading_that_agrees_with_it_never_leave_a_faulty_sensor_in_use() -> None:
    """Sensor A reads zero and sensor B, at the same sample, reads what A does (a bias of
    exactly -Delta at that instant): comparison sees A and B agree and outvotes the healthy
    sensor (what the claims search found: a zero and a 0.4 mm intermittent at the same sample).

    Without the analytical check that verdict cannot stand once A fails its flat-line check
    (it counted on A): plane 1 declares FAILED (explicit) instead of running SIMPLEX on B,
    still faulty. With it (the default), A and B alarm against the model with jumps at that
    isolation while the healthy one is quiet: it is re-admitted and the two isolated, SIMPLEX
    on the healthy sensor, in every run."""
    rng = np.random.default_rng(31)
    n = 24
    a, b, healthy = _two_of_three(rng, n)
    t = np.round(rng.uniform(0.6, 1.2, n) / 5e-4) * 5e-4
    free = triplex.simulate(triplex.reference_system(), [], 1.5, range(n), traces=True)
    k = np.round(t / 5e-4).astype(int)
    delta_at = free.traces["delta"][np.arange(n), k]
    faults = []
    for c in (1, 2, 3):
        faults.append(Fault("sensor", c, "zero", at=np.where(a == c, t, np.inf)))
        faults.append(Fault("sensor", c, "bias", at=np.where(b == c, t, np.inf), size=-delta_at))
    off = dataclasses.replace(
        triplex.reference_system(), monitor=SensorMonitorConfig(analytical=False)
    )
    idx = np.arange(n)
    for system, with_model in ((off, False), (triplex.reference_system(), True)):
        m = triplex.simulate(system, faults, 1.5, range(n)).metrics
        status = m["sensor.status"]
        h_iso = np.array([m[f"sensor.{healthy[i]}.isolated"][i] for i in idx])
        b_iso = np.array([m[f"sensor.{b[i]}.isolated"][i] for i in idx])
        a_iso = np.array([m[f"sensor.{a[i]}.isolated"][i] for i in idx])
        if not with_model:
            outvoted = h_iso == 1
            assert outvoted.sum() >= n // 2, outvoted.sum()  # the class happens
            wrong = outvoted & (b_iso == 0) & (status != triplex.SensorStatus.FAILED)
            assert not wrong.any(), np.flatnonzero(wrong)
            assert np.isfinite(m["sensor.failed_at"][outvoted & (b_iso == 0)]).all()
        else:
            assert (h_iso == 0).all() and (a_iso == 1).all() and (b_iso == 1).all()
            assert (status == triplex.SensorStatus.SIMPLEX).all()
            assert np.isnan(m["system.failsafe_at"]).all()
