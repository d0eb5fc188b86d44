"""The triplex system: the three planes inside the loop, faults injected where they belong.

Most tests run one batch holding many cases: every run of a batch can have its own fault (a
fault whose ``at`` is ``inf`` in a run never happens there), so the whole fault table costs one
simulation.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from faults import (
    REFERENCE_SIZES,
    Fault,
    FaultError,
    FaultInjector,
    reference_fault,
    reference_onset,
)
from triplex.actuators.servovalve import ServoStatus
from triplex.errors import ConfigError, ScenarioError
from triplex.loop.closed_loop import Harmonic, Manoeuvre, identification_config
from triplex.processors.voting import VoterStatus
from triplex.sensors.monitor import SensorMonitorConfig, SensorStatus
from triplex.system import GainCodec, SimulationResult, reference_system, simulate
from triplex.system.channel import Channel
from triplex.system.config import servo_response
from triplex.system.words import OMITTED

PLANES = ("sensor", "controller", "actuator")

# Every kind the issue names (and open_coil), with the reference sizes of faults.catalogue.
KINDS = REFERENCE_SIZES
# Onsets from faults.catalogue.reference_onset: 1.0 s, except a stuck gain word at 0.35 s (it
# only shows once the true gain moves away from it, i.e. while the identification converges).
ONSET = reference_onset("sensor", "bias")
DURATION = 2.5
N_FAULT_FREE = 6

# Detection delay bounds (s) per plane, and isolation bounds after detection.
DETECT_WITHIN = {"sensor": 5e-3, "controller": 1e-3, "actuator": 25e-3}
CASES = [(p, k, c) for (p, k) in KINDS for c in (1, 2, 3)]


def _onset(plane: str, kind: str) -> float:
    return reference_onset(plane, kind)


@pytest.fixture(scope="module")
def table() -> SimulationResult:
    batch = len(CASES) + N_FAULT_FREE
    faults = []
    for i, (plane, kind, ch) in enumerate(CASES):
        at = np.full(batch, np.inf)
        at[i] = _onset(plane, kind)
        faults.append(reference_fault(plane, ch, kind, at=at))
    return simulate(reference_system(), faults, duration=DURATION, seeds=range(batch))


def _fault_free_median(r: SimulationResult) -> float:
    return float(np.median(r.metrics["isolation_db"][len(CASES) :]))


def test_fault_free_runs_in_the_table_isolate_nothing(table: SimulationResult) -> None:
    m = table.metrics
    for i in range(len(CASES), len(CASES) + N_FAULT_FREE):
        for p in PLANES:
            for c in (1, 2, 3):
                assert m[f"{p}.{c}.isolated"][i] == 0
                assert m[f"{p}.{c}.false_alarms"][i] == 0
    # The reference figure the margins below are stated against.
    assert _fault_free_median(table) > 85.0


@pytest.mark.parametrize(("plane", "kind", "ch"), CASES)
def test_every_fault_kind_in_every_channel(
    table: SimulationResult, plane: str, kind: str, ch: int
) -> None:
    i = CASES.index((plane, kind, ch))
    m = table.run(i)
    at = _onset(plane, kind)
    key = f"{plane}.{ch}"
    # Detected, within the plane's bound.
    # (A stuck word is seen only once the true gain moves away from it: at the identifier's first
    # update after the onset that adapts, on a steady window (89.0 ms after the 0.35 s onset in
    # scenarios/controller-faults.yaml; 42.5 ms before the steady gate); the processor's own
    # check withholds its gain frame then, the node's comparison would flag it then too.)
    bound = 0.1 if kind == "stuck" and plane == "controller" else DETECT_WITHIN[plane]
    assert at <= m[f"{key}.detected_at"] <= at + bound
    # The right channel isolated, and nothing else anywhere.
    assert m[f"{key}.isolated"] == 1
    others = [
        f"{p}.{c}"
        for p in PLANES
        for c in (1, 2, 3)
        if m[f"{p}.{c}.isolated"] and f"{p}.{c}" != key
    ]
    assert others == []
    assert all(m[f"{p}.{c}.false_alarms"] == 0 for p in PLANES for c in (1, 2, 3))
    # Isolation is restored: over the last 0.5 s (1.0-1.5 s after the fault) the figure is
    # within 15 dB of the fault-free median (margin for the 12-bit, noise-like residue: the
    # fault-free runs themselves spread over about 10 dB).
    assert m["isolation_db"] >= _fault_free_median(table) - 15.0
    label = f"{plane}.{ch}.{kind}"
    if at < ONSET:
        return  # onset during the start-up transient: only the final figure above is meaningful
    if plane in ("sensor", "controller"):
        # A masked fault: F_t never sees it, isolation right after is as good as before.
        assert m[f"{label}.peak_force_n"] < 10.0
        assert m[f"{label}.isolation_db_after"] >= _fault_free_median(table) - 15.0
    elif kind == "hardover":
        # Force fight until shut-down (10 ms): bounded by the servovalve's single-failure bound
        # (389 N plus half the fault-free servo error), then the loop's slowest poles ring down.
        assert m[f"{label}.peak_force_n"] < 400.0
        assert m[f"{key}.isolated_at"] - at <= 0.0105
        assert m[f"{label}.isolation_db_after"] >= 45.0
    else:
        assert m[f"{label}.peak_force_n"] < 60.0
        assert m[f"{label}.isolation_db_after"] >= 65.0


@pytest.mark.slow
def test_two_hundred_fault_free_runs_with_a_3g_manoeuvre_isolate_nothing() -> None:
    r = simulate(
        reference_system(),
        [],
        duration=2.0,
        seeds=range(1000, 1200),
        disturbance=[Harmonic(1000.0, 135.72), Manoeuvre(3.0, ramp_time=1.0, start=0.5)],
    )
    m = r.metrics
    for p in PLANES:
        for c in (1, 2, 3):
            assert m[f"{p}.{c}.isolated"].sum() == 0, f"{p}.{c}"
            assert m[f"{p}.{c}.false_alarms"].sum() == 0, f"{p}.{c}"
        assert np.isnan(m[f"{p}.failed_at"]).all()
    assert (m["sensor.status"] == SensorStatus.ALL_GOOD).all()
    assert (m["controller.status"] == VoterStatus.NOMINAL).all()
    assert (m["actuator.status"] == ServoStatus.OPERATIVE).all()


def test_a_batch_gives_exactly_the_numbers_of_single_runs() -> None:
    system = dataclasses.replace(reference_system(), identify_after=0.02)
    rng = np.random.default_rng(64)
    n = 16  # each run alone is a 300-frame simulation: 64 of them took 21 s, for no other class
    faults = [
        Fault("sensor", 1, "bias", at=rng.uniform(0.03, 0.12, n), size=rng.uniform(3e-5, 1e-4, n)),
        Fault("controller", 2, "offset", at=rng.uniform(0.03, 0.12, n), size=150),
        Fault("actuator", 3, "hardover", at=rng.uniform(0.03, 0.12, n), polarity=1),
    ]
    seeds = list(range(500, 500 + n))
    big = simulate(system, faults, duration=0.15, seeds=seeds, traces=True)
    for i in range(n):
        mine = [
            Fault(
                f.plane,
                f.channel,
                f.kind,
                at=f.at[i],
                **{k: v[i] if v.ndim else v for k, v in f.params.items()},
            )
            for f in faults
        ]
        one = simulate(system, mine, duration=0.15, seeds=[seeds[i]], traces=True)
        for k, v in one.metrics.items():
            a, b = big.metrics[k][i], v[0]
            assert a == b or (math.isnan(a) and math.isnan(b)), (i, k, a, b)
        for k in ("f_t", "delta", "u", "commands"):
            assert np.array_equal(big.traces[k][i], one.traces[k][0]), (i, k)


def test_each_run_of_a_batch_has_its_own_fault_time() -> None:
    at = np.array([0.6, 0.8, 1.0, np.inf, 0.7])
    r = simulate(
        reference_system(),
        [Fault("sensor", 2, "bias", at=at, size=5e-5)],
        duration=1.1,
        seeds=range(5),
    )
    det = r.metrics["sensor.2.detected_at"]
    hit = np.isfinite(at)
    assert np.all((det[hit] >= at[hit]) & (det[hit] <= at[hit] + 5e-3))
    assert np.isnan(det[~hit]).all()
    assert r.metrics["sensor.2.isolated"].tolist() == [1.0, 1.0, 1.0, 0.0, 1.0]


@pytest.fixture(scope="module")
def second_faults() -> SimulationResult:
    scenarios = [
        [("sensor", 1, "zero", 1.0, {}), ("sensor", 2, "bias", 1.5, {"size": 5e-5})],
        [
            ("controller", 1, "offset", 1.0, {"size": 200}),
            ("controller", 2, "offset", 1.5, {"size": -300}),
        ],
        [
            ("actuator", 1, "hardover", 1.0, {"polarity": 1}),
            ("actuator", 2, "hardover", 1.5, {"polarity": -1}),
        ],
        [
            ("actuator", 1, "hardover", 1.0, {"polarity": 1}),
            ("actuator", 2, "loss_of_supply", 1.5, {}),
            ("actuator", 3, "hardover", 2.0, {"polarity": 1}),
        ],
    ]
    n = len(scenarios)
    faults = []
    for i, sc in enumerate(scenarios):
        for plane, ch, kind, t, params in sc:
            at = np.full(n, np.inf)
            at[i] = t
            faults.append(Fault(plane, ch, kind, at=at, **params))
    return simulate(reference_system(), faults, duration=3.0, seeds=range(n))


def test_second_sensor_fault_is_located_by_the_analytical_sensor(
    second_faults: SimulationResult,
) -> None:
    # Sensor 1 zero (its flat-line check), then a 50 um bias on sensor 2: comparison alone
    # cannot say which of 2 and 3 is wrong (it was FAILED and fail-passive, 13.6 dB); the
    # analytical sensor locates sensor 2 once its residual's jump is analytical_min_age
    # (40 samples) old, and plane 1 goes SIMPLEX on sensor 3: still operative.
    m = second_faults.run(0)
    assert m["sensor.1.isolated"] == 1 and m["sensor.2.isolated"] == 1
    assert m["sensor.3.isolated"] == 0
    assert SensorStatus(int(m["sensor.status"])) is SensorStatus.SIMPLEX
    assert 1.5 + 40 * 5e-4 <= m["sensor.2.isolated_at"] <= 1.5 + 45 * 5e-4
    assert math.isnan(m["sensor.failed_at"]) and math.isnan(m["system.failsafe_at"])
    assert m["isolation_db"] > 75.0
    assert all(m[f"{p}.{c}.isolated"] == 0 for p in ("controller", "actuator") for c in (1, 2, 3))


def test_second_sensor_fault_without_the_analytical_sensor_fails_passive() -> None:
    # The same second fault with the analytical check off: not locatable, FAILED, fail-passive.
    system = dataclasses.replace(reference_system(), monitor=SensorMonitorConfig(analytical=False))
    r = simulate(
        system,
        [Fault("sensor", 1, "zero", at=0.4), Fault("sensor", 2, "bias", at=0.6, size=5e-5)],
        duration=1.0,
        seeds=[0],
    )
    m = r.run(0)
    assert m["sensor.1.isolated"] == 1 and m["sensor.2.isolated"] == 0
    assert SensorStatus(int(m["sensor.status"])) is SensorStatus.FAILED
    assert 0.6 <= m["sensor.failed_at"] <= 0.605
    assert m["system.failsafe_at"] == m["sensor.failed_at"]


def test_second_processor_fault_is_withheld_and_the_third_runs_alone(
    second_faults: SimulationResult,
) -> None:
    """Two offsets (200 LSB at 1.0 s, -300 LSB at 1.5 s): each processor's wrap-around sees
    its sent words differ from the intended ones at the onset frame and withholds its frame;
    the node isolates each by omission after its persistence (4 frames, 2 ms) and the third
    runs alone (SIMPLEX), the notch kept. (Before the wrap-around the second offset left the
    node FAILED with the last gains held.)"""
    m = second_faults.run(1)
    assert m["controller.1.isolated"] == 1 and m["controller.2.isolated"] == 1
    assert m["controller.3.isolated"] == 0
    assert VoterStatus(int(m["controller.status"])) is VoterStatus.SIMPLEX
    assert math.isnan(m["controller.failed_at"])
    assert math.isnan(m["system.failsafe_at"])
    assert m["isolation_db"] > 75.0


def test_second_servo_lane_failure_is_still_operative(second_faults: SimulationResult) -> None:
    m = second_faults.run(2)
    assert m["actuator.1.isolated"] == 1 and m["actuator.2.isolated"] == 1
    assert m["actuator.3.isolated"] == 0
    assert ServoStatus(int(m["actuator.status"])) is ServoStatus.TWO_LANES_DOWN
    assert m["isolation_db"] > 75.0  # two-fail operative
    assert m["actuator.2.hardover.peak_force_n"] < 600.0


def test_third_servo_lane_failure_goes_to_bypass(second_faults: SimulationResult) -> None:
    m = second_faults.run(3)
    assert all(m[f"actuator.{c}.isolated"] == 1 for c in (1, 2, 3))
    assert ServoStatus(int(m["actuator.status"])) is ServoStatus.FAILED
    assert 2.0 <= m["actuator.failed_at"] <= 2.03
    assert 10.0 < m["isolation_db"] < 20.0  # bypass: passive isolation, and said so


def test_two_sensors_failing_at_once_are_located_by_the_analytical_sensor() -> None:
    # Two sensors at once (opposite biases, both still moving: no in-lane check sees them):
    # every pair alarms and comparison singles out none. The analytical sensor's residuals of
    # sensors 1 and 2 are confirmed (their jump 40 samples old, 0.52 s) while sensor 3's is
    # quiet: both isolated, SIMPLEX on sensor 3, the mid value vouched for meanwhile, never
    # fail-passive. With the check off: fail-passive after failsafe_after (20 ms), as before.
    faults = [
        Fault("sensor", 1, "bias", at=0.5, size=-1e-3),
        Fault("sensor", 2, "bias", at=0.5, size=1e-3),
    ]
    m = simulate(reference_system(), faults, duration=1.2, seeds=[1]).run(0)
    assert [m[f"sensor.{c}.isolated"] for c in (1, 2, 3)] == [1.0, 1.0, 0.0]
    assert m["sensor.1.isolated_at"] == m["sensor.2.isolated_at"] == 0.5 + 40 * 5e-4
    assert SensorStatus(int(m["sensor.status"])) is SensorStatus.SIMPLEX
    assert math.isnan(m["system.failsafe_at"]) and m["isolation_db"] > 40.0
    off = dataclasses.replace(reference_system(), monitor=SensorMonitorConfig(analytical=False))
    m = simulate(off, faults, duration=1.2, seeds=[1]).run(0)
    assert all(m[f"sensor.{c}.isolated"] == 0 for c in (1, 2, 3))
    assert SensorStatus(int(m["sensor.status"])) is SensorStatus.DISAGREEMENT_UNRESOLVED
    assert 0.515 <= m["system.failsafe_at"] <= 0.525
    assert all(m[f"sensor.{c}.false_alarms"] == 0 for c in (1, 2, 3))  # nobody singled out
    assert 10.0 < m["isolation_db"] < 20.0  # passive


def test_a_zero_sensor_among_two_at_once_is_located_by_its_flat_line() -> None:
    # Sensor 1 reads zero and sensor 2 is biased 1 mm at the same sample: comparison cannot
    # locate either; sensor 1's word stops changing and fails its flat-line check 20 samples
    # on (isolated at 0.5 s + 19 samples); the remaining pair disagrees with neither sensor
    # flat: the analytical sensor locates sensor 2 once its jump is 40 samples old (0.52 s),
    # SIMPLEX on sensor 3, never fail-passive (it was FAILED at 0.5 s + 19 samples).
    r = simulate(
        reference_system(),
        [Fault("sensor", 1, "zero", at=0.5), Fault("sensor", 2, "bias", at=0.5, size=1e-3)],
        duration=1.2,
        seeds=[1],
    )
    m = r.run(0)
    at = pytest.approx(0.5 + 19 * 5e-4)
    assert m["sensor.1.isolated"] == 1 and m["sensor.1.isolated_at"] == at
    assert m["sensor.2.isolated"] == 1 and m["sensor.3.isolated"] == 0
    assert m["sensor.2.isolated_at"] == pytest.approx(0.5 + 40 * 5e-4)
    assert SensorStatus(int(m["sensor.status"])) is SensorStatus.SIMPLEX
    assert math.isnan(m["sensor.failed_at"]) and math.isnan(m["system.failsafe_at"])
    assert m["isolation_db"] > 40.0


def test_repeated_fault_names_get_their_own_metrics() -> None:
    r = simulate(
        reference_system(),
        [
            Fault("sensor", 1, "bias", at=0.4, size=5e-5),
            Fault("sensor", 1, "bias", at=0.6, size=-5e-5),
        ],
        duration=0.8,
        seeds=[2],
    )
    assert r.labels == ("sensor.1.bias", "sensor.1.bias#2")
    m = r.run(0)
    assert 0.0 <= m["sensor.1.bias.detection_delay"] <= 5e-3
    assert math.isnan(m["sensor.1.bias#2.detection_delay"])  # sensor 1 was already isolated


@pytest.mark.slow
def test_adaptation_hold_after_a_hardover_lowers_the_residual() -> None:
    """A hardover's transient in the identification's window: held off it by the adaptation
    hold alone (no gate), or by the steady-state gate alone (``IDENTIFY_MAX_MISFIT``, no
    hold), the residual 0.25 s after the hold is less than half of what adapting on it leaves.
    (Before the gate this compared the hold with no hold; the gate now keeps a hold of 0 off
    this transient too.)"""
    fault = [Fault("actuator", 3, "hardover", at=1.0, polarity=1)]
    base = reference_system()
    ungated = identification_config(base.loop, servo_response(base.servo))  # max_misfit inf
    systems = {
        "unprotected": dataclasses.replace(base, identify_hold=0.0, identification=ungated),
        "hold": dataclasses.replace(base, identification=ungated),
        "gate": dataclasses.replace(base, identify_hold=0.0),
    }
    res = {}
    for name, system in systems.items():
        r = simulate(system, fault, duration=1.6, seeds=[1], traces=True)
        t, ft = r.traces["t"], r.traces["f_t_filtered"][0]
        sel = (t >= 1.25) & (t < 1.25 + 10 * 2 * np.pi / 135.72)
        basis = np.stack([np.cos(135.72 * t[sel]), np.sin(135.72 * t[sel]), np.ones(sel.sum())])
        coef = np.linalg.lstsq(basis.T, ft[sel], rcond=None)[0]
        res[name] = float(np.hypot(coef[0], coef[1]))
    for name in ("hold", "gate"):
        assert res[name] < 0.5 * res["unprotected"], res


def test_design_gains_for_the_servovalve_null_the_system_without_identification() -> None:
    # The processors design for the servovalve's response (servo_response): with the on-line
    # identification off, the design gains alone keep the notch (89.7 dB measured; designing
    # for the paper's first-order G21 instead gave 45.9 dB in this system).
    r = simulate(
        dataclasses.replace(reference_system(), identify=False), [], duration=2.0, seeds=[1]
    )
    assert r.metrics["isolation_db"][0] > 85.0


def test_gain_words_round_trip_within_half_an_lsb() -> None:
    ref = np.array([[-1.0e5, -800.0], [-6.0e4, -900.0]])
    codec = GainCodec(ref, span=0.5, bits=12)
    g = ref * (1 + np.linspace(-0.4, 0.4, 4).reshape(2, 2))
    back = codec.decode(codec.encode(g))
    assert np.all(np.abs(back - g) <= codec.scale * codec.quantizer.lsb / 2 * (1 + 1e-12))
    # Saturation bounds what a runaway processor can send.
    assert np.all(codec.decode(codec.encode(ref * 10)) <= ref * 0.5 + 1e-9)


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda: simulate("paper", []), ConfigError, "SystemConfig"),  # type: ignore[arg-type]
        (lambda: simulate(reference_system(), [], duration=0.0), ConfigError, "duration"),
        (lambda: simulate(reference_system(), [], seeds=[]), ConfigError, "seeds"),
        (lambda: simulate(reference_system(), [], seeds=[1.5]), ConfigError, r"seeds\[0\]"),
        (lambda: simulate(reference_system(), [], seeds="12"), ConfigError, "sequence"),
        (lambda: simulate(reference_system(), [], seeds=3), ConfigError, "sequence"),  # type: ignore[arg-type]
        (lambda: simulate(reference_system(), [], seeds=[-1]), ConfigError, ">= 0"),
        (lambda: simulate(reference_system(), [], disturbance=1000.0), ScenarioError, "list of"),
        (lambda: simulate(reference_system(), [], disturbance={"a": 1}), ScenarioError, "list of"),
        (
            lambda: simulate(reference_system(), Fault("sensor", 1, "zero", at=0.1)),  # type: ignore[arg-type]
            FaultError,
            "list of Fault",
        ),
        (
            lambda: simulate(
                dataclasses.replace(reference_system(), gain_bits=8),
                [Fault("controller", 1, "bitflip", at=0.1, bit=11)],
            ),
            FaultError,
            r"controller\.1\.bitflip.*0\.\.7",
        ),
        (
            lambda: dataclasses.replace(
                reference_system(), loop=reference_system().loop.replace(plant_substeps=10)
            ),
            ConfigError,
            "plant_substeps",
        ),
        (lambda: simulate(reference_system(), [], disturbance=[3.0]), ScenarioError, "Harmonic"),
        (
            lambda: simulate(
                reference_system(), [Fault("sensor", 1, "zero", at=np.zeros(3))], seeds=[1, 2]
            ),
            FaultError,
            r"shape \(2,\)",
        ),
        (
            lambda: dataclasses.replace(reference_system(), voter_threshold=0),
            ConfigError,
            "voter_threshold",
        ),
        (lambda: dataclasses.replace(reference_system(), gain_span=-1.0), ConfigError, "gain_span"),
        (
            lambda: dataclasses.replace(reference_system(), identify_hold=float("nan")),
            ConfigError,
            "identify_hold",
        ),
        (lambda: dataclasses.replace(reference_system(), stuck_frames=-1), ConfigError, "stuck_"),
        (lambda: dataclasses.replace(reference_system(), stuck_lsb=0), ConfigError, "stuck_lsb"),
        (lambda: dataclasses.replace(reference_system(), stuck_lsb=4096), ConfigError, "4095"),
    ],
)
def test_bad_arguments(call: object, error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        call()  # type: ignore[operator]


def test_demo_prints_the_table_and_writes_the_figure(tmp_path: Path) -> None:
    from triplex.apps.demo import run_demo

    text = run_demo(out_dir=tmp_path, seed=2026)
    for label in ("sensor.1.zero", "controller.2.offset", "actuator.3.hardover"):
        assert label in text
    assert "channels isolated without a fault: none" in text
    png = tmp_path / "demo.png"
    assert png.stat().st_size > 10_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# -- plane 2's in-lane check: a processor that reads back a stuck gain word goes fail-silent --


def _gain_frames(ch: Channel, frames: int) -> tuple[np.ndarray, np.ndarray]:
    """A channel bank driven on its own for ``frames`` frames (a sinusoidal Delta, the force
    measured proportional to it, channel 1's gain words standing for the vote): the gain words
    each processor sent ``(frames, B, n_words, 3)`` and ``gain_withheld`` ``(frames, B, 3)``.
    The identifier sees only the sensor words and the force, never the words it sent, so a
    processor's intended words are those a fault-free bank sends on the same inputs."""
    b = ch.batch
    rng = np.random.default_rng(9)
    sent, withheld = [], []
    for k in range(frames):
        delta = np.full(b, 1.8e-3 * np.sin(135.72 * k * 5e-4))
        words = ch.sense(k, delta, rng.standard_normal((b, 3)), np.zeros((b, 3)),
                         np.zeros(b, dtype=np.bool_))  # fmt: skip
        gains, report = ch.process(k, words.transpose(0, 2, 1), 100.0 * delta)
        voted = np.concatenate([gains[:, :, 0], np.zeros((b, 1), dtype=np.int64)], axis=1)
        ch.command(k, voted)
        sent.append(gains)
        withheld.append(report.gain_withheld)
    return np.array(sent), np.array(withheld)


@pytest.mark.parametrize("stuck_frames", [4, 100])
def test_a_stuck_gain_word_is_withheld_at_exactly_the_frame_the_rule_gives(
    stuck_frames: int,
) -> None:
    """Run 0: processor 1 offset 200 LSB, processor 2 bit 10 flipped, processor 3 stuck from
    frame K0; run 1: processor 3 omitted for 3 frames over an identifier update; run 2:
    processor 2 offset 4095 LSB, every word it sends saturated at the top rail while its
    intended words move (a rail is not judged). The stuck
    processor withholds its gain frame (0x000 words, ``gain_withheld``) at the first frame at
    which its sent word has been unchanged for ``stuck_frames`` frames and the intended word
    has moved ``stuck_lsb`` since the sent word took its value, and from then on; one frame
    earlier it still sends the stuck word. The identifier updates once per blade period (93
    frames): with 4 frames that is its next update; with 100 frames, exactly 100 frames after a
    sent word that moves last changed. Offset, bit flip and omission never trip the check. The
    wrap-around is off (``wrap_frames=0``): this is the stuck rule alone
    (``tests/test_output_check.py`` has the wrap-around)."""
    system = dataclasses.replace(
        reference_system(), identify_after=0.02, stuck_frames=stuck_frames, wrap_frames=0
    )
    dt, frames = system.loop.controller.dt, 700
    healthy = Channel(system, 3, FaultInjector([], 3))
    intended, none = _gain_frames(healthy, frames)
    assert not none.any()
    p3 = intended[:, 0, :, 2]  # (frames, n_words): processor 3's intended words in run 0
    moves = np.flatnonzero((np.diff(p3, axis=0) != 0).any(axis=1)) + 1  # its update frames
    assert np.all(np.diff(moves) >= 92)  # once per blade period, in steps
    # stuck 3 frames after an update u at which every word that moves at the next one, v,
    # changed too: the sent words then last changed at u (or never, for words that never move)
    steps = np.diff(p3, axis=0, prepend=p3[:1]) != 0
    i = next(
        i for i in range(1, len(moves) - 2) if not (steps[moves[i + 1]] & ~steps[moves[i]]).any()
    )
    u, v = int(moves[i]), int(moves[i + 1])
    k0 = u + 3
    # the rule, from the intended words: the sent word last changed at kc (per word)
    kc = np.array([max((int(m) for m in moves if m <= k0 and p3[m, w] != p3[m - 1, w]), default=0)
                   for w in range(p3.shape[1])])  # fmt: skip
    due = [
        k for k in range(k0, frames)
        if any(k - kc[w] >= stuck_frames and abs(p3[k, w] - p3[kc[w], w]) >= system.stuck_lsb
               for w in range(p3.shape[1]))
    ]  # fmt: skip
    k_w = due[0]
    # 4 frames: the next update; 100 frames: exactly 100 frames after u, between two updates
    assert k_w == (v if stuck_frames == 4 else u + 100) and v - u < 100
    upd = int(moves[3])  # run 1: omitted over this update, at which its words move
    assert (intended[upd, 1, :, 2] != intended[upd - 1, 1, :, 2]).any()
    inj = FaultInjector(
        [
            Fault("controller", 1, "offset", at=[0.1, np.inf, np.inf], size=200),
            Fault("controller", 2, "bitflip", at=[0.1, np.inf, np.inf], bit=10),
            Fault("controller", 3, "stuck", at=[k0 * dt, np.inf, np.inf]),
            Fault("controller", 3, "omission", at=[np.inf, (upd - 1) * dt, np.inf],
                  until=[np.inf, (upd + 1.5) * dt, np.inf]),
            Fault("controller", 2, "offset", at=[np.inf, np.inf, 0.1], size=4095),
        ],
        3,
    )  # fmt: skip
    sent, withheld = _gain_frames(Channel(system, 3, inj), frames)
    assert withheld[:, 0, 2].tolist() == [k >= k_w for k in range(frames)]
    assert not withheld[:, 0, :2].any() and not withheld[:, 1:].any()
    assert (sent[200:, 2, :, 1] == 4095).all() and (np.diff(intended[200:, 2], axis=0) != 0).any()
    assert (sent[k0:k_w, 0, :, 2] == p3[k0]).all()  # the stuck word, up to the frame before
    assert (sent[k_w:, 0, :, 2] == OMITTED).all()
    np.testing.assert_array_equal(sent[:, 1, :, :2], intended[:, 1, :, :2])


def test_offsets_and_bit_flips_never_trip_the_stuck_check() -> None:
    """Offsets (200 LSB, and +/-2000 LSB: past a rail, where the word saturates) and bit flips
    (bits 0, 10, 11) move with the intended word or sit at a rail, which the stuck check does
    not judge: the same bits as with the check off, run for run (the wrap-around off in both:
    it withholds every one of them at its onset, ``tests/test_output_check.py``)."""
    specs: list[tuple[str, dict[str, float]]] = [
        ("offset", {"size": 200}), ("offset", {"size": 2000}), ("offset", {"size": -2000}),
        ("bitflip", {"bit": 0}), ("bitflip", {"bit": 10}), ("bitflip", {"bit": 11}),
    ]  # fmt: skip
    n = len(specs)
    faults = []
    for i, (kind, params) in enumerate(specs):
        at = np.full(n, np.inf)
        at[i] = 0.4 + 0.05 * i
        faults.append(Fault("controller", 1 + i % 3, kind, at=at, **params))
    stuck_only = dataclasses.replace(reference_system(), wrap_frames=0)
    on = simulate(stuck_only, faults, duration=1.0, seeds=range(n)).metrics
    off = dataclasses.replace(stuck_only, stuck_frames=0)
    ref = simulate(off, faults, duration=1.0, seeds=range(n)).metrics
    for k, v in on.items():
        assert np.array_equal(v, ref[k], equal_nan=True), k
    # they acted: the node isolates all but the flip of bit 0 (1 LSB, under its threshold)
    assert [on[f"controller.{1 + i % 3}.isolated"][i] for i in range(n)] == [1, 1, 1, 0, 1, 1]


def test_two_hardovers_at_448_n_resume_adapting_only_on_two_steady_windows() -> None:
    """Lanes 1 and 2 hardover -1 1 ms apart at 448 N (the thorough matrix's silent run, its
    seed): the one-lane isolator mode rings at about ``omega_b / 2`` and the misfit alternates
    between steady and unsteady windows. Resuming on the first steady one (half a ring period)
    left 20.2 dB 1 s after the second shutdown; on the second in a row
    (``IDENTIFY_STEADY_UPDATES``), 43.9 dB; with the current check's own 2.5 ms confirmation
    (``ServovalveConfig.current_confirmation_time``, a kick four times smaller), 91.2 dB."""
    from triplex.claims.search import run_examples
    from triplex.claims.space import OMEGA_B, DisturbanceCase, Example, FaultCase

    ex = Example(
        (
            FaultCase("actuator", 1, "hardover", at=0.974, params=(("polarity", -1.0),)),
            FaultCase("actuator", 2, "hardover", at=0.975, params=(("polarity", -1.0),)),
        ),
        DisturbanceCase(
            amplitude=448.27717312382146, speed=135.3882477427493 / OMEGA_B, phase=4.79876359190685
        ),
        4127556593216874598,
    )
    ((m, violation),) = run_examples([ex], duration=2.0)
    assert violation is None and m["actuator.status"] == ServoStatus.TWO_LANES_DOWN
    assert m["isolation_db_recovered"] >= 40.0, m["isolation_db_recovered"]


def _two_channels_lost_after_a_manoeuvre(release: float) -> float:
    """The channel matrix's silent run on the release of 1 s (thorough run, seed 2026, row 33,
    cell kill-kill 0-50 ms): 268.8 N with a second harmonic, a -2.18 g manoeuvre ramped
    0.43-0.65 s, channels 1 and 2 killed at 0.723 and 0.7495 s. Its isolation 0.75-1 s after
    the last isolation (dB)."""
    dist = [
        Harmonic(268.8443608523137, 135.36307315478658, 0.5495001932294405),
        Harmonic(66.25535150876192, 270.72614630957315, 0.0),
        Manoeuvre(-2.17675435120895, 0.2263978127816813, 0.42806304072400414),
    ]
    faults = [Fault("channel", 1, "kill", at=0.723), Fault("channel", 2, "kill", at=0.7495)]
    seed = np.random.SeedSequence(2845649517475482999, spawn_key=(0, 0))
    system = dataclasses.replace(reference_system(), identify_release=release)
    m = simulate(system, faults, 1.8, seeds=[seed], disturbance=dist).run(0)
    assert abs(m["sensor.1.isolated_at"] - 0.723) < 1e-9 and m["actuator.2.isolated"] == 1
    return float(m["isolation_db_recovered"])


def test_two_channels_lost_after_a_manoeuvre_recover_within_one_second() -> None:
    """The hold a wrong held gain keeps alive (its loop rings, no ``Delta`` window is steady)
    ends ``identify_release`` (0.4 s) after the last flag, in time for the recovery window
    (``SystemConfig.identify_release``): 56.6 dB 1 s after the second loss.

    On the release of 1 s (issue 19's first one) this run was silent (27.2 dB: the
    manoeuvre's biased gains held until 1.56 s); since every processor adapts only on steady
    windows (issue 19's last change) the biased gains are never adapted to, and the 1 s
    release gives 56.0 dB too, so this run no longer tells the two releases apart: the release
    itself is pinned to the frame by ``tests/test_health.py``
    (``test_a_flag_that_never_confirms_releases_the_hold_exactly_at_identify_release``)."""
    assert reference_system().identify_release == 0.4
    assert _two_channels_lost_after_a_manoeuvre(0.4) >= 40.0


def test_two_hardovers_in_one_confirmation_window_recover_within_one_second() -> None:
    """Lanes 1 and 2 hardover +1 2 ms apart at 200 N (issue 18, point 4): both shut down, the
    isolator mode rings (8-12 Hz), and the identification holds its gains while its ``Delta``
    window is no steady state (``IDENTIFY_MAX_MISFIT``, two steady windows in a row:
    ``IDENTIFY_STEADY_UPDATES``), so the last lane is back above 40 dB within 1 s of the second
    shutdown (63.2, 65.5, 63.4 dB over seeds 100-102; 40.6, 45.2, 45.5 dB when the current
    check took the flows' 10 ms to confirm; adapting on the ring, 17.9 dB: the ``2 omega_b``
    gain ran to its rail)."""
    dist = [Harmonic(200.0, reference_system().loop.controller.omega_b)]
    faults = [
        Fault("actuator", 1, "hardover", at=0.5, polarity=1.0),
        Fault("actuator", 2, "hardover", at=0.502, polarity=1.0),
    ]
    m = simulate(reference_system(), faults, 1.6, seeds=[100], disturbance=dist).run(0)
    assert m["actuator.status"] == ServoStatus.TWO_LANES_DOWN
    assert m["isolation_db_recovered"] >= 40.0, m["isolation_db_recovered"]
