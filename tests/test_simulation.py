"""``Simulation``: the system advanced frame by frame, with the caller's own recorders."""

from __future__ import annotations

import numpy as np
import pytest

from faults import Fault
from triplex.errors import ConfigError
from triplex.loop.closed_loop import measurement_filter_response
from triplex.system import Simulation, SimulationError, reference_system, simulate
from triplex.system.recorders import Frame

FAULTS = [Fault("sensor", 2, "bias", at=0.02, size=5e-5)]


class _Count:
    def __init__(self) -> None:
        self.frames: list[int] = []
        self.isolated_seen: list[bool] = []

    def record(self, frame: Frame) -> None:
        self.frames.append(frame.k)
        self.isolated_seen.append(bool(frame.channels.sensor_isolated[0, :, 1].all()))


def test_stepping_gives_the_numbers_of_simulate_and_feeds_own_recorders() -> None:
    counter = _Count()
    with Simulation(
        reference_system(), FAULTS, duration=0.05, seeds=[4, 5], traces=True, recorders=[counter]
    ) as sim:
        first = sim.step()
        assert (sim.k, sim.t, first.k) == (1, sim.dt, 0)
        sim.run()
        assert sim.done
        stepped = sim.result()
    # Each run of the stepped batch is the run of its seed alone.
    for i, seed in enumerate((4, 5)):
        alone = simulate(reference_system(), FAULTS, duration=0.05, seeds=[seed], traces=True)
        for k, v in alone.metrics.items():
            assert np.array_equal(v[0], stepped.metrics[k][i], equal_nan=True), k
        for k, v in alone.traces.items():
            shared = k in ("t", "f_d")  # the same for every run
            mine = stepped.traces[k] if shared else stepped.traces[k][i]
            assert np.array_equal(v if shared else v[0], mine), k
    assert counter.frames == list(range(100))
    # Every channel's own monitor isolates sensor 2 in the frame the metrics give, and it
    # latches.
    k_iso = round(stepped.metrics["sensor.2.isolated_at"][0] / sim.dt)
    assert 40 <= k_iso <= 45
    assert counter.isolated_seen.index(True) == k_iso and all(counter.isolated_seen[k_iso:])


def test_a_simulation_refuses_what_it_cannot_do() -> None:
    sim = Simulation(reference_system(), duration=0.001, seeds=[1])
    with pytest.raises(SimulationError, match="2 of 2 frames are still to run"):
        sim.result()
    sim.run()
    with pytest.raises(SimulationError, match="all 2 frames have been run"):
        sim.step()
    sim.result()
    with pytest.raises(SimulationError, match="closed"):
        sim.step()
    with pytest.raises(ConfigError, match=r"recorders\[0\]: expected an object with record"):
        Simulation(reference_system(), duration=0.01, recorders=[object()])  # type: ignore[list-item]


def test_a_fault_in_the_first_frames_gives_no_before_window_and_no_error() -> None:
    # The 0.25 s before an onset at 10 ms holds 20 samples (less than two periods): NaN, not a
    # singular fit.
    r = simulate(reference_system(), [Fault("sensor", 2, "bias", at=0.01, size=5e-5)], 0.5)
    m = r.run(0)
    assert np.isnan(m["sensor.2.bias.isolation_db_before"])
    assert np.isfinite(m["sensor.2.bias.isolation_db_after"])
    assert m["sensor.2.isolated_at"] == pytest.approx(0.01, abs=5e-3)


def test_traces_are_kept_only_for_the_runs_that_ask_for_them() -> None:
    system = reference_system()
    seeds = [4, 5, 6, 7]
    every = simulate(system, [], duration=0.02, seeds=seeds, traces=True)
    some = simulate(system, [], duration=0.02, seeds=seeds, traces=[3, 1])
    assert every.trace_runs == (0, 1, 2, 3) and some.trace_runs == (3, 1)
    for k, v in some.traces.items():
        want = every.traces[k] if k == "t" or k == "f_d" else every.traces[k][[3, 1]]
        assert v.shape == want.shape and np.array_equal(v, want), k
    assert simulate(system, [], duration=0.02, seeds=seeds).traces == {}


@pytest.mark.parametrize(
    ("traces", "match"),
    [
        ([0, 4], r"traces\[1\]: expected a run index in 0..3, got 4"),
        ([1, 1], "each run index at most once"),
        ([0.5], r"traces\[0\]: expected a run index \(an integer\)"),
        ("all", "traces: expected True, False or a list of run indices 0..3"),
    ],
)
def test_bad_trace_runs_are_refused(traces: object, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        simulate(reference_system(), [], duration=0.02, seeds=[1, 2, 3, 4], traces=traces)  # type: ignore[arg-type]


def test_traces_hold_the_sensor_readings_and_the_monitor_statistics_behind_an_isolation() -> None:
    """What an engineer replays a run for: sensor 2's reading jumps by its 1 mm bias at the
    onset sample (before: the three readings agree to the noise), and channel 1's monitor's
    statistics of the two pairs with sensor 2 cross their threshold (>= 1) at that sample,
    when sensor 2 is isolated; the pair without it never does."""
    system = reference_system()
    dt = 1.0 / system.loop.controller.rate_hz
    onset = 40
    fault = Fault("sensor", 2, "bias", at=onset * dt, size=1e-3)
    res = simulate(system, [fault], duration=0.05, seeds=[7], traces=True)
    s, stat = res.traces["sensors"][0], res.traces["pair_statistic"][0]
    assert s.shape == (100, 3) and stat.shape == (100, 3, 3)
    jump = s[:, 1] - 0.5 * (s[:, 0] + s[:, 2])
    assert np.all(np.abs(jump[:onset]) < 1e-4)
    assert np.all(np.abs(jump[onset:] - 1e-3) < 1e-4)
    first = int(np.argmax(stat[:, 0, 0] >= 1.0))
    assert first == onset and bool(np.all(stat[:onset, 0] < 1.0))
    assert float(res.metrics["sensor.2.isolated_at"][0]) == onset * dt
    assert bool(np.all(stat[:, 0, 2] < 1.0))  # pair (3, 1): both healthy


def test_isolation_recovered_is_the_fit_one_second_after_the_last_isolation() -> None:
    """``isolation_db_recovered``: the isolation over whole periods of ``[t2 + 0.75, t2 + 1.0]``
    s, ``t2`` the last isolation; defined while ``t2 + 1.0`` is at most the run's end (a 1.25 s
    run, 2500 frames: an isolation at frame 500 fits, one at 501 does not), NaN without any."""
    system = reference_system()
    dt = 1.0 / system.loop.controller.rate_hz
    # a hardover is shut down by the in-lane current check after its own confirmation samples
    k = system.servo.current_confirmation_steps
    onsets = np.array([(500 - k) * dt, (501 - k) * dt, (502 - k) * dt, np.inf])
    fault = Fault("actuator", 1, "hardover", at=onsets, polarity=1.0)
    r = simulate(system, [fault], duration=1.25, seeds=[0, 1, 2, 3], traces=[0])
    m = r.metrics
    frames = m["actuator.1.isolated_at"] / dt
    assert np.array_equal(np.round(frames[:3]), [499, 500, 501]) and np.isnan(frames[3])
    rec = m["isolation_db_recovered"]
    assert np.isfinite(rec[:2]).all() and np.isnan(rec[2:]).all(), rec
    # run 0 by hand: a least-squares fit (quadratic trend, cosine, sine) of the filtered force
    t, y = r.traces["t"], r.traces["f_t_filtered"][0]
    w = system.loop.controller.omega_b
    period = 2 * np.pi / w
    t0 = 499 * dt + 0.75
    sel = (t >= t0) & (t < t0 + np.floor(0.25 / period) * period)
    ts = t[sel] - t0
    basis = np.stack([np.ones_like(ts), ts, ts * ts, np.cos(w * t[sel]), np.sin(w * t[sel])], 1)
    coef = np.linalg.lstsq(basis, y[sel], rcond=None)[0]
    gain = abs(measurement_filter_response(system.loop, np.array([w]))[0])
    want = 20 * np.log10(1000.0 / (np.hypot(coef[3], coef[4]) / gain))
    assert rec[0] == pytest.approx(want, abs=1e-6), (rec[0], want)


def test_each_run_its_own_disturbance_gives_the_bits_of_each_run_alone() -> None:
    from triplex.loop.closed_loop import Harmonic, Manoeuvre

    dists = [
        [Harmonic(600.0, 136.3986)],
        [Harmonic(1500.0, 135.72), Harmonic(200.0, 271.44), Manoeuvre(2.0, 0.3, 0.2)],
        [Harmonic(600.0, 136.3986)],  # the same as the first: one table for both
    ]
    faults = [Fault("actuator", 2, "hardover", at=0.3, polarity=1)]
    system = reference_system()
    batch = simulate(system, faults, 0.45, seeds=[5, 6, 7], disturbances=dists, traces=[1])
    for i, d in enumerate(dists):
        alone = simulate(system, faults, 0.45, seeds=[5 + i], disturbance=d, traces=i == 1)
        for k, v in alone.metrics.items():
            assert np.array_equal(v, batch.metrics[k][i : i + 1], equal_nan=True), (i, k)
        if i == 1:
            assert np.array_equal(alone.traces["f_d"], batch.traces["f_d"][0])
            assert np.array_equal(alone.traces["f_t"], batch.traces["f_t"])
    assert batch.metrics["isolation_db"][0] != batch.metrics["isolation_db"][1]


@pytest.mark.parametrize(
    ("kw", "error", "match"),
    [
        (
            {"disturbances": [None, None], "disturbance": None, "seeds": [1]},
            "ScenarioError",
            r"disturbances: expected one per run \(1\), got 2",
        ),
        (
            {"disturbances": [None], "disturbance": [], "seeds": [1]},
            "ConfigError",
            "disturbances: give disturbance",
        ),
        ({"disturbances": ["x"], "seeds": [1]}, "ScenarioError", r"^disturbances\[0\]: "),
    ],
)
def test_bad_per_run_disturbances_are_refused_by_name(
    kw: dict[str, object], error: str, match: str
) -> None:
    import triplex.errors as errors

    with pytest.raises(getattr(errors, error), match=match):
        simulate(reference_system(), [], 0.01, **kw)  # type: ignore[arg-type]
